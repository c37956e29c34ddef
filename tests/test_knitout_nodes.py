"""Real knitout programs through the nodes: import warnings reach /knit/status as WARN with line and column; the
machine and the budgets are ROS parameters whose errors name them; the rest state refuses an oversized topology."""
import yaml

from knit_interfaces.msg import RestState, Status, Topology
from knit_ros.qos import LATCHED, REST_STATE, STATUS, STATUS_QOS, TOPOLOGY
from knit_ros.testing import Probe, start_node, stop_node
from knit_sim.scene import load_scene, node_parameters

PROGRAM = (";!knitout-2\n;;Machine: SWG091N2\n;;Carriers: 1 2 3\n"
           "inhook 1\nknit + f0 1\nknit + f1 1\nreleasehook 1\n"
           "xfer f2 b2\n"                       # line 8: an empty needle, a no-op
           "x-made-up 7\n"                      # line 9: an unknown extension
           "rack 6\nknit - b-5 1\nrack 0\nknit - f0 1\nouthook 1\n")


def test_pattern_node_publishes_warnings_and_takes_the_machine_parameter(tmp_path, child_env):
    path = tmp_path / "p.k"
    path.write_text(PROGRAM)
    node = start_node("knit_topology.pattern_node", "-p", f"pattern_file:={path}", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        topo = probe.wait_for(lambda: probe.messages(TOPOLOGY), 30, "topology")[-1]
        assert len(topo.loop_row) == 4
        warn = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.level == Status.WARN], 10,
                              "warnings")[-1]
        assert (warn.code, warn.line, warn.column, warn.generation) == ("pattern_warnings", 8, 1, topo.generation)
        assert f"{path}:8:1: warning: transfer from empty needle f2" in warn.message
        assert f"{path}:9:1: warning: extension 'x-made-up'" in warn.message
    finally:
        probe.close()
        stop_node(node)
    # the same program on the legacy profile, chosen in a scene: racking 6 is beyond it, an error naming the line
    scene = tmp_path / "scene.yaml"
    scene.write_text("pattern: {file: p.k, machine: legacy}\n")
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(node_parameters(load_scene(str(scene)))))
    node = start_node("knit_topology.pattern_node", "--params-file", str(params), env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.level == Status.ERROR], 30,
                             "error")[-1]
        assert (err.code, err.line) == ("rack-limit", 10) and "legacy" in err.message
        assert node.poll() is None
    finally:
        probe.close()
        stop_node(node)


def test_budgets_are_node_parameters(tmp_path, child_env):
    path = tmp_path / "big.knit"
    path.write_text("{g*200}*2500\n")
    pattern = start_node("knit_topology.pattern_node", "-p", f"pattern_file:={path}", env=child_env())
    rest = start_node("knit_geometry.rest_state_node", "-p", "max_control_points:=1000", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        probe.subscribe(RestState, REST_STATE, LATCHED)
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS)
                                      if s.level == Status.ERROR and s.node == "pattern"], 30, "pattern error")[-1]
        assert err.code == "too-many-loops" and "max_loops=200,000" in err.message
        path.write_text("{g*20}*20\n")      # 20 x 20: 3,260 control points, over the rest node's 1,000
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS)
                                      if s.level == Status.ERROR and s.node == "rest_state"], 30, "rest error")[-1]
        assert "max_control_points=1,000" in err.message and "3,260 control points" in err.message
        assert probe.messages(REST_STATE) == [] and rest.poll() is None and pattern.poll() is None
    finally:
        probe.close()
        for p in (rest, pattern):
            stop_node(p)
