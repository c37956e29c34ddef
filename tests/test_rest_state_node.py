"""Pattern node -> rest-state node, two processes: rest state per topology, errors keep the last good one."""
import numpy as np
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from knit_interfaces.msg import RestState, Status, Topology
from knit_ros.qos import LATCHED, MARKERS, PATTERN_TEXT, REST_STATE, STATUS, STATUS_QOS, TOPOLOGY
from knit_ros.testing import Probe, start_node, stop_node


def test_topology_to_rest_state_live(child_env):
    pattern = start_node("knit_topology.pattern_node", "-p", "tying:=jersey", env=child_env())
    rest = start_node("knit_geometry.rest_state_node", "-p", "yarn_mode:=per_row", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(RestState, REST_STATE, LATCHED)
        probe.subscribe(MarkerArray, MARKERS, LATCHED)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        first = probe.wait_for(lambda: probe.messages(REST_STATE), 60, "first rest state")[-1]
        assert first.generation == 1 and first.topology_generation == 1 and first.yarn_mode == "per_row"

        pub = probe.node.create_publisher(String, PATTERN_TEXT, 10)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "pattern node subscribing text")
        pub.publish(String(data="ggggg\nggggg\nggggg\n"))  # 5 needles x 3 rows
        new = probe.wait_for(lambda: [m for m in probe.messages(REST_STATE) if m.topology_generation == 2], 30,
                             "rest state of the edit")[-1]
        offsets = np.frombuffer(new.yarns.point_offsets, np.uint32)
        assert len(offsets) == 4 and set(np.diff(offsets)) == {8 * 5 + 3}  # 8N+3 per row, per-row mode
        pts = np.frombuffer(new.yarns.points, np.float64)
        assert pts.size == 3 * offsets[-1] and np.isfinite(pts).all()
        assert len(new.stitch_loop) == 15 and len(new.bonding_points) == 15 * 4 * 3
        assert len(new.bindings.row_offsets) - 1 >= 10  # every one of the 10 pull-throughs is bound
        markers = probe.wait_for(lambda: [m for m in probe.messages(MARKERS) if len(m.markers) == 4], 30,
                                 "markers of 3 yarns")
        assert markers[-1].markers[1].type == markers[-1].markers[1].LINE_STRIP

        # A malformed topology (arrays of different lengths) is refused; the last good rest state stays.
        bad = Topology(generation=99, source="<bad>", loop_row=[0, 0], loop_needle=[0])
        tpub = probe.node.create_publisher(Topology, TOPOLOGY, LATCHED)
        probe.wait_for(lambda: tpub.get_subscription_count() > 0, 10, "rest node subscribing topology")
        tpub.publish(bad)
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS)
                                      if s.level == Status.ERROR and s.node == "rest_state"], 30, "error status")
        assert "<bad>" in err[-1].message and err[-1].generation == new.generation
        assert [m.generation for m in probe.messages(REST_STATE)][-1] == new.generation
        assert rest.poll() is None
    finally:
        probe.close()
        for p in (rest, pattern):
            stop_node(p)


def test_a_marker_listener_that_joins_late_gets_the_newest_rest_states_markers_at_once(child_env):
    pattern = start_node("knit_topology.pattern_node", "-p", "tying:=jersey", env=child_env())
    rest = start_node("knit_geometry.rest_state_node", "-p", "yarn_mode:=per_row", env=child_env())
    probe = Probe()
    late = None
    try:
        probe.subscribe(RestState, REST_STATE, LATCHED)
        probe.wait_for(lambda: probe.messages(REST_STATE), 60, "first rest state")
        pub = probe.node.create_publisher(String, PATTERN_TEXT, 10)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "pattern node subscribing text")
        pub.publish(String(data="ggggg\nggggg\nggggg\n"))  # 3 rows, one yarn each: 3 line strips
        probe.wait_for(lambda: [m for m in probe.messages(REST_STATE) if m.topology_generation == 2], 30,
                       "rest state of the edit")
        # nobody listened to the markers so far; the first listener gets the newest rest state's at once
        late = Probe("late_marker_listener")
        late.subscribe(MarkerArray, MARKERS, LATCHED)
        got = late.wait_for(lambda: late.messages(MARKERS), 30, "markers for a late listener")
        assert len(got) == 1 and len(got[-1].markers) == 4      # DELETEALL + one line strip per row
        assert all(len(m.points) > 0 for m in got[-1].markers[1:])
    finally:
        if late is not None:
            late.close()
        probe.close()
        for p in (rest, pattern):
            stop_node(p)
