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
from .events import DONE, PAUSED, SEQUENCED, MachineProfile, parse_fault
from .nodeutil import EventPublisher
from .virtual import Pace, VirtualMachine


JOB_DELAY = 0.5  # s


class VirtualMachineNode(Node):
    def __init__(self):
        super().__init__("virtual_machine")
        d = self.declare_parameter
        d("pattern_file", "")            # .knit (alphabet) or .k (knitout); empty: the named tying
        d("tying", "jersey20")
        d("carriage_speed", 0.5)         # m/s
        d("row_time", 1.0)               # s, least time per carriage pass
        d("margin", 12)                  # needles the carriage runs past the work
        d("gauge", 10.0)                 # needles per inch
        d("needles_per_bed", 200)
        d("max_rack", 4.0)               # needles
        d("model", "virtual")
        d("faults", [""])                # e.g. ['dropped_stitch:row=5:needle=3', 'carrier_jam:row=8']
        d("rate", 50.0)                  # Hz of the machine clock tick
        d("state_rate", 20.0)            # Hz of MachineState samples
        d("min_subscribers", 1)          # machine events are not latched: wait for this many subscribers on every
        d("start_timeout", 10.0)         # event topic (twin, recorder, rerun), at most this long (s), then knit
        self.status = StatusReporter(self)
        self.out = EventPublisher(self, self.status)
        self.vm: VirtualMachine | None = None
        self._waiting_since = time.monotonic()
        self._last = None
        self._announced_done = False
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        try:
            path = g("pattern_file")
            program = prog_mod.load_file(path) if path else prog_mod.load_named(g("tying"))
            self._load(program, path or f"<tying:{g('tying')}>")
        except (ValueError, OSError, KeyError) as exc:  # PatternError is a ValueError
            self.status.error(getattr(exc, "code", "bad_job"), f"no job: {exc}",
                              source=g("pattern_file") or g("tying"))
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_service(SetNextRow, "~/set_next_row", self._srv_next_row)
        self.create_service(LoadPattern, "~/load_pattern", self._srv_load)
        self.create_timer(1.0 / float(g("rate")), self._tick)
        self.create_timer(1.0 / float(g("state_rate")), self._state)
        self.create_timer(1.0, lambda: self.vm and self.out.heartbeat(self.vm.state_sample(), self.vm.fault_message))

    def _load(self, program, source: str):
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        pace = Pace(float(g("carriage_speed")), float(g("row_time")), int(g("margin")))
        faults = [parse_fault(f) for f in g("faults") if f]
        lo, hi = program.width()
        # beds and racking step from the profile the program was checked against; size and rack limit from parameters
        profile = MachineProfile.for_program(program.topology.profile, lo, hi, program.carriers, model=g("model"),
                                             gauge=float(g("gauge")), needles_per_bed=int(g("needles_per_bed")),
                                             max_rack=float(g("max_rack")))
        late = [f"{f.kind}:row={f.row}" for f in faults if f.row >= program.rows]
        if late:
            self.status.report(1, "fault_never_happens", f"faults {late} are past the job's last row "
                               f"({program.rows - 1}): they will not happen", source=source)
        self.vm = VirtualMachine(program, pace, profile, faults)
        self._last, self._announced_done, self._said_waiting = None, False, False
        self._waiting_since = time.monotonic()
        self.out.publish(self.vm.start_events())
        self.status.ok(f"job {source}: {program.rows} rows ({program.fmt} program), "
                       f"{pace.carriage_speed:g} m/s, >= {pace.row_time:g} s per pass, faults {[f.kind for f in faults]}",
                       source=source)

    def _tick(self):
        vm = self.vm
        if vm is None:
            return
        now = time.monotonic()
        if self._last is None:  # wait for the twin (machine events are not latched)
            want = int(self.get_parameter("min_subscribers").value)
            have = min(self.out.pubs[k].get_subscription_count() for k in SEQUENCED)
            waited = now - self._waiting_since
            # a new job starts JOB_DELAY s after its MachineInfo, so a twin resets before its first event arrives
            timeout = float(self.get_parameter("start_timeout").value)
            if waited < JOB_DELAY or (have < want and waited < timeout):
                if have < want and waited >= JOB_DELAY and not self._said_waiting:
                    self._said_waiting = True
                    self.get_logger().info(f"waiting for {want} subscribers of every machine event topic "
                                           f"({have} now), at most {timeout:g} s")
                return
            self._last = now
        before = vm.state
        events = vm.advance(now - self._last)
        self._last = now
        self.out.publish(events)
        if vm.state != before:
            self._state()
        if vm.state == DONE and not self._announced_done:
            self._announced_done = True
            self.status.ok(f"job done: {vm.row} rows knitted in {vm.clock:.1f} s of machine time")

    def _state(self):
        if self.vm is not None:
            self.out.state(self.vm.state_sample())

    def _srv_pause(self, _req, resp):
        if self.vm is None:
            resp.success, resp.message = False, "no job"
            return resp
        resp.message = self.vm.pause()
        resp.success = self.vm.state == PAUSED
        self._state()
        return resp

    def _srv_resume(self, _req, resp):
        if self.vm is None:
            resp.success, resp.message = False, "no job"
            return resp
        resp.message = self.vm.resume()
        resp.success = resp.message == "resumed"
        self._last = time.monotonic() if self._last is not None else None
        self._state()
        return resp

    def _srv_next_row(self, req, resp):
        err = self.vm.set_next_row(int(req.pattern_row)) if self.vm else "no job"
        resp.success, resp.message = not err, err or f"pattern row {req.pattern_row} next"
        resp.row = self.vm.row if self.vm else 0
        return resp

    def _srv_load(self, req, resp):
        try:
            program = prog_mod.load(req.text, req.format or None, source="<service>")
            self._load(program, "<service>")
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
