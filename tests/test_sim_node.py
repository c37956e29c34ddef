"""DMS sim node as its own process: yarn states from a rest state, services, and never a bad state on the wire."""
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import SetBool, Trigger

import knit_geometry as kg
import knit_topology as kt
from knit_interfaces.msg import RestState, SimDiagnostics, Status, Topology, YarnState
from knit_interfaces.srv import StepN
from knit_ros.msgconv import fill
from knit_ros.qos import LATCHED, REST_STATE, SIM_DIAGNOSTICS, STATUS, STATUS_QOS, STREAM, TOPOLOGY, YARN_STATE
from knit_ros.testing import Probe, start_node, stop_node

SCENE = """
name: tiny
pattern: {tying: jersey}
material: {EA: 20.0, EI: 5.0e-8}
effects:
  - gravity: {g: [0.0, -9.81, 0.0]}
  - stretching
  - bending
  - damping: {relaxation_time: 1.0e-3}
  - bindings
  - pins: {select: top_row}
integrator: {name: implicit_euler, dt: 0.01}
run: {duration: 0, output_rate: 20.0, real_time_factor: 0}
"""


def rest_msg(text="gggg\ngggg\ngggg\n", generation=1, **geometry):
    rest = kg.build_rest_state(kt.parse(text), kg.GeometryParams(**geometry))
    msg = fill(RestState(), kg.to_fields(rest))
    msg.generation = generation
    return msg


def _call(probe, srv_type, name, request, timeout=30):
    client = probe.node.create_client(srv_type, name)
    probe.wait_for(client.service_is_ready, timeout, f"service {name}")
    future = client.call_async(request)
    probe.wait_for(future.done, timeout, f"reply of {name}")
    return future.result()


@pytest.fixture
def sim(tmp_path, child_env):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(SCENE)
    node = start_node("knit_sim.sim_node", "-p", f"scene:={scene}", env=child_env())
    probe = Probe()
    probe.subscribe(YarnState, YARN_STATE, STREAM)
    probe.subscribe(SimDiagnostics, SIM_DIAGNOSTICS, STREAM)
    probe.subscribe(Status, STATUS, STATUS_QOS)
    probe.rest_pub = probe.node.create_publisher(RestState, REST_STATE, LATCHED)
    probe.tmp = tmp_path
    yield probe
    probe.close()
    out = stop_node(node)
    assert node.returncode == 0, out


def _states(probe, generation):
    return [m for m in probe.messages(YARN_STATE) if m.rest_generation == generation]


def _errors(probe, code=None):
    return [s for s in probe.messages(STATUS) if s.level == Status.ERROR and s.node == "sim"
            and (code is None or s.code == code)]


def test_states_diagnostics_and_only_the_scene_effects(sim):
    sim.rest_pub.publish(rest_msg())
    states = sim.wait_for(lambda: len(_states(sim, 1)) >= 5 and _states(sim, 1), 60, "5 yarn states")
    times = [m.sim_time for m in states]
    assert times == sorted(times) and times[-1] > times[0]
    q = np.frombuffer(states[-1].yarns.points, np.float64)
    v = np.frombuffer(states[-1].yarns.velocities, np.float64)
    assert q.size == v.size == 3 * np.frombuffer(states[-1].yarns.point_offsets, np.uint32)[-1]
    assert np.isfinite(q).all() and np.isfinite(v).all()
    diag = sim.wait_for(lambda: sim.messages(SIM_DIAGNOSTICS), 10, "diagnostics")[-1]
    assert list(diag.effect_names) == ["gravity", "stretching", "bending", "damping", "bindings", "pins",
                                       "assembly", "factorization", "solve", "line_search"]
    assert np.isfinite(diag.effect_energy).all() and np.isfinite(diag.kinetic_energy)
    assert all(t >= 0 for t in diag.effect_time) and diag.effect_time[1] > 0  # stretching was evaluated
    assert diag.constraint_residual < 1e-9 and diag.integrator == "implicit_euler"


@pytest.mark.parametrize("spoil, code_word", [
    (lambda m: m.yarns.points.__setitem__(5, float("nan")), "not finite"),
    (lambda m: setattr(m.yarns, "points", m.yarns.points[:-3]), "points"),
    (lambda m: m.yarns.radius.__setitem__(0, -1e-4), "radius"),
    (lambda m: setattr(m.yarns, "point_offsets", []), "point_offsets"),
])
def test_bad_rest_state_is_refused_and_last_good_state_kept(sim, spoil, code_word):
    sim.rest_pub.publish(rest_msg())
    sim.wait_for(lambda: len(_states(sim, 1)) >= 2, 60, "states of the good rest state")
    bad = rest_msg(generation=2)
    spoil(bad)
    sim.rest_pub.publish(bad)
    err = sim.wait_for(lambda: _errors(sim), 30, "error status")[-1]
    assert "rest state 2 refused" in err.message and code_word in err.message and err.generation == 1
    n = len(_states(sim, 1))
    sim.wait_for(lambda: len(_states(sim, 1)) > n + 2, 30, "states still flowing from the last good model")
    assert not _states(sim, 2)
    last = np.frombuffer(_states(sim, 1)[-1].yarns.points, np.float64)
    assert np.isfinite(last).all()


def test_an_announced_edit_whose_rest_state_never_comes_holds_the_stream_only_briefly(sim):
    """A new topology holds the stepping until its rest state arrives (knit_sim.runner.EDIT_HOLD); one that never
    gets a rest state (the rest-state node refused it) must not stop the stream."""
    sim.rest_pub.publish(rest_msg())
    sim.wait_for(lambda: len(_states(sim, 1)) >= 2, 60, "first states")
    topo_pub = sim.node.create_publisher(Topology, TOPOLOGY, LATCHED)
    sim.wait_for(lambda: topo_pub.get_subscription_count() > 0, 30, "the sim node's topology subscription")
    topo_pub.publish(Topology(generation=5))
    n, t = len(_states(sim, 1)), _states(sim, 1)[-1].sim_time
    arrivals = []                                # (monotonic s, states so far): when each new state came in
    sim.wait_for(lambda: arrivals.append((time.monotonic(), len(_states(sim, 1)))) or
                 (len(_states(sim, 1)) > n + 5 and _states(sim, 1)[-1].sim_time > t), 30,
                 "states flowing again after the hold")
    changes = [a for (a, k), (_, k2) in zip(arrivals, arrivals[1:]) if k2 != k]
    assert max(np.diff([arrivals[0][0]] + changes)) > 0.25    # the hold (0.5 s): 0.05 s between states otherwise
    assert not _errors(sim)


def test_services_pause_step_reset_and_bad_scene_parameter(sim):
    sim.rest_pub.publish(rest_msg())
    sim.wait_for(lambda: len(_states(sim, 1)) >= 2, 60, "first states")
    assert _call(sim, SetBool, "/sim/pause", SetBool.Request(data=True)).success
    t_paused = _call(sim, StepN, "/sim/step", StepN.Request(steps=0)).sim_time
    reply = _call(sim, StepN, "/sim/step", StepN.Request(steps=3))
    assert reply.success and reply.sim_time == pytest.approx(t_paused + 0.03, abs=1e-9)
    assert _call(sim, Trigger, "/sim/reset", Trigger.Request()).success
    sim.wait_for(lambda: [m for m in _states(sim, 1) if m.sim_time == 0.0], 10, "state at t = 0 after reset")

    # A non-physical scene is refused through the parameter service; the node keeps the current scene.
    bad = sim.tmp / "bad.yaml"
    bad.write_text(SCENE.replace("EA: 20.0", "EA: -20.0"))
    value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(bad))
    result = _call(sim, SetParameters, "/sim/set_parameters",
                   SetParameters.Request(parameters=[Parameter(name="scene", value=value)])).results[0]
    assert not result.successful and "EA" in result.reason
    assert "EA" in sim.wait_for(lambda: _errors(sim), 10, "scene error")[-1].message
    assert _call(sim, SetBool, "/sim/pause", SetBool.Request(data=False)).success
    n = len(_states(sim, 1))
    sim.wait_for(lambda: len(_states(sim, 1)) > n + 2, 30, "running again on the old scene")


def test_integrator_failure_keeps_last_good_state(tmp_path, child_env):
    # A step floor equal to dt and a huge sudden load: the first rejected step cannot be retried smaller.
    scene = tmp_path / "fail.yaml"
    scene.write_text(SCENE.replace("dt: 0.01}", "dt: 0.01, dt_min: 0.01, max_newton: 1}")
                     .replace("  - pins: {select: top_row}", "  - pins: {select: top_row}\n"
                              "  - load: {select: bottom_row, force: [0.0, 0.0, 1.0e6]}"))
    node = start_node("knit_sim.sim_node", "-p", f"scene:={scene}", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(RestState, REST_STATE, LATCHED)
        pub.publish(rest_msg())
        err = probe.wait_for(lambda: _errors(probe, "integrator_failed"), 60, "integrator failure")[-1]
        assert "last good state kept" in err.message
        states = probe.wait_for(lambda: _states(probe, 1), 10, "the kept state")
        for m in states:
            assert np.isfinite(np.frombuffer(m.yarns.points, np.float64)).all()
        assert _call(probe, Trigger, "/sim/reset", Trigger.Request()).success  # alive and serving
    finally:
        probe.close()
        stop_node(node)


def test_a_struggling_step_is_reported_while_the_node_keeps_publishing(tmp_path, child_env):
    # A huge sudden load and one Newton iteration per attempt: steps are rejected and dt halves; the node says so
    # on /knit/status and in the diagnostics' dt while it keeps ticking (bounded work per tick).
    scene = tmp_path / "struggle.yaml"
    scene.write_text(SCENE.replace("dt: 0.01}", "dt: 0.01, max_newton: 1, max_rejections: 30, dt_min: 1.0e-12}")
                     .replace("  - pins: {select: top_row}", "  - pins: {select: top_row}\n"
                              "  - load: {select: bottom_row, force: [0.0, 0.0, 1.0e6]}"))
    node = start_node("knit_sim.sim_node", "-p", f"scene:={scene}", env=child_env())
    probe = Probe()
    try:
        probe.subscribe(SimDiagnostics, SIM_DIAGNOSTICS, STREAM)
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(RestState, REST_STATE, LATCHED)
        pub.publish(rest_msg())
        warn = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.code == "struggling"], 60,
                              "a 'struggling' warning")[-1]
        assert warn.level == Status.WARN and "rejected" in warn.message and "dt now" in warn.message
        probe.wait_for(lambda: [d for d in probe.messages(SIM_DIAGNOSTICS) if d.rejected_steps > 0], 30,
                       "diagnostics that show the rejections")
        n = len(probe.messages(SIM_DIAGNOSTICS))
        probe.wait_for(lambda: len(probe.messages(SIM_DIAGNOSTICS)) > n + 3, 30, "diagnostics still flowing")
        assert "dt=" in warn.message and "Newton" in warn.message              # the failed attempt and why
    finally:
        probe.close()
        stop_node(node)
