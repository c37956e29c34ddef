"""Size budgets: the sim and the rerun bridge refuse an oversized message from its array sizes, with a status
naming the limit and its parameter, and keep their last good output (knit_ros.limits; README "Limits")."""
import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt
from knit_interfaces.msg import RestState, Status, YarnState
from knit_ros import limits
from knit_ros.msgconv import fill
from knit_ros.qos import LATCHED, REST_STATE, STATUS, STATUS_QOS, STREAM, YARN_STATE
from knit_ros.testing import Probe, start_node, stop_node

SCENE = """
name: tiny
pattern: {tying: jersey}
material: {EA: 20.0, EI: 5.0e-8}
effects: [{gravity: {g: [0.0, -9.81, 0.0]}}, stretching, bending, bindings, {pins: {select: top_row}}]
integrator: {name: implicit_euler, dt: 0.01}
run: {duration: 0, output_rate: 20.0, real_time_factor: 0}
"""


def rest_msg(text, generation):
    msg = fill(RestState(), kg.to_fields(kg.build_rest_state(kt.parse(text), kg.GeometryParams())))
    msg.generation = generation
    return msg


def _errors(probe, node):
    return [s for s in probe.messages(STATUS) if s.level == Status.ERROR and s.node == node]


def test_limit_text_names_count_limit_node_and_parameter():
    with pytest.raises(limits.LimitExceeded) as e:
        limits.check_all({"points": 10_000_000, "yarns": 1}, limits.SIM, node="sim", where="rest state")
    text = str(e.value)
    assert "10,000,000 control points" in text and "100,000" in text
    assert "max_control_points" in text and "`sim`" in text and e.value.code == "limit_exceeded"
    limits.check_all({"points": 10_000_000}, limits.SIM, {"max_control_points": 0})  # 0 switches it off


def test_counts_come_from_sequence_lengths_only():
    msg = RestState()
    fill(msg.yarns, {"points": np.zeros(3 * 7), "point_offsets": np.array([0, 7])})
    assert limits.rest_state_counts(msg) == {"points": 7, "yarns": 1, "constraints": 0, "entries": 0}
    assert limits.yarn_counts(msg)["points"] == 7


def test_sim_refuses_an_oversized_rest_state_and_keeps_simulating(tmp_path, child_env):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(SCENE)
    small, big = rest_msg("gggg\ngggg\ngggg\n", 1), rest_msg(("g" * 8 + "\n") * 8, 2)
    n_small, n_big = len(small.yarns.points) // 3, len(big.yarns.points) // 3
    limit = (n_small + n_big) // 2
    node = start_node("knit_sim.sim_node", "-p", f"scene:={scene}", "-p", f"max_control_points:={limit}",
                      env=child_env())
    probe = Probe()
    try:
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(RestState, REST_STATE, LATCHED)
        pub.publish(small)
        probe.wait_for(lambda: len(probe.messages(YARN_STATE)) >= 2, 60, "states of the small rest state")
        pub.publish(big)
        err = probe.wait_for(lambda: _errors(probe, "sim"), 30, "limit error")[-1]
        assert err.code == "limit_exceeded" and "rest state 2 refused" in err.message
        assert f"{n_big:,} control points" in err.message and "max_control_points" in err.message
        assert err.generation == 1
        n = len(probe.messages(YARN_STATE))
        probe.wait_for(lambda: len(probe.messages(YARN_STATE)) > n + 2, 30, "states still flowing")
        assert {m.rest_generation for m in probe.messages(YARN_STATE)} == {1}
    finally:
        probe.close()
        out = stop_node(node)
    assert node.returncode == 0, out


def test_bridge_refuses_an_oversized_yarn_state(child_env):
    node = start_node("knit_bridge.rerun_node", "-r", "__node:=rerun", "-p", "viewer:=none",
                      "-p", "max_control_points:=50", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(YarnState, YARN_STATE, STREAM)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 30, "bridge subscribing yarn states")
        n = 60
        msg = YarnState(sim_time=0.1)
        msg.yarns = fill(msg.yarns, {"point_offsets": np.array([0, n]), "points": np.zeros(3 * n),
                                     "tension": [0.5], "radius": [1e-4], "linear_density": [1e-5]})
        pub.publish(msg)
        err = probe.wait_for(lambda: _errors(probe, "rerun"), 30, "bridge limit error")[-1]
        assert err.code == "limit_exceeded" and err.source == YARN_STATE
        assert "60 control points" in err.message and "max_control_points" in err.message
    finally:
        probe.close()
        out = stop_node(node)
    assert node.returncode == 0, out


def test_recorder_skips_an_oversized_message_with_an_error_and_records_the_rest(tmp_path, child_env):
    import yaml
    bag = tmp_path / "bag"
    node = start_node("knit_bridge.recorder_node", "-r", "__node:=recorder", "-p", f"bag_dir:={bag}",
                      "-p", "max_message_bytes:=4000", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(YarnState, YARN_STATE, STREAM)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 30, "recorder subscribing yarn states")

        def state(n, t):
            msg = YarnState(sim_time=t)
            msg.yarns = fill(msg.yarns, {"point_offsets": np.array([0, n]), "points": np.zeros(3 * n)})
            return msg
        pub.publish(state(10, 0.1))     # small: recorded
        pub.publish(state(1000, 0.2))   # 24 kB: over the budget; handled after the small one (same topic)
        err = probe.wait_for(lambda: _errors(probe, "recorder"), 30, "recorder limit error")[-1]
        assert err.code == "limit_exceeded" and "max_message_bytes" in err.message and err.source == YARN_STATE
    finally:
        probe.close()
        out = stop_node(node)
    assert node.returncode == 0, out
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts[YARN_STATE] == 1
