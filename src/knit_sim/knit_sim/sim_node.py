"""DMS sim node: latched rest state -> yarn states, /clock and diagnostics at the scene's output rate."""
from __future__ import annotations

import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from knit_interfaces.msg import RestState, SimDiagnostics, YarnState
from knit_interfaces.srv import SetPacing, StepN
from knit_ros.msgconv import arrays, fill
from knit_ros import limits
from knit_ros.node import StatusReporter, run
from knit_ros.qos import LATCHED, REST_STATE, SIM_DIAGNOSTICS, STREAM, YARN_STATE

from .errors import KnitSimError
from .runner import SimRunner
from .scene import SceneError, load_scene


class SimNode(Node):
    def __init__(self):
        super().__init__("sim")
        self.declare_parameter("scene", "")               # scene file or built-in name ("" = embedded default)
        self.declare_parameter("real_time_factor", -1.0)  # overrides the scene's when >= 0 (0 = as fast as possible)
        limits.declare(self, limits.SIM)  # size budgets of a rest state (README "Limits")
        self.status = StatusReporter(self)
        self._last_rest = None  # message fields of the last good rest state (rebuilt on a scene change)
        self._warned = 0.0      # monotonic time of the last "struggling" warning
        self._warned_at = 0     # rejected steps counted at that warning
        self.scene = load_scene(None)  # the embedded default until the `scene` parameter names a good one
        self.runner = SimRunner(self.scene)
        self.period = 1.0 / self.scene.output_rate  # s; _set_scene updates it for a good scene
        self._rtf_override = float(self.get_parameter("real_time_factor").value)
        self._set_scene(self.get_parameter("scene").value)
        self.add_on_set_parameters_callback(self._on_params)
        self.pub_state = self.create_publisher(YarnState, YARN_STATE, STREAM)
        self.pub_diag = self.create_publisher(SimDiagnostics, SIM_DIAGNOSTICS, STREAM)
        self.pub_clock = self.create_publisher(Clock, "/clock", 10)
        self.create_subscription(RestState, REST_STATE, self._on_rest_raw, LATCHED, raw=True)  # size check first
        self.create_service(Trigger, "~/reset", self._srv_reset)
        self.create_service(SetBool, "~/pause", self._srv_pause)
        self.create_service(StepN, "~/step", self._srv_step)
        self.create_service(SetPacing, "~/set_pacing", self._srv_pacing)
        self._timer = self.create_timer(self.period, self._tick)
        self.status.ok(f"scene {self.scene.name}: effects {[e.name for e in self.scene.effects]}, "
                       f"output {self.scene.output_rate:g} Hz, waiting for a rest state", source=self.scene.source)

    # -- scene (live: setting the `scene` parameter swaps it; a bad one is refused and the current stays) ----------
    def _set_scene(self, ref: str) -> str:
        """Load a scene and rebuild the model on the current rest state; returns an error text or ''."""
        try:
            scene = load_scene(ref or None)
            runner = SimRunner(scene)
            if self.runner.rest is not None:
                runner.load_rest(self._last_rest)
        except (SceneError, KnitSimError, ValueError) as exc:
            self.status.error(getattr(exc, "code", "bad_scene"), f"scene {ref!r} refused: {exc}",
                              source=getattr(exc, "source", ref) or ref)
            return str(exc)
        self.scene, self.runner = scene, runner
        if self._rtf_override >= 0:
            runner.real_time_factor = self._rtf_override
        self.period = 1.0 / scene.output_rate
        if getattr(self, "_timer", None) is not None:
            self._timer.timer_period_ns = int(self.period * 1e9)
        return ""

    def _on_params(self, params):
        from rcl_interfaces.msg import SetParametersResult
        for p in params:
            if p.name == "scene":
                err = self._set_scene(p.value)
                if err:
                    return SetParametersResult(successful=False, reason=err)
        return SetParametersResult(successful=True)

    # -- inputs --------------------------------------------------------------------------------------------------
    # -- size check (issue 13): the serialized size before deserializing, then the array sizes before any work --
    def _on_rest_raw(self, data: bytes):
        from rclpy.serialization import deserialize_message
        try:
            limits.check_bytes(data, limits.SIM, limits.values(self, limits.SIM), node=self.get_name(),
                               where="rest state")
            msg = deserialize_message(data, RestState)
        except Exception as exc:  # noqa: BLE001 - over budget, or bytes that are no RestState
            self.status.error(getattr(exc, "code", "bad_rest_state"), f"rest state refused: {exc}", source=REST_STATE,
                              generation=self.runner.rest.generation if self.runner.rest else 0)
            return
        self._on_rest(msg)
    # -- end size check --

    def _on_rest(self, msg: RestState):
        try:
            t0 = time.perf_counter()
            # -- size check (issue 13): counted from the sequence lengths, before any array is read --
            limits.check_all(limits.rest_state_counts(msg), limits.SIM, limits.values(self, limits.SIM),
                             node=self.get_name(), where="rest state")
            # -- end size check --
            fields = arrays(msg)
            carried = self.runner.load_rest(fields)
            self._last_rest, self._warned_at = fields, 0
        except (KnitSimError, SceneError, ValueError) as exc:
            self.status.error(getattr(exc, "code", "bad_rest_state"),
                              f"rest state {msg.generation} refused: {exc}", source=REST_STATE,
                              generation=self.runner.rest.generation if self.runner.rest else 0)
            return
        m = self.runner.model
        self.status.ok(f"model for rest state {msg.generation}: {m.n_points} control points, "
                       f"{m.n_constraints} constraint rows, {m.integrator}, built in "
                       f"{time.perf_counter() - t0:.3f} s; {carried} control point(s) kept their state",
                       generation=msg.generation)
        self._publish()

    def _tick(self):
        r = self.runner
        if not r.ready or r.paused or r.failed or r.done:
            return
        # bounded work per tick: about one output period of stepping, then publish what there is
        try:
            if r.real_time_factor > 0:
                r.advance_paced(r.real_time_factor * self.period, budget=self.period)
            else:  # as fast as possible
                r.advance(1e9, budget=self.period)
        except KnitSimError as exc:
            self.status.error("integrator_failed", f"{exc}; last good state kept, paused until reset or a new "
                              f"rest state", generation=r.rest.generation)
        self._publish()
        now = time.monotonic()
        if r.sim.rejections > self._warned_at and now - self._warned > 1.0:   # within a second, not every tick
            self._warned, self._warned_at = now, r.sim.rejections
            self.status.warn("struggling", f"step rejected ({r.sim.rejections} so far), dt now {r.sim.h:.3g} s: "
                             f"{r.sim.last_rejection}", generation=r.rest.generation)
        if r.done:
            self.status.ok(f"scene duration {self.scene.duration:g} s reached", generation=r.rest.generation)

    # -- outputs -------------------------------------------------------------------------------------------------
    def _publish(self):
        r = self.runner
        s = r.sim.state
        try:
            msg = fill(YarnState(), {"sim_time": s.t, "rest_generation": r.rest.generation,
                                     "yarns": r.yarn_fields()})
        except ValueError as exc:  # a non-finite value never reaches the wire
            self.status.error("non_finite_state", str(exc), generation=r.rest.generation)
            return
        stamp = _stamp(s.t)
        msg.header.stamp = stamp
        msg.header.frame_id = "fabric"
        self.pub_state.publish(msg)
        self.pub_clock.publish(Clock(clock=stamp))
        diag = fill(SimDiagnostics(), r.diagnostics())
        diag.header.stamp = stamp
        self.pub_diag.publish(diag)

    # -- services ------------------------------------------------------------------------------------------------
    def _srv_reset(self, _req, resp):
        self.runner.reset()
        resp.success = self.runner.ready
        resp.message = "reset to the rest state" if resp.success else "no model yet"
        if resp.success:
            self._publish()
        return resp

    def _srv_pause(self, req, resp):
        self.runner.paused = bool(req.data)
        resp.success, resp.message = True, "paused" if req.data else "running"
        return resp

    def _srv_step(self, req, resp):
        r = self.runner
        if not r.ready:
            resp.success, resp.message = False, "no model yet"
            return resp
        try:
            r.step_n(req.steps)
            resp.success, resp.message = True, f"{req.steps} step(s)"
        except KnitSimError as exc:
            resp.success, resp.message = False, str(exc)
        resp.sim_time = r.sim.state.t
        self._publish()
        return resp

    def _srv_pacing(self, req, resp):
        if not req.real_time_factor >= 0:  # also refuses NaN
            resp.success, resp.message = False, f"real_time_factor must be >= 0, got {req.real_time_factor}"
            return resp
        self.runner.real_time_factor = float(req.real_time_factor)
        resp.success, resp.message = True, f"real_time_factor {req.real_time_factor:g}"
        return resp


def _stamp(t: float):
    from builtin_interfaces.msg import Time
    sec = int(t)
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def main(argv=None):
    return run(SimNode, argv)


if __name__ == "__main__":
    main()
