"""Virtual machine node: knits a pattern (alphabet or knitout) at a machine's pace and publishes its events.

    python -m knit_machine.virtual_machine_node --ros-args -p tying:=rib2x2 -p carriage_speed:=0.5 \
        -p row_time:=1.0 -p "faults:=['dropped_stitch:row=5:needle=3']"

Topics: /knit/machine/{info (latched), state, pass, needle_ops, racking, carriers, row_done, fault}, /knit/status,
/diagnostics. Services: ~/pause, ~/resume (std_srvs/Trigger), ~/set_next_row (SetNextRow, alphabet jobs),
~/load_pattern (LoadPattern: a new job, the machine starts over). The logic is knit_machine.virtual.
"""
from __future__ import annotations

import time

from rclpy.node import Node
from std_srvs.srv import Trigger

from knit_interfaces.srv import LoadPattern, SetNextRow
from knit_ros.node import StatusReporter, run

from . import program as prog_mod
from .events import DONE, JobClock
from .nodeutil import EventPublisher
from .virtual import JOB_DEFAULTS, NODE_PARAMETERS, VirtualMachine, build_job

JOB_DELAY = 0.5  # s from a job's MachineInfo to its first event, so a twin resets before that event arrives


class VirtualMachineNode(Node):
    def __init__(self):
        super().__init__("virtual_machine")
        g = {n: self.declare_parameter(n, v).value for n, v in NODE_PARAMETERS.items()}
        self.status = StatusReporter(self)
        self.out = EventPublisher(self, self.status)
        self.vm: VirtualMachine | None = None
        try:
            path = g["pattern_file"]
            self._load(prog_mod.load_file(path) if path else prog_mod.load_named(g["tying"]),
                       path or f"<tying:{g['tying']}>")
        except (ValueError, OSError, KeyError) as exc:  # PatternError is a ValueError
            self.status.error(getattr(exc, "code", "bad_job"), f"no job: {exc}", source=g["pattern_file"] or g["tying"])
        self.create_service(Trigger, "~/pause", lambda _q, p: self._control(p, "pause"))
        self.create_service(Trigger, "~/resume", lambda _q, p: self._control(p, "resume"))
        self.create_service(SetNextRow, "~/set_next_row", self._srv_next_row)
        self.create_service(LoadPattern, "~/load_pattern", self._srv_load)
        self.create_timer(1.0 / float(g["rate"]), self._tick)
        self.create_timer(1.0 / float(g["state_rate"]), self._state)
        self.create_timer(1.0, lambda: self.vm and self.out.heartbeat(self.vm.state_sample(), self.vm.fault_message))

    def _load(self, program, source: str):
        self.vm, summary, warning = build_job(program, **{n: self.get_parameter(n).value for n in JOB_DEFAULTS})
        if warning:
            self.status.warn("fault_never_happens", warning, source=source)
        self._job_clock, self._announced_done = JobClock(time.monotonic(), JOB_DELAY), False
        self.out.publish(self.vm.start_events())
        self.status.ok(f"job {source}: {summary}", source=source)

    def _tick(self):
        if self.vm is None:
            return
        p = self.get_parameter
        dt, note = self._job_clock.step(time.monotonic(), self.out.listeners(), p("min_subscribers").value,
                                    float(p("start_timeout").value))
        if note:
            self.get_logger().info(note)
        if dt is None:  # waiting for the twin (machine events are not latched)
            return
        vm, before = self.vm, self.vm.state
        self.out.publish(vm.advance(dt))
        if vm.state != before:
            self._state()
        if vm.state == DONE and not self._announced_done:
            self._announced_done = True
            self.status.ok(f"job done: {vm.row} rows knitted in {vm.clock:.1f} s of machine time")

    def _state(self):
        if self.vm is not None:
            self.out.state(self.vm.state_sample())

    def _control(self, resp, action: str):
        if self.vm is None:
            resp.success, resp.message = False, "no job"
            return resp
        resp.success, resp.message = self.vm.control(action)
        if action == "resume":
            self._job_clock.resume(time.monotonic())
        self._state()
        return resp

    def _srv_next_row(self, req, resp):
        err = self.vm.set_next_row(int(req.pattern_row)) if self.vm else "no job"
        resp.success, resp.message = not err, err or f"pattern row {req.pattern_row} next"
        resp.row = self.vm.row if self.vm else 0
        return resp

    def _srv_load(self, req, resp):
        try:
            self._load(prog_mod.load(req.text, req.format or None, source="<service>"), "<service>")
            resp.success, resp.message = True, "ok"
        except (ValueError, KeyError) as exc:
            resp.success, resp.message = False, str(exc)
            self.status.error(getattr(exc, "code", "bad_job"), f"job refused: {exc}", source="<service>")
        resp.generation = 0
        return resp


def main(argv=None):
    return run(VirtualMachineNode, argv)


if __name__ == "__main__":
    main()
