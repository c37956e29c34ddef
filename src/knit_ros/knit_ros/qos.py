"""QoS profiles of the graph's topics."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Topology, rest state, status, markers: the last one is what a late joiner needs.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Yarn states and diagnostics: a stream.
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

TOPOLOGY = "/knit/topology"
REST_STATE = "/knit/rest_state"
YARN_STATE = "/knit/yarn_state"
SIM_DIAGNOSTICS = "/knit/sim_diagnostics"
STATUS = "/knit/status"
MARKERS = "/knit/markers"
PATTERN_TEXT = "/knit/pattern_text"
