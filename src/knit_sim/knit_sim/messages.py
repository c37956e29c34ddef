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
        return _outputs(runner)


def _outputs(runner):
    s, m = runner.sim.state, runner.sim.model     # read once: the stepping thread replaces them without the lock
    state = fill(YarnState(), {"sim_time": s.t, "rest_generation": runner.rest.generation,
                               "yarns": runner.yarn_fields(s)})
    sec = int(s.t)
    state.header.stamp = stamp = Time(sec=sec, nanosec=int(round((s.t - sec) * 1e9)) % 1_000_000_000)
    state.header.frame_id = "fabric"
    diag = fill(SimDiagnostics(), runner.diagnostics(s, m))
    diag.header.stamp = stamp
    return state, Clock(clock=stamp), diag
