"""DMS sim node: latched rest state -> yarn states, /clock and diagnostics at the scene's output rate; a new
topology (heard beside the rest-state node) holds the stepping until its rest state arrives.

The logic (live scene swaps, pacing, verdicts) is knit_sim.live.LiveSim; this node turns messages into calls.
The stepping runs on a thread of its own (knit_ros.ticker), kicked by the output timer, so a rest state, a service
call or a parameter is taken while a step is still working: a new rest state supersedes that step."""
from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from knit_interfaces.msg import RestState, SimDiagnostics, Topology, YarnState
from knit_interfaces.srv import SetPacing, StepN
from knit_ros import limits
from knit_ros.msgconv import arrays
from knit_ros.node import StatusReporter, run
from knit_ros.qos import CLOCK, LATCHED, REST_STATE, SIM_DIAGNOSTICS, STREAM, TOPOLOGY, YARN_STATE
from knit_ros.ticker import Ticker

from . import messages
from .live import LiveSim


class SimNode(Node):
    def __init__(self, **kwargs):  # kwargs: rclpy Node options (context=... in tests)
        super().__init__("sim", **kwargs)
        self.declare_parameter("scene", "")               # scene file or built-in name ("" = embedded default)
        self.declare_parameter("real_time_factor", -1.0)  # overrides the scene's when >= 0 (0 = as fast as possible)
        limits.declare(self, limits.SIM)  # size budgets of a rest state (README "Limits")
        self.status = StatusReporter(self)
        self.live = LiveSim(float(self.get_parameter("real_time_factor").value))
        self.status.verdict(self.live.set_scene(self.get_parameter("scene").value))
        self.add_on_set_parameters_callback(self._on_params)
        self.pub_state = self.create_publisher(YarnState, YARN_STATE, STREAM)
        self.pub_diag = self.create_publisher(SimDiagnostics, SIM_DIAGNOSTICS, STREAM)
        self.pub_clock = self.create_publisher(Clock, CLOCK, 10)
        self.create_subscription(RestState, REST_STATE, self._on_rest, LATCHED, raw=True)  # size check first
        self.create_subscription(Topology, TOPOLOGY, self._on_topology, LATCHED, raw=True)
        self.create_service(Trigger, "~/reset", lambda _q, p: self._answer(p, *self.live.reset()))
        self.create_service(SetBool, "~/pause", lambda q, p: self._answer(p, *self.live.pause(q.data), False))
        self.create_service(StepN, "~/step", self._srv_step)
        self.create_service(SetPacing, "~/set_pacing",
                            lambda q, p: self._answer(p, *self.live.set_pacing(q.real_time_factor), False))
        self._closing = False
        self._stepper = Ticker(self._tick, self._tick_failed, name="sim-stepping")
        self._timer = self.create_timer(self.live.period, self._stepper.kick)
        self.status.ok(self.live.describe(), source=self.live.scene.source)

    def _on_params(self, params):  # setting `scene` swaps it live; a bad one is refused and the current stays
        for p in params:
            refused = self.live.set_scene(p.value) if p.name == "scene" else None
            if refused:
                self.status.verdict(refused)
                return SetParametersResult(successful=False, reason=refused.text)
        self._timer.timer_period_ns = int(self.live.period * 1e9)
        return SetParametersResult(successful=True)

    def _on_rest(self, data: bytes):
        # Budgets (issue 13): the serialized size before deserializing, then the sequence lengths before any array.
        lim, node, msg = limits.values(self, limits.SIM), self.get_name(), None
        try:
            msg = deserialize_message(limits.check_bytes(data, limits.SIM, lim, node=node, where="rest state"),
                                      RestState)
            limits.check_all(limits.rest_state_counts(msg), limits.SIM, lim, node=node, where="rest state")
            fields = arrays(msg)
        except Exception as exc:  # noqa: BLE001 - over budget, bytes that are no RestState, or bad arrays
            what = "rest state" if msg is None else f"rest state {msg.generation}"
            return self.status.verdict(self.live.refused(what, exc, REST_STATE))
        if self.status.verdict(self.live.load_rest(fields, REST_STATE)).code == "ok":
            self._publish()

    def _on_topology(self, data: bytes):
        # Heard beside the rest-state node: stepping holds until the edit's rest state arrives (LiveSim.expect_rest).
        try:
            lim = limits.values(self, limits.SIM)
            msg = deserialize_message(limits.check_bytes(data, limits.SIM, lim, node=self.get_name(),
                                                         where="topology"), Topology)
        except Exception:  # noqa: BLE001 - not ours to judge: the rest-state node reports a bad topology
            return
        self.live.expect_rest(msg.generation)

    def _tick(self):
        if self._closing:
            return
        verdicts = self.live.tick()
        if verdicts is not None:
            self._publish()
            for v in verdicts:
                self.status.verdict(v)

    def _tick_failed(self, exc):  # not a library error (those are verdicts): stop stepping until reset or new rest
        with self.live.lock:
            self.live.runner.failed = f"{type(exc).__name__}: {exc}"
        if self._closing or not self.context.ok():
            return
        self.status.error("sim_failed", f"stepping raised {type(exc).__name__}: {exc}; last good state kept, "
                          f"paused until reset or a new rest state", generation=self.live.generation)

    def _publish(self):
        if self._closing or not self.context.ok():
            return None
        with self.live.lock:  # both threads publish: one snapshot at a time, in the order the states were made
            runner = self.live.runner
            snap = messages.snapshot(runner)
            try:  # a non-finite value never reaches the wire
                self.pub_state.publish(messages.yarn_state(runner, snap))
                self.pub_clock.publish(messages.clock(snap))
                diag = messages.diagnostics(runner, snap)    # after the state: it need not wait for the energies
            except ValueError as exc:
                return self.status.error("non_finite_state", str(exc), generation=self.live.generation)
            self.pub_diag.publish(diag)

    def close(self):  # stop kicking, then wait for the tick in progress (it publishes nothing now)
        self._closing = True
        self._timer.cancel()
        self._stepper.close()

    def _answer(self, resp, success, message, publish=True):
        resp.success, resp.message = success, message
        if success and publish:
            self._publish()
        return resp

    def _srv_step(self, req, resp):
        self._answer(resp, *self.live.step(req.steps), publish=False)
        if self.live.runner.ready:
            resp.sim_time = self.live.runner.sim.state.t
            self._publish()
        return resp


def main(argv=None):
    return run(SimNode, argv)


if __name__ == "__main__":
    main()
