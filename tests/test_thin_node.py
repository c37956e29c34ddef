"""Thin relay node as its own process: a yarn state in, float32 positions out; a malformed one is refused."""
import time

import numpy as np

from knit_interfaces.msg import Status, YarnState, YarnStateThin
from knit_ros.msgconv import fill
from knit_ros.qos import STATUS, STATUS_QOS, STREAM, THIN, YARN_STATE, YARN_STATE_THIN
from knit_ros.testing import Probe, start_node, stop_node


def _state(sim_time, n=5, offsets=(0, 5)):
    pts = np.arange(3 * n, dtype=np.float64) * 1e-3 + 1e-9
    msg = fill(YarnState(), {"rest_generation": 2, "sim_time": sim_time,
                             "yarns": {"points": pts, "velocities": np.zeros(3 * n),
                                       "point_offsets": np.array(offsets), "radius": [1e-3]}})
    return msg


def test_relays_float32_positions_and_refuses_bad_shapes(child_env):
    node = start_node("knit_bridge.thin_node", "-p", "rate:=0.0", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(YarnStateThin, YARN_STATE_THIN, THIN)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(YarnState, YARN_STATE, STREAM)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 30, "the thin node subscribing")

        def relayed(sim_time):
            """Publish until relayed: a state sent before the thin node matched the probe is not kept for it."""
            pub.publish(_state(sim_time))
            time.sleep(0.05)
            return [m for m in probe.messages(YARN_STATE_THIN) if m.sim_time == sim_time]

        thin = probe.wait_for(lambda: relayed(0.5), 30, "a thin yarn state")[-1]
        pts = np.frombuffer(thin.points, np.float32)
        np.testing.assert_allclose(pts, np.arange(15) * 1e-3, atol=1e-8)
        assert thin.sim_time == 0.5 and thin.rest_generation == 2 and list(thin.point_offsets) == [0, 5]

        pub.publish(_state(0.6, offsets=(0, 4)))  # offsets do not cover the 5 points
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.node == "thin"
                                      and s.level == Status.ERROR], 30, "an error status")[-1]
        assert "partition" in err.message and "0.6" in err.message
        probe.wait_for(lambda: relayed(0.7), 30, "the next good state relayed")
        assert 0.6 not in [m.sim_time for m in probe.messages(YARN_STATE_THIN)]
        assert node.poll() is None
    finally:
        probe.close()
        stop_node(node)
