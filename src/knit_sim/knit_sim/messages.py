"""The sim node's outgoing messages from a SimRunner: yarn state, /clock and diagnostics, stamped with the
simulated time. No rclpy (generated message classes only), so the node stays a thin adapter."""
from __future__ import annotations

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock

from knit_interfaces.msg import SimDiagnostics, YarnState
from knit_ros.msgconv import fill


def outputs(runner) -> tuple[YarnState, Clock, SimDiagnostics]:
    """Raises ValueError (before anything is built) if the state holds a non-finite value. One consistent
    snapshot: the runner's lock is held, so a model swapped in by another thread is either all in or not yet."""
    with runner.lock:
        snap = snapshot(runner)
        return yarn_state(runner, snap), clock(snap), diagnostics(runner, snap)


def snapshot(runner):
    """(state, model) read once: the stepping thread replaces them without the lock."""
    return runner.sim.state, runner.sim.model


def _stamp(t: float) -> Time:
    sec = int(t)
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def yarn_state(runner, snap) -> YarnState:
    s = snap[0]
    state = fill(YarnState(), {"sim_time": s.t, "rest_generation": runner.rest.generation,
                               "yarns": runner.yarn_fields(s)})
    state.header.stamp = _stamp(s.t)
    state.header.frame_id = "fabric"
    return state


def clock(snap) -> Clock:
    return Clock(clock=_stamp(snap[0].t))


def diagnostics(runner, snap) -> SimDiagnostics:
    """After the yarn state: a new model's first diagnostics evaluate its energies, which its yarn state need
    not wait for."""
    diag = fill(SimDiagnostics(), runner.diagnostics(*snap))
    diag.header.stamp = _stamp(snap[0].t)
    return diag
