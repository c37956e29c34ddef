"""Shared adapters between the knit twin's pure libraries and ROS 2 messages."""
