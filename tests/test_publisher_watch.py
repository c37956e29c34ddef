"""A silent publisher is reported: the rest_state node says on /knit/status when the pattern node stops being
alive (here: the process is frozen with SIGSTOP, as a host that hangs or a cut link looks) and when it is back.
The same without root, on one host; tests/test_across_hosts.py cuts a real link."""
import signal

from rclpy.event_handler import SubscriptionEventCallbacks

from knit_interfaces.msg import RestState, Status, Topology
from knit_ros.qos import LATCHED, REST_STATE, STATUS, STATUS_QOS, TOPOLOGY, WATCH
from knit_ros.testing import Probe, start_node, stop_node


def test_rest_state_reports_a_frozen_pattern_node(child_env):
    pattern = start_node("knit_topology.pattern_node", "-p", "tying:=jersey", env=child_env())
    rest = start_node("knit_geometry.rest_state_node", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        probe.subscribe(RestState, REST_STATE, LATCHED)
        probe.wait_for(lambda: probe.messages(REST_STATE), 60, "a rest state")
        # A writer counts as alive for a watch once its first liveliness assertion arrives (about once per lease):
        # freeze the pattern node only after a watch like the rest_state node's has heard one.
        alive = []
        probe.node.create_subscription(Topology, TOPOLOGY, lambda _m: None, WATCH, raw=True, event_callbacks=
                                       SubscriptionEventCallbacks(liveliness=lambda i: alive.append(i.alive_count)))
        probe.wait_for(lambda: alive and alive[-1] > 0, 30, "the pattern node's liveliness")

        def from_rest(code):
            return [s for s in probe.messages(STATUS) if s.node == "rest_state" and s.code == code]

        pattern.send_signal(signal.SIGSTOP)
        lost = probe.wait_for(lambda: from_rest("publisher_lost"), 30, "publisher_lost from rest_state")[-1]
        assert lost.level == Status.WARN and "/pattern" in lost.message and TOPOLOGY in lost.message
        assert lost.generation == 1  # the last good rest state is still served
        assert not from_rest("publisher_back")
        pattern.send_signal(signal.SIGCONT)
        back = probe.wait_for(lambda: from_rest("publisher_back"), 30, "publisher_back from rest_state")[-1]
        assert back.level == Status.OK and "/pattern" in back.message
        assert rest.poll() is None and pattern.poll() is None
    finally:
        pattern.send_signal(signal.SIGCONT)
        probe.close()
        for p in (rest, pattern):
            stop_node(p)
