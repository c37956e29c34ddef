"""Growth: machine events -> the knit topology of what the machine has knitted so far. Pure (no ROS).

The twin replays every needle operation on ``knit_topology``'s machine model (the same rules the pattern parsers
use), in the machine's event order (``seq``; events that arrive early wait in a reorder buffer). Each knitting
pass is one row; on every RowDone the grown ``Topology`` is returned for publishing. A fault never corrupts the
state: an operation the model refuses (a transfer from an empty needle, a needle off the bed ...) is reported,
skipped and counted, and the twin keeps the last good topology. ``knitout()`` is what the machine actually knitted,
as a knitout program (dropped stitches included), so a session can be re-knitted or re-parsed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from knit_topology._text import limits as topology_limits
from knit_topology.errors import PatternError
from knit_topology.machine import BACK, FRONT, Machine
from knit_topology.model import Topology

from .events import (CARRIER_OPS, DROP, KNIT, MISS, OP_NAMES, SEQUENCED, SPLIT, START, TUCK, XFER, Event,
                     MachineProfile)

MAX_PENDING = 100000  # events held for a missing seq before the twin gives up waiting (a lost message)
# The machine model's budgets: the library's, but room for a long session's loops; a transfer from an empty needle
# is an error here (the machine reported an operation that cannot have happened), not a no-op
TWIN_LIMITS = {"max_loops": 10_000_000, "empty_transfer": "error"}


@dataclass
class Verdict:
    kind: str                      # "row" (a new topology), "fault", "error", "gap"
    message: str = ""
    topology: Topology | None = None
    event: Event | None = None
    data: dict = field(default_factory=dict)


class Twin:
    def __init__(self, profile: MachineProfile | None = None, source: str = "machine"):
        self.source = source
        # Events met before the job's MachineInfo (DDS delivers each topic on its own: the latched info can come
        # after the first passes): applied under the default profile, kept, and replayed once the info comes.
        self._before_info: list[Event] | None = None if profile else []
        self._info_key = None
        self.reset(profile or MachineProfile())

    def reset(self, profile: MachineProfile):
        self.profile = profile
        self.machine = Machine(source=self.source, profile=profile.topology_profile(),
                               lim=topology_limits(self.source, TWIN_LIMITS))
        self.carrier_index = {c: i for i, c in enumerate(profile.carriers)}
        self.next_seq = 1
        self.pending: dict[int, Event] = {}
        self.rows_done = 0
        self.topology: Topology | None = None
        self.faults: list[dict] = []
        self.errors: list[str] = []
        self.lines: list[str] = [";!knitout-2", ";;Carriers: " + " ".join(profile.carriers)]
        self._pass_open = False
        self._deferred: list[str] = []  # knitout drops met inside a knitting pass (written at its end)
        self._pass_kind = None
        self._row_started = False
        self._dir = 1

    # -- input ---------------------------------------------------------------------------------------------------
    def feed(self, ev: Event) -> list[Verdict]:
        """Take one event (any order); apply every event that is now in sequence."""
        if ev.kind == "info":
            return self._info(ev)
        if ev.kind not in SEQUENCED:
            return []
        if self._before_info is not None and len(self._before_info) < MAX_PENDING:
            self._before_info.append(ev)
        seq = ev.seq
        if seq < self.next_seq:
            return []  # a duplicate (a replayed or re-sent event)
        self.pending[seq] = ev
        out: list[Verdict] = []
        if len(self.pending) > MAX_PENDING:
            return out + self.skip_gap()
        return out + self._drain()

    def _info(self, ev: Event) -> list[Verdict]:
        """A new job (or machine) starts the twin over; the same info delivered again changes nothing."""
        key = (repr(sorted(ev.data.items())), ev.t)
        if key == self._info_key:
            return []
        self._info_key = key
        early, self._before_info = self._before_info or [], None
        self.reset(MachineProfile.from_info(ev.data))
        return self.feed_all(early)

    def skip_gap(self) -> list[Verdict]:
        """Give up waiting for the missing events: continue at the first one held."""
        if not self.pending:
            return []
        first = min(self.pending)
        out = [Verdict("gap", f"events {self.next_seq}..{first - 1} never arrived; continuing at {first}")] \
            if first > self.next_seq else []
        self.next_seq = first
        return out + self._drain()

    def _drain(self) -> list[Verdict]:
        out = []
        while self.next_seq in self.pending:
            out += self._apply(self.pending.pop(self.next_seq))
            self.next_seq += 1
        return out

    def feed_all(self, events) -> list[Verdict]:
        out = []
        for ev in events:
            out += self.feed(ev)
        return out

    # -- the machine model ---------------------------------------------------------------------------------------
    def _apply(self, ev: Event) -> list[Verdict]:
        d, m = ev.data, self.machine
        try:
            if ev.kind == "pass":
                if d["event"] == START:
                    self._pass_open, self._pass_kind, self._row_started = True, d["kind"], False
                    self._dir = int(d["direction"]) or 1
                else:
                    if self._row_started:
                        m.end_row()
                    self._pass_open = self._row_started = False
                    self._flush()
            elif ev.kind == "op":
                return self._op(d)
            elif ev.kind == "rack":
                m.set_rack(float(d["to_rack"]), 0, 0)
                self.lines.append(f"rack {_num(d['to_rack'])}")
            elif ev.kind == "carrier":
                self.lines.append(f"{CARRIER_OPS[d['event']]} {' '.join(d['carriers'])}")
            elif ev.kind == "fault":
                self.faults.append(dict(d))
                return [Verdict("fault", d.get("message", ""), event=ev, data=dict(d))]
            elif ev.kind == "row_done":
                return [self._row_done(d)]
        except PatternError as exc:
            return [self._error(ev, exc)]
        return []

    def _op(self, d: dict) -> list[Verdict]:
        m = self.machine
        op, bed, n = int(d["op"]), int(d["bed"]), int(d["needle"])
        bed = FRONT if bed == 0 else BACK
        if op in (KNIT, TUCK, SPLIT):
            if not self._row_started:
                cs = list(d.get("carriers") or [])
                yarn = self.carrier_index.get(cs[0], 0) if cs else 0
                m.begin_row(int(d.get("direction") or self._dir), yarn, int(d.get("source_line", 0)))
                self._row_started = True
            if op == KNIT:
                m.knit(bed, n, 0, 0)
            elif op == TUCK:
                m.tuck(bed, n, 0, 0)
            else:
                m.split(bed, n, int(d["target_bed"]), int(d["target_needle"]), 0, 0)
        elif op == XFER:
            m.xfer(bed, n, int(d["target_bed"]), int(d["target_needle"]), 0, 0)
        elif op == DROP:
            m.drop(bed, n, 0, 0)
        elif op != MISS:
            raise PatternError(f"unknown needle operation code {op}", code="bad-op", source=self.source)
        if op == DROP and self._row_started:
            # knitout has no drop inside a knitting pass (a drop ends a row there); the needle is not worked again
            # in this pass, so writing the drop at the pass end describes the same fabric
            self._deferred.append(_knitout_line(d))
        else:
            self.lines.append(_knitout_line(d))
        return []

    def _flush(self):
        self.lines += self._deferred
        self._deferred = []

    def _row_done(self, d: dict) -> Verdict:
        m = self.machine
        if self._row_started:  # RowDone before the pass END: the row is over all the same
            m.end_row()
            self._row_started = False
            self._flush()
        if not m.l_rec:
            return Verdict("error", f"row {d.get('row')} done but no loop has been formed yet")
        self.topology = m.finish(fmt="knitout", gauge=self.profile.gauge, header={"machine": self.profile.model})
        self.rows_done = len(self.topology.rows)
        if int(d.get("row", self.rows_done - 1)) != self.rows_done - 1:
            self.errors.append(f"machine says row {d.get('row')} is done, the twin has {self.rows_done} rows")
        return Verdict("row", f"row {d.get('row')} done: {self.rows_done} rows, {len(self.topology.loops)} loops",
                       topology=self.topology, data=dict(d))

    def _error(self, ev: Event, exc: Exception) -> Verdict:
        text = f"event {ev.seq} ({ev.kind} {_describe(ev.data) if ev.kind == 'op' else ''}) skipped: {exc}"
        self.errors.append(text)
        return Verdict("error", text, event=ev)

    def knitout(self) -> str:
        return "\n".join(self.lines) + "\n"


def _num(x) -> str:
    x = float(x)
    return str(int(x)) if x.is_integer() else repr(x)


def _needle(bed, n) -> str:
    return f"{'fb'[int(bed)]}{int(n)}"


def _knitout_line(d: dict) -> str:
    op = int(d["op"])
    cs = " ".join(d.get("carriers") or [])
    dr = "+" if int(d.get("direction") or 1) > 0 else "-"
    if op == XFER:
        return f"xfer {_needle(d['bed'], d['needle'])} {_needle(d['target_bed'], d['target_needle'])}"
    if op == DROP:
        return f"drop {_needle(d['bed'], d['needle'])}"
    if op == SPLIT:
        return f"split {dr} {_needle(d['bed'], d['needle'])} {_needle(d['target_bed'], d['target_needle'])} {cs}"
    return f"{OP_NAMES[op]} {dr} {_needle(d['bed'], d['needle'])} {cs}".rstrip()


def _describe(d: dict) -> str:
    return _knitout_line(d)
