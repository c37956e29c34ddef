"""rclpy QoS profiles of the graph's topics, built from the plain data in ``knit_ros.topics``."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import (MARKERS, PATTERN_TEXT, QOS, REST_STATE, SIM_DIAGNOSTICS, STATUS,  # noqa: F401 - re-exported
                     STATUS_HISTORY, TOPOLOGY, YARN_STATE)
from . import topics as _t

_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL}
_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"transient_local": DurabilityPolicy.TRANSIENT_LOCAL, "volatile": DurabilityPolicy.VOLATILE}


def profile(p: dict) -> QoSProfile:
    """rclpy QoSProfile of a plain profile dict (knit_ros.topics)."""
    return QoSProfile(depth=int(p["depth"]), history=_HISTORY[p["history"]],
                      reliability=_RELIABILITY[p["reliability"]], durability=_DURABILITY[p["durability"]])


LATCHED = profile(_t.LATCHED)
STATUS_QOS = profile(_t.STATUS_LATCHED)   # /knit/status: latched with a history, for publishers and subscribers
STREAM = profile(_t.STREAM)


def for_topic(name: str) -> QoSProfile:
    return profile(QOS[name])
