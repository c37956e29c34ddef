"""knit_bridge: Rerun bridge, rosbag2-compatible MCAP recorder/player, bag2rrd."""
