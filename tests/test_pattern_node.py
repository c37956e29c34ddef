"""Pattern node as its own process: live file edits, bad edits, text topic, late joiners."""
from std_msgs.msg import String

from knit_interfaces.msg import Status, Topology
from knit_ros.qos import LATCHED, PATTERN_TEXT, STATUS, STATUS_QOS, TOPOLOGY
from knit_ros.testing import Probe, start_node, stop_node

JERSEY_4x3 = "gggg\ngggg\ngggg\n"
JERSEY_6x2 = "gggggg\ngggggg\n"


def _write(path, text):
    # New mtime even within one clock tick: write to a temp file and rename, as editors do.
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _topologies(probe):
    return probe.messages(TOPOLOGY)


def test_live_edit_good_bad_and_text(tmp_path, child_env):
    pattern = tmp_path / "swatch.knit"
    pattern.write_text(JERSEY_4x3)
    node = start_node("knit_topology.pattern_node", "-p", f"pattern_file:={pattern}", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        first = probe.wait_for(lambda: _topologies(probe), 30, "first topology")[-1]
        assert first.generation == 1 and len(first.loop_row) == 12 and first.pattern_text == JERSEY_4x3
        assert set(first.loop_bed) == {Topology.BED_FRONT}
        assert len(first.through_child) == 8  # (rows - 1) * needles pull-throughs in jersey

        _write(pattern, JERSEY_6x2)
        second = probe.wait_for(lambda: [m for m in _topologies(probe) if m.generation == 2], 10, "edit")[-1]
        assert len(second.loop_row) == 12 and second.needle_count == 6 and len(second.through_child) == 6

        _write(pattern, "gggg\ngg?g\n")  # line 2, column 3
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.level == Status.ERROR], 10,
                             "error status")[-1]
        assert (err.line, err.column) == (2, 3) and "?" in err.message and err.generation == 2
        assert str(pattern) in err.source

        # The last good topology stays latched: a late joiner gets generation 2.
        late = Probe("late")
        try:
            late.subscribe(Topology, TOPOLOGY, LATCHED)
            got = late.wait_for(lambda: late.messages(TOPOLOGY), 10, "latched topology")
            assert [m.generation for m in got] == [2]
        finally:
            late.close()

        pub = probe.node.create_publisher(String, PATTERN_TEXT, 10)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "pattern node subscribing text")
        pub.publish(String(data="ge\nge\nge\n"))
        third = probe.wait_for(lambda: [m for m in _topologies(probe) if m.generation == 3], 10, "text")[-1]
        assert sorted(third.loop_bed) == [0, 0, 0, 1, 1, 1] and third.source == PATTERN_TEXT
        assert node.poll() is None, "pattern node must survive bad input"
    finally:
        probe.close()
        out = stop_node(node)
    assert node.returncode == 0, out


def test_named_default_and_unknown_tying(child_env):
    node = start_node("knit_topology.pattern_node", "-p", "tying:=jersey20", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        topo = probe.wait_for(lambda: probe.messages(TOPOLOGY), 30, "default topology")[-1]
        assert len(topo.loop_row) == 400 and topo.pattern_text
    finally:
        probe.close()
        stop_node(node)
    bad = start_node("knit_topology.pattern_node", "-p", "tying:=no_such_tying", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.level == Status.ERROR], 30, "error")
        assert "no_such_tying" in err[-1].message
        # Still alive and serving: a good pattern sent as text becomes the first topology.
        pub = probe.node.create_publisher(String, PATTERN_TEXT, 10)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "pattern node subscribing text")
        pub.publish(String(data="gg\ngg\n"))
        topo = probe.wait_for(lambda: probe.messages(TOPOLOGY), 10, "topology after recovery")
        assert topo[-1].generation == 1 and len(topo[-1].loop_row) == 4
    finally:
        probe.close()
        stop_node(bad)


def test_load_pattern_service(child_env):
    from knit_interfaces.srv import LoadPattern

    node = start_node("knit_topology.pattern_node", "-p", "tying:=jersey", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.wait_for(lambda: probe.messages(TOPOLOGY), 30, "default topology")
        client = probe.node.create_client(LoadPattern, "/pattern/load_pattern")
        probe.wait_for(client.service_is_ready, 30, "load_pattern service")

        def call(text, fmt=""):
            future = client.call_async(LoadPattern.Request(text=text, format=fmt))
            probe.wait_for(future.done, 30, "load_pattern reply")
            return future.result()

        bad = call("gg\ngR9g\n")  # beyond the racking limit, line 2
        assert not bad.success and ":2:" in bad.message and bad.generation == 1
        good = call(";!knitout-2\n;;Carriers: 1\ninhook 1\nknit + f0 1\nknit + f1 1\nreleasehook 1\n"
                    "knit - f1 1\nknit - f0 1\nouthook 1\n", "knitout")
        assert good.success and good.generation == 2
        topo = probe.wait_for(lambda: [m for m in probe.messages(TOPOLOGY) if m.generation == 2], 10, "topology")
        assert topo[-1].format == "knitout" and len(topo[-1].loop_row) == 4 and len(topo[-1].through_child) == 2
    finally:
        probe.close()
        stop_node(node)


def test_a_save_is_seen_without_waiting_for_the_poll(tmp_path, child_env):
    """inotify wakes the node on an editor's save: with the fallback poll set to a minute, the edit still comes
    out within the wait below."""
    pattern = tmp_path / "swatch.knit"
    pattern.write_text(JERSEY_4x3)
    node = start_node("knit_topology.pattern_node", "-p", f"pattern_file:={pattern}", "-p", "poll_period:=60.0",
                      env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.wait_for(lambda: _topologies(probe), 30, "first topology")
        _write(pattern, JERSEY_6x2)                                   # atomic save
        probe.wait_for(lambda: [m for m in _topologies(probe) if m.generation == 2], 20, "atomic save")
        pattern.write_text(JERSEY_4x3)                                # in-place save
        third = probe.wait_for(lambda: [m for m in _topologies(probe) if m.generation == 3], 20, "in-place save")[-1]
        assert third.needle_count == 4
    finally:
        probe.close()
        out = stop_node(node)
    assert node.returncode == 0, out
