"""The virtual knitting machine: runs a Program at a machine's pace and emits its events. Pure (no ROS, no clock).

``vm.advance(dt)`` moves the machine clock by dt seconds and returns the events that happened meanwhile, so a
node drives it from a timer and a test drives it with fixed steps. The carriage crosses the working needles
plus ``margin`` needles on each side at ``carriage_speed``; a pass takes at least ``row_time``. Faults on request
(``Fault``): a dropped stitch (the needle drops its loops instead of knitting; knitting goes on, WARNING), a
carrier jam (the carriage stops before the needle; RECOVERABLE, PAUSED until ``resume()``, which finishes the
pass), a rack beyond the machine's limit (refused; CRITICAL, ERROR until ``resume()``, which skips the bad rack).
A program that racks beyond the profile's limit raises the same fault by itself.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from .events import (CRITICAL, DONE, DROP, END, ERROR, IDLE, KIND_KNIT, KNITTING, PAUSED, READY, RECOVERABLE,
                     START, WARNING, Event, Fault, MachineProfile, parse_fault)
from .program import Carrier, Op, Pass, Program, Rack


@dataclass(frozen=True)
class Pace:
    carriage_speed: float = 0.5   # m/s (a hand-driven Brother carriage: about 0.3-1 m/s)
    row_time: float = 1.0         # s, least time per pass (turnaround included)
    margin: int = 12              # needles the carriage runs past the working needles (AYAB: 12)

    def __post_init__(self):
        for name in ("carriage_speed", "row_time"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v == v and 0 < v < 1e6):
                raise ValueError(f"pace: {name} must be a positive number, got {v!r}")
        if not (0 <= int(self.margin) <= 1000):
            raise ValueError(f"pace: margin must be 0..1000 needles, got {self.margin!r}")


# A job's settings (the virtual machine node's parameters of the same names): pace, the machine's size and rack
# limit (its beds and racking step come from the profile the program was checked against) and faults on request.
JOB_DEFAULTS = {
    "carriage_speed": 0.5,   # m/s
    "row_time": 1.0,         # s, least time per carriage pass
    "margin": 12,            # needles the carriage runs past the work
    "gauge": 10.0,           # needles per inch
    "needles_per_bed": 200,
    "max_rack": 4.0,         # needles
    "model": "virtual",
    "faults": [""],          # e.g. ['dropped_stitch:row=5:needle=3', 'carrier_jam:row=8']; "" entries are ignored
}


# The virtual machine node's parameters: the job's settings plus the node's own.
NODE_PARAMETERS = {"pattern_file": "",   # .knit (alphabet) or .k (knitout); empty: the named tying
                   "tying": "jersey20", **JOB_DEFAULTS,
                   "rate": 50.0, "state_rate": 20.0,  # Hz of the machine clock tick and of MachineState samples
                   "min_subscribers": 1,   # machine events are not latched: wait for this many subscribers on
                   "start_timeout": 10.0}  # every event topic (twin, recorder, rerun), at most this long (s)


def build_job(program: Program, **settings) -> tuple["VirtualMachine", str, str]:
    """A virtual machine for a program with JOB_DEFAULTS-named settings; returns it, a one-line summary and a
    warning ('' when none). Raises ValueError (bad pace or fault spec)."""
    s = {**JOB_DEFAULTS, **settings}
    pace = Pace(float(s["carriage_speed"]), float(s["row_time"]), int(s["margin"]))
    faults = [parse_fault(f) for f in s["faults"] if f]
    lo, hi = program.width()
    profile = MachineProfile.for_program(program.topology.profile, lo, hi, program.carriers, model=s["model"],
                                         gauge=float(s["gauge"]), needles_per_bed=int(s["needles_per_bed"]),
                                         max_rack=float(s["max_rack"]))
    late = [f"{f.kind}:row={f.row}" for f in faults if f.row >= program.rows]
    warning = (f"faults {late} are past the job's last row ({program.rows - 1}): they will not happen"
               if late else "")
    summary = (f"{program.rows} rows ({program.fmt} program), {pace.carriage_speed:g} m/s, "
               f">= {pace.row_time:g} s per pass, faults {[f.kind for f in faults]}")
    return VirtualMachine(program, pace, profile, faults), summary, warning


class VirtualMachine:
    def __init__(self, program: Program, pace: Pace = Pace(), profile: MachineProfile | None = None,
                 faults: tuple[Fault, ...] | list = ()):
        self.program = program
        self.pace = pace
        lo, hi = program.width()
        # by default the machine the program was checked against (its knit_topology profile)
        self.profile = profile or MachineProfile.for_program(program.topology.profile, lo, hi, program.carriers)
        self.faults = list(faults)
        self.clock = 0.0            # s, machine time (frozen while paused)
        self.seq = 0
        self.state = READY
        self.row = 0                # rows done
        self.pass_id = 0
        self.rack = 0.0
        self.carriers_in: list[str] = []
        self.side = -1              # the carriage starts left of the needles (moves +1 first)
        self.x = 0.0                # carriage position, needles
        self.speed = 0.0
        self.direction = 0
        self.fault_message = ""
        self._next_chunk = 0
        self._order_override: int | None = None
        self._queue: deque = deque()   # (t, Event | callable)
        self._t_free = 0.0             # when the machine can start the next step
        self._halt_at: float | None = None
        self._row_passes: list[int] = []
        self.dropped: list[tuple[int, int, int]] = []  # (row, bed, needle) of dropped stitches
        self._rows_planned = 0
        self._aborted = False
        first = next((s for c in program.chunks for s in c if isinstance(s, Pass) and s.kind == KIND_KNIT), None)
        self.side = -(first.direction if first is not None else 1)

    # -- control -------------------------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.state == DONE

    def pause(self) -> str:
        if self.state == KNITTING or self.state == READY:
            self.state = PAUSED
            return "paused"
        return f"not knitting (state {self.state})"

    def resume(self) -> str:
        if self.state not in (PAUSED, ERROR):
            return "not paused"
        if self._aborted:
            return "cannot resume: the job itself racks beyond the machine's limit (load another job)"
        if self._halt_at is not None:  # re-time what was left of the interrupted pass from now
            shift = self.clock - self._halt_at
            self._queue = deque((t + shift, e) for t, e in self._queue)
            self._t_free += shift
            self._halt_at = None
        self._t_free = max(self._t_free, self.clock)
        self.state = KNITTING
        self.fault_message = ""
        return "resumed"

    def control(self, action: str) -> tuple[bool, str]:
        """'pause' or 'resume' as a service asks it: (done, what happened)."""
        message = self.pause() if action == "pause" else self.resume()
        return (self.state == PAUSED if action == "pause" else message == "resumed"), message

    def set_next_row(self, pattern_row: int) -> str:
        """Knit this pattern row next (alphabet jobs); '' on success, else why not."""
        if not self.program.reorderable:
            return "this job's rows cannot be reordered (knitout programs carry their own sequence)"
        knit_chunks = [i for i, c in enumerate(self.program.chunks) if any(
            isinstance(s, Pass) and s.kind == KIND_KNIT for s in c)]
        if not 0 <= pattern_row < len(knit_chunks):
            return f"pattern row {pattern_row} is outside 0..{len(knit_chunks) - 1}"
        self._order_override = knit_chunks[pattern_row]
        return ""

    # -- running -------------------------------------------------------------------------------------------------
    def start_events(self) -> list[Event]:
        return [self.profile.info(self.pace)]

    def advance(self, dt: float) -> list[Event]:
        if not dt >= 0:
            raise ValueError(f"advance: dt must be >= 0 s, got {dt!r}")
        out: list[Event] = []
        if self.state in (PAUSED, ERROR, DONE):
            return out
        self.state = KNITTING
        self.clock += dt
        while True:
            if not self._queue and not self._schedule():
                break
            t, item = self._queue[0]
            if t > self.clock + 1e-12:
                break
            self._queue.popleft()
            ev = item() if callable(item) else item
            if ev is None:
                continue
            ev.t = t
            if ev.kind in ("pass", "op", "rack", "carrier", "row_done", "fault"):
                self.seq += 1
                ev.data["seq"] = self.seq
            out.append(ev)
            if ev.kind == "fault" and ev.data["severity"] >= RECOVERABLE:
                self.state = PAUSED if ev.data["severity"] == RECOVERABLE else ERROR
                self._halt_at = t
                self.clock = t
                self.speed = 0.0
                break
        if not self._queue and self._next_chunk >= len(self.program.chunks) and self._order_override is None \
                and self.state == KNITTING:
            self.state = DONE
            self.speed = 0.0
        return out

    def state_sample(self) -> dict:
        """MachineState fields now."""
        return {"seq": self.seq, "state": self.state, "carriage": "virtual",
                "carriage_position": self.x * self.profile.needle_pitch, "carriage_needle": float(self.x),
                "direction": int(self.direction if self.speed else 0), "racking": float(self.rack),
                "row": int(self.row), "pass_id": int(self.pass_id), "active_carriers": list(self.carriers_in),
                "speed": float(self.speed)}

    # -- scheduling ----------------------------------------------------------------------------------------------
    def _schedule(self) -> bool:
        """Queue the next chunk's events; False when the job is over."""
        if self._order_override is not None:
            i, self._order_override = self._order_override, None
        elif self._next_chunk < len(self.program.chunks):
            i = self._next_chunk
        else:
            return False
        self._next_chunk = i + 1
        t = max(self._t_free, self.clock)
        f = self._fault("rack_beyond_limit")
        if f is not None:  # the operator / program asks for one rack step too many before this row
            self.faults.remove(f)
            self._queue.append((t, self._rack_fault(self.profile.max_rack + (self.profile.rack_step or 1.0))))
        for step in self.program.chunks[i]:
            if isinstance(step, Rack):
                t = self._queue_rack(step, t)
            elif isinstance(step, Carrier):
                self._queue.append((t, self._carrier_event(step)))
            else:
                t = self._queue_pass(step, t)
        self._t_free = t
        return bool(self._queue) or self._schedule()

    def _fault(self, kind: str) -> Fault | None:
        for f in self.faults:
            if f.kind == kind and f.row == self._rows_planned:
                return f
        return None

    def _queue_rack(self, step: Rack, t: float) -> float:
        if not self.profile.rack_allowed(step.to):
            self._queue.append((t, self._rack_fault(step.to, abort=True)))
            return t
        self._queue.append((t, lambda to=step.to: self._rack_event(to)))
        return t + 0.05 * self.pace.row_time  # racking takes a moment

    def _rack_fault(self, to: float, abort: bool = False):
        def make():
            if abort:
                self._aborted = True
                self._queue.clear()
                self._next_chunk = len(self.program.chunks)
            what = "the job cannot go on" if abort else "resume skips the bad racking"
            p = self.profile
            why = (f"is beyond the machine's limit of ±{p.max_rack:g} needles" if abs(to) > p.max_rack + 1e-9 else
                   f"is not a multiple of the machine's racking step {p.rack_step:g}")
            return self._fault_event(CRITICAL, "RACK_OUT_OF_RANGE",
                                     f"racking {to:g} {why} (before row {self.row}); racking refused, machine "
                                     f"stopped ({what})", None, 0)
        return make

    def _rack_event(self, to: float) -> Event:
        ev = Event("rack", {"from_rack": float(self.rack), "to_rack": float(to), "before_pass": self.pass_id})
        self.rack = to
        return ev

    def _carrier_event(self, step: Carrier):
        def make():
            for c in step.carriers:
                if step.event in (0, 2) and c not in self.carriers_in:
                    self.carriers_in.append(c)
                elif step.event in (1, 4) and c in self.carriers_in:
                    self.carriers_in.remove(c)
            return Event("carrier", {"event": step.event, "carriers": list(step.carriers),
                                     "before_pass": self.pass_id})
        return make

    def _queue_pass(self, p: Pass, t0: float) -> float:
        # A pattern row whose carriage is on the wrong side is knitted the other way (single yarn: alternate).
        if p.kind == KIND_KNIT and self.program.reorderable and p.direction == self.side:
            p = p.reversed()
        row = self._rows_planned
        pid_holder = {}
        d = p.direction
        pos = [o.position(p.racking) for o in p.ops] or [0.0]
        lo, hi = min(pos) - self.pace.margin, max(pos) + self.pace.margin
        x0, x1 = (lo, hi) if d > 0 else (hi, lo)
        pitch = self.profile.needle_pitch
        v = self.pace.carriage_speed / pitch  # needles/s
        travel = abs(x1 - x0) / v
        duration = max(travel, self.pace.row_time)
        forms = p.kind == KIND_KNIT and p.forms_loops
        jam = self._fault("carrier_jam") if forms else None
        drop = self._fault("dropped_stitch") if forms else None
        loop_needles = [o.needle for o in p.ops if o.forms_loop]
        mid = loop_needles[len(loop_needles) // 2] if loop_needles else None
        for f in (jam, drop):
            if f is not None:
                self.faults.remove(f)
                if f.needle is None:
                    f.needle = mid
                elif f.needle not in loop_needles:  # the fault happens at the worked needle nearest the one asked
                    f.needle = min(loop_needles, key=lambda n: abs(n - f.needle))

        def start():
            pid_holder["id"] = self.pass_id
            self.x, self.direction, self.speed = x0, d, v * pitch
            return Event("pass", {"event": START, "pass_id": self.pass_id, "row": row, "kind": p.kind,
                                  "direction": d, "racking": float(p.racking), "carriers": list(p.carriers),
                                  "needle_min": min(o.needle for o in p.ops) if p.ops else 0,
                                  "needle_max": max(o.needle for o in p.ops) if p.ops else 0,
                                  "ok": True, "ops_done": 0})
        self._queue.append((t0, start))
        done = {"n": 0}
        jammed = False
        for o, x in zip(p.ops, pos):
            t = t0 + abs(x - x0) / v
            if jam is not None and not jammed and o.needle == jam.needle and o.forms_loop:
                jammed = True
                self._queue.append((t, self._jam_event(jam, o, row)))
            op = o
            if drop is not None and o.needle == drop.needle and o.forms_loop:
                op = Op(DROP, o.bed, o.needle, line=o.line)
                self._queue.append((t, self._op_event(op, row, pid_holder, done, x)))
                self._queue.append((t, self._drop_fault(o, row)))
                drop = None
                continue
            self._queue.append((t, self._op_event(op, row, pid_holder, done, x)))
        t_end = t0 + duration

        def end():
            self.x, self.speed = x1, 0.0
            if p.kind == KIND_KNIT:
                self.side = d
            pid = pid_holder["id"]
            self._row_passes.append(pid)
            self.pass_id += 1
            return Event("pass", {"event": END, "pass_id": pid, "row": row, "kind": p.kind, "direction": d,
                                  "racking": float(p.racking), "carriers": list(p.carriers), "needle_min": 0,
                                  "needle_max": 0, "ok": True, "ops_done": done["n"]})
        self._queue.append((t0 + travel, end))
        if forms:
            self._rows_planned += 1
            n_loops = sum(1 for o in p.ops if o.forms_loop)
            last = self._next_chunk >= len(self.program.chunks)

            def row_done():
                ev = Event("row_done", {"row": self.row, "pass_ids": list(self._row_passes),
                                        "loops": n_loops - sum(1 for r, _, _ in self.dropped if r == self.row),
                                        "last_row": last and self._order_override is None})
                self.row += 1
                self._row_passes = []
                return ev
            self._queue.append((t0 + travel, row_done))
        return t_end

    def _op_event(self, o: Op, row: int, pid_holder: dict, done: dict, x: float):
        def make():
            self.x = x
            done["n"] += 1
            return Event("op", {"op": o.op, "bed": o.bed, "needle": o.needle, "target_bed": o.target_bed,
                                "target_needle": o.target_needle, "carriers": list(o.carriers),
                                "direction": o.direction, "pass_id": pid_holder["id"], "row": row,
                                "source_line": o.line})
        return make

    def _jam_event(self, f: Fault, o: Op, row: int):
        def make():
            return self._fault_event(RECOVERABLE, "CARRIER_JAM",
                                     f"carrier {','.join(o.carriers)} jammed before needle {o.needle} in row {row}; "
                                     f"machine paused (resume finishes the row)", o, row)
        return make

    def _drop_fault(self, o: Op, row: int):
        def make():
            self.dropped.append((row, o.bed, o.needle))
            return self._fault_event(WARNING, "DROPPED_LOOP",
                                     f"needle {'fb'[o.bed]}{o.needle} dropped its stitch in row {row}: the loops it "
                                     f"held fall (a ladder starts), the yarn floats past it", o, row)
        return make

    def _fault_event(self, severity: int, code: str, message: str, o: Op | None, row: int) -> Event:
        self.fault_message = message
        return Event("fault", {"severity": severity, "code": code, "message": message,
                               "row": int(row if o is not None else self.row), "pass_id": int(self.pass_id),
                               "bed": int(o.bed) if o is not None else 0,
                               "needle": int(o.needle) if o is not None else 0, "has_needle": o is not None})


__all__ = ["Pace", "VirtualMachine", "IDLE", "READY", "KNITTING", "PAUSED", "ERROR", "DONE"]
