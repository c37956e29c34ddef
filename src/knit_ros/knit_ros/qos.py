"""QoS profiles of the graph's topics (README "Across hosts" says why each one suits a real network).

Publishers whose subscribers may sit on another host offer `leased(...)` profiles: AUTOMATIC liveliness with a
short lease. A PublisherWatch (knit_ros.node) requests WATCH_LEASE on a side subscription of its own and learns
within it that the publisher's host or link is gone, instead of after the DDS participant lease (20 s in Fast
DDS). Data subscriptions keep the default (infinite) requested lease, which matches every publisher: a finite
request would not match a publisher that offers none (DDS: offered lease <= requested lease).
"""
import copy

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

LIVELINESS_LEASE = 1.0  # s, offered: Fast DDS asserts an AUTOMATIC writer's liveliness well within its lease
WATCH_LEASE = 2.0       # s, requested by a watch: a publisher unheard this long is reported lost

# Topology, rest state, status, markers: the last one is what a late joiner needs.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Yarn states and diagnostics: a stream.
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# A PublisherWatch's side subscription: matches every leased publisher whatever its reliability or durability.
WATCH = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                   liveliness_lease_duration=Duration(seconds=WATCH_LEASE))
# Remote viewers on slow links: newest sample only. Reliable: on a lossy link best effort lost 13-100 % of thin
# samples, reliable depth 1 none to 16 % (bench/bench_across_hosts.py); a repair gives way to the next sample, and a
# slow link holds back only the thin relay's process, never the sim.
THIN = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE)


def leased(profile: QoSProfile, lease: float = LIVELINESS_LEASE) -> QoSProfile:
    """A publisher's copy of profile with AUTOMATIC liveliness and a lease of `lease` s."""
    q = copy.copy(profile)
    q.liveliness = LivelinessPolicy.AUTOMATIC
    q.liveliness_lease_duration = Duration(seconds=lease)
    return q


TOPOLOGY = "/knit/topology"
REST_STATE = "/knit/rest_state"
YARN_STATE = "/knit/yarn_state"
YARN_STATE_THIN = "/knit/yarn_state_thin"
SIM_DIAGNOSTICS = "/knit/sim_diagnostics"
STATUS = "/knit/status"
MARKERS = "/knit/markers"
PATTERN_TEXT = "/knit/pattern_text"
