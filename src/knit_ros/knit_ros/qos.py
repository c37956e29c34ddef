"""rclpy QoS profiles of the graph's topics, built from the plain data in ``knit_ros.topics`` (README "Across hosts"
says why each one suits a real network).

Publishers whose subscribers may sit on another host offer `leased(...)` profiles: AUTOMATIC liveliness with a
short lease. A PublisherWatch (knit_ros.node) requests WATCH_LEASE on a side subscription of its own and learns
within it that the publisher's host or link is gone, instead of after the DDS participant lease (20 s in Fast
DDS). Data subscriptions keep the default (infinite) requested lease, which matches every publisher: a finite
request would not match a publisher that offers none (DDS: offered lease <= requested lease).
"""
import copy

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from .topics import (CLOCK, MARKERS, PATTERN_TEXT, QOS, REST_STATE, SIM_DIAGNOSTICS, STATUS,  # noqa: F401 - re-exported
                     STATUS_HISTORY, TOPOLOGY, YARN_STATE, YARN_STATE_THIN)
from . import topics as _t

_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL}
_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"transient_local": DurabilityPolicy.TRANSIENT_LOCAL, "volatile": DurabilityPolicy.VOLATILE}

LIVELINESS_LEASE = 1.0  # s, offered: Fast DDS asserts an AUTOMATIC writer's liveliness well within its lease
WATCH_LEASE = 2.0       # s, requested by a watch: a publisher unheard this long is reported lost


def profile(p: dict) -> QoSProfile:
    """rclpy QoSProfile of a plain profile dict (knit_ros.topics)."""
    return QoSProfile(depth=int(p["depth"]), history=_HISTORY[p["history"]],
                      reliability=_RELIABILITY[p["reliability"]], durability=_DURABILITY[p["durability"]])


LATCHED = profile(_t.LATCHED)
STATUS_QOS = profile(_t.STATUS_LATCHED)   # /knit/status: latched with a history, for publishers and subscribers
STREAM = profile(_t.STREAM)
EVENTS = profile(_t.EVENTS)
# A PublisherWatch's side subscription: matches every leased publisher whatever its reliability or durability.
WATCH = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=WATCH_LEASE))
# Remote viewers on slow links: newest sample only. Reliable: on a lossy link best effort lost 13-100 % of thin
# samples, reliable depth 1 none to 16 % (`knit bench hosts`); a repair gives way to the next sample, and a
# slow link holds back only the thin relay's process, never the sim.
THIN = profile(_t.THIN)


def leased(profile: QoSProfile, lease: float = LIVELINESS_LEASE) -> QoSProfile:
    """A publisher's copy of profile with AUTOMATIC liveliness and a lease of `lease` s."""
    q = copy.copy(profile)
    q.liveliness = LivelinessPolicy.AUTOMATIC
    q.liveliness_lease_duration = Duration(seconds=lease)
    return q


def for_topic(name: str, default: QoSProfile | None = None) -> QoSProfile:
    """The profile a graph topic is published with; `default` for a topic not in knit_ros.topics.QOS."""
    if name not in QOS and default is not None:
        return default
    return profile(QOS[name])
