"""The graph's topic names and QoS profiles as plain data: ONE place, no rclpy import.

Bridge code, bag tools and tests import this; ``knit_ros.qos`` turns the profiles into rclpy QoSProfiles.
A profile is a dict in rosbag2's vocabulary (``knit_bridge.bagformat.qos_dict`` accepts it as is).
"""
from __future__ import annotations

TOPOLOGY = "/knit/topology"
REST_STATE = "/knit/rest_state"
YARN_STATE = "/knit/yarn_state"
YARN_STATE_THIN = "/knit/yarn_state_thin"
SIM_DIAGNOSTICS = "/knit/sim_diagnostics"
STATUS = "/knit/status"
MARKERS = "/knit/markers"
PATTERN_TEXT = "/knit/pattern_text"
CLOCK = "/clock"

# Every verdict of every node stays readable for a late subscriber: each publisher keeps its last
# STATUS_HISTORY verdicts (transient local) and a subscriber keeps as many, so two nodes answering at once
# (or a burst from one) are never squeezed out of a depth-1 queue. It must be >= the number of nodes.
STATUS_HISTORY = 50

# Topology, rest state, markers: the last one is what a late joiner needs.
LATCHED = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local"}
# /knit/status: latched with a history (see STATUS_HISTORY).
STATUS_LATCHED = dict(LATCHED, depth=STATUS_HISTORY)
# Yarn states and diagnostics: a stream.
STREAM = {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile"}
# Machine events (knit_machine): reliable and deep enough that a burst (a whole pass at a fast pace) is never
# dropped; machine state samples are a STREAM, machine info is LATCHED.
EVENTS = dict(STREAM, depth=1000)
# Remote viewers on slow links: the newest thin sample only (see knit_ros.qos.THIN).
THIN = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "volatile"}

TYPES = {
    TOPOLOGY: "knit_interfaces/msg/Topology",
    REST_STATE: "knit_interfaces/msg/RestState",
    YARN_STATE: "knit_interfaces/msg/YarnState",
    SIM_DIAGNOSTICS: "knit_interfaces/msg/SimDiagnostics",
    STATUS: "knit_interfaces/msg/Status",
    MARKERS: "visualization_msgs/msg/MarkerArray",
    PATTERN_TEXT: "std_msgs/msg/String",
    CLOCK: "rosgraph_msgs/msg/Clock",
}
# The profile each topic is published with.
QOS = {TOPOLOGY: LATCHED, REST_STATE: LATCHED, MARKERS: LATCHED, STATUS: STATUS_LATCHED,
       YARN_STATE: STREAM, SIM_DIAGNOSTICS: STREAM, PATTERN_TEXT: dict(STREAM), CLOCK: dict(STREAM)}
