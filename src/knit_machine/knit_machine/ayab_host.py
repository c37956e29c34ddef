"""The host side of the AYAB protocol: pattern rows -> cnfLine answers; firmware messages -> machine events. Pure.

``AyabHost.feed(data, now)`` takes the bytes read from the device and returns (bytes to write, events), so the
adapter node only moves bytes between a serial port and this object. The handshake is the AYAB desktop's:
reqInfo -> cnfInfo (API 6 required), reqInit(machine) -> cnfInit, indState(ready), reqStart(start, stop,
continuous reporting) -> cnfStart; then every reqLine(n) is answered with cnfLine(n, selection of pattern row).

What a Brother machine knits: a single (front) bed, one carriage pass per line. The firmware only selects needles;
the carriage's cam buttons decide what selected and unselected needles do. ``cam``: "knit" (no button: every
working needle knits), "tuck" (unselected needles tuck) or "slip" (unselected needles miss). From an alphabet
pattern ``g`` selects a needle; ``v`` needs the tuck cam and ``-`` the slip cam (both in one job is refused).
Needle k of the twin is AYAB needle k (0 = leftmost); the pattern's column c is knitted on needle start_needle + c.

A reqLine(n > 0) means line n-1 is knitted: the twin gets that row's remaining needle ops, the pass end and
RowDone. Pause holds the next cnfLine (the firmware waits, the carriage cannot knit on); SetNextRow picks the
pattern row of the next line.
"""
from __future__ import annotations

from . import ayab
from .ayab import ProtocolError
from .events import (C_IN, CRITICAL, DONE, END, ERROR, FATAL, IDLE, KIND_KNIT, KNIT, KNITTING, MISS, PAUSED,
                     READY, START, TUCK, WARNING, Event, MachineProfile)
from .program import Program

CARRIER = "A"  # the Brother main yarn feeder


def rows_from_program(program: Program, cam: str | None = None) -> tuple[list[list[int]], str, int]:
    """(selected columns per pattern row, cam, width) of a single-bed alphabet job."""
    if program.fmt != "alphabet":
        raise ValueError("the AYAB adapter knits alphabet patterns (a Brother machine has one bed and no racking)")
    topo = program.topology
    if any(lp.bed != 0 for lp in topo.loops) or topo.transfers or any(r.racking for r in topo.rows):
        raise ValueError("the pattern uses the rear bed, transfers or racking: a Brother KH-9xx single bed "
                         "knits front stitches (g), tucks (v) and misses (-) only")
    width = topo.min_needle + topo.needle_count
    rows, has_tuck, has_miss = [], False, False
    for r in topo.rows:
        kinds = {topo.loops[i].needle: topo.loops[i].kind for i in r.loops}
        rows.append(sorted(n for n, k in kinds.items() if k == 0))
        has_tuck |= any(k == 1 for k in kinds.values())
        has_miss |= len(kinds) < width
    auto = "tuck" if has_tuck else ("slip" if has_miss else "knit")
    if has_tuck and has_miss:
        raise ValueError("the pattern has both tucks (v) and inactive needles (-): one cam setting (tuck or slip) "
                         "per job")
    if cam is not None and cam != auto and not (cam == "knit" and auto == "knit"):
        if auto != "knit":
            raise ValueError(f"the pattern needs the {auto} cam, not {cam!r}")
    return rows, cam or auto, width


# A job's settings (the AYAB node's parameters of the same names).
JOB_DEFAULTS = {
    "machine": "KH910",   # KH910, KH930 or KH270
    "start_needle": -1,   # leftmost needle of the work (0 = leftmost of the bed); -1 = centred
    "rows": 0,            # rows to knit (0 = the pattern's rows once)
    "cam": "",            # knit / tuck / slip; "" = what the pattern needs
    "gauge": 4.5,         # needles per inch (KH9xx standard gauge: 4.5 mm pitch)
}
# The AYAB node's parameters: the job's settings plus the node's own.
NODE_PARAMETERS = {"port": "/dev/ttyACM0",  # serial device of the AYAB Arduino
                   "pattern_file": "",      # alphabet .knit with front stitches (g), tucks (v) or misses (-)
                   "tying": "jersey", **JOB_DEFAULTS,
                   "poll_rate": 200.0, "state_rate": 20.0,  # Hz of serial polling and of MachineState samples
                   "min_subscribers": 1,    # machine events are not latched: open the device once this many
                   "start_timeout": 10.0}   # listen on every event topic (twin, recorder, rerun), or after this (s)


def build_host(program: Program, **settings) -> tuple["AyabHost", str]:
    """The host side of an AYAB job with JOB_DEFAULTS-named settings, and a one-line summary. Raises ValueError."""
    s = {**JOB_DEFAULTS, **settings}
    rows, cam, width = rows_from_program(program, s["cam"] or None)
    host = AyabHost(rows, width, machine=s["machine"], start_needle=None if s["start_needle"] < 0
                    else int(s["start_needle"]), cam=cam, n_rows=int(s["rows"]) or None, gauge=float(s["gauge"]))
    return host, f"{len(rows)} pattern rows, needles {host.start}..{host.stop}, {cam} cam"


class AyabHost:
    def __init__(self, rows: list[list[int]], width: int, machine: str = "KH910", start_needle: int | None = None,
                 cam: str = "knit", n_rows: int | None = None, gauge: float = 4.5):
        if machine not in ayab.MACHINES:
            raise ValueError(f"machine {machine!r}: expected one of {', '.join(ayab.MACHINES)}")
        self.mid = ayab.MACHINES[machine]
        n = ayab.NUM_NEEDLES[self.mid]
        if not rows or width < 1 or width > n:
            raise ValueError(f"pattern width {width} does not fit the {machine}'s {n} needles")
        self.rows, self.width, self.cam = rows, width, cam
        self.start = (n - width) // 2 if start_needle is None else int(start_needle)
        if not 0 <= self.start <= n - width:
            raise ValueError(f"start_needle {start_needle} leaves no room for {width} needles (0..{n - width})")
        self.stop = self.start + width - 1
        self.n_rows = len(rows) if n_rows is None else int(n_rows)
        self.profile = MachineProfile(model=machine, gauge=gauge, needles_per_bed=n, beds=1, carriers=(CARRIER,),
                                      max_rack=0.0, rack_step=1.0, api_version=ayab.API_VERSION)
        self.dec = ayab.SlipDecoder()
        self.phase = "connect"
        self.state = IDLE
        self.seq = 0
        self.row_base = 0           # unwraps the 8-bit line number
        self.rows_done = 0
        self.pass_id = 0
        self.next_pattern_row = 0
        self.paused = False
        self.pending_request: int | None = None
        self.sent_last = False
        self.fault_message = ""
        self._pass = None           # {"row", "direction", "ops" [(needle, op)], "emitted"}
        self._last_dir = -1
        self.carriage = ""
        self.position = 0.0         # carriage centre, needles
        self.direction = 0

    # -- events --------------------------------------------------------------------------------------------------
    def _ev(self, ev_kind, now, **data) -> Event:
        if ev_kind in ("pass", "op", "rack", "carrier", "row_done", "fault"):
            self.seq += 1
            data["seq"] = self.seq
        return Event(ev_kind, data, now)

    def _fault(self, now, severity, code, message, row=-1, needle=None) -> Event:
        self.fault_message = message
        return self._ev("fault", now, severity=severity, code=code, message=message, row=int(row),
                        pass_id=int(self.pass_id), bed=0, needle=int(needle or 0), has_needle=needle is not None)

    def state_sample(self) -> dict:
        return {"seq": self.seq, "state": self.state, "carriage": self.carriage,
                "carriage_position": self.position * self.profile.needle_pitch, "carriage_needle": self.position,
                "direction": self.direction, "racking": 0.0, "row": self.rows_done, "pass_id": self.pass_id,
                "active_carriers": [CARRIER] if self.state in (KNITTING, PAUSED) else [], "speed": 0.0}

    # -- control -------------------------------------------------------------------------------------------------
    def connect(self) -> bytes:
        self.phase = "info"
        return ayab.frame("reqInfo")

    def pause(self) -> str:
        self.paused = True
        if self.state == KNITTING:
            self.state = PAUSED
        return "paused: the next line is held (finish the current row, then the carriage waits)"

    def resume(self, now: float = 0.0) -> tuple[bytes, list[Event]]:
        self.paused = False
        if self.state == PAUSED:
            self.state = KNITTING
        if self.pending_request is not None:
            line, self.pending_request = self.pending_request, None
            return self._answer(line, now)
        return b"", []

    def set_next_row(self, pattern_row: int) -> str:
        if not 0 <= pattern_row < len(self.rows):
            return f"pattern row {pattern_row} is outside 0..{len(self.rows) - 1}"
        self.next_pattern_row = int(pattern_row)
        return ""

    # -- firmware -> host ----------------------------------------------------------------------------------------
    def feed(self, data: bytes, now: float = 0.0) -> tuple[bytes, list[Event]]:
        out, events = bytearray(), []
        try:
            frames = self.dec.feed(data)
        except ProtocolError as exc:
            return b"", [self._fault(now, WARNING, "PROTOCOL", f"serial framing: {exc}")]
        for f in frames:
            try:
                m = ayab.decode(f)
            except ProtocolError as exc:
                events.append(self._fault(now, WARNING, "CHECKSUM" if exc.code == "checksum" else "PROTOCOL",
                                          f"from the device: {exc}"))
                continue
            o, e = self._handle(m, now)
            out += o
            events += e
        return bytes(out), events

    def _handle(self, m: ayab.Msg, now: float) -> tuple[bytes, list[Event]]:
        if m.name == "cnfInfo":
            if m["api"] != ayab.API_VERSION:
                self.state = ERROR
                return b"", [self._fault(now, FATAL, "PROTOCOL", f"device speaks AYAB API {m['api']}, this adapter "
                                                                  f"API {ayab.API_VERSION}")]
            fw = f"{m['major']}.{m['minor']}.{m['patch']}" + (f"-{m['suffix']}" if m["suffix"] else "")
            self.profile = MachineProfile(**{**self.profile.__dict__, "firmware": fw})
            self.phase = "init"
            info = self.profile.info()
            info.t = now
            return ayab.frame("reqInit", machine=self.mid), [info]
        if m.name == "cnfInit":
            if m["error"]:
                self.state = ERROR
                return b"", [self._fault(now, CRITICAL, "DEVICE", f"reqInit refused: {_err(m['error'])}")]
            self.phase = "wait_ready"
            return b"", []
        if m.name == "indState":
            return self._ind_state(m, now)
        if m.name == "cnfStart":
            if m["error"]:
                self.state = ERROR
                return b"", [self._fault(now, CRITICAL, "WRONG_STATE" if m["error"] >= 0xE0 else "DEVICE",
                                         f"reqStart refused: {_err(m['error'])}")]
            self.phase = "knit"
            self.state = KNITTING
            return b"", [self._ev("carrier", now, event=C_IN, carriers=[CARRIER], before_pass=self.pass_id)]
        if m.name == "reqLine":
            return self._req_line(m, now)
        if m.name in ("testRes", "debug", "cnfTest"):
            return b"", []
        return b"", [self._fault(now, WARNING, "PROTOCOL", f"unexpected {m.name} from the device")]

    def _ind_state(self, m, now):
        events = []
        if m["error"]:
            events.append(self._fault(now, WARNING, "DEVICE", f"indState reports {_err(m['error'])}"))
        self.carriage = ayab.CARRIAGES.get(m["carriage"], "")
        self.position = float(m["position"] - ayab.END_OFFSET[self.mid])
        self.direction = {ayab.RIGHT: 1, ayab.LEFT: -1}.get(m["direction"], 0)
        fw_state = m["state"]
        out = b""
        if self.phase == "wait_ready" and fw_state == 2:
            self.phase = "start"
            self.state = READY
            out = ayab.frame("reqStart", start_needle=self.start, stop_needle=self.stop, flags=0x01)
        elif self.phase == "knit":
            p = self._pass
            if p is not None and not p["started"]:
                events.append(self._start_pass(now, self.direction or -self._last_dir))
            if p is not None:
                events += self._emit_passed(now, upto=self.position)
            if fw_state == 2 and self.sent_last and p is not None:  # the last line is knitted
                events += self._finish_row(now)
                self.state = DONE
                self.phase = "done"
        return out, events

    def _req_line(self, m, now):
        if m["error"]:
            ev = [self._fault(now, WARNING, "CHECKSUM" if m["error"] == 0x04 else "DEVICE",
                              f"device asks again for line {m['line']}: {_err(m['error'])}")]
        else:
            ev = []
        line = m["line"]
        row = self.row_base + line
        if row < self.rows_done:  # wrapped past 255
            self.row_base += 256
            row += 256
        if self._pass is not None and self._pass["row"] < row:
            ev += self._finish_row(now)
        ev.append(self._ev("row_request", now, line=line, row=row, error=m["error"]))
        if self.sent_last and row >= self.n_rows:
            return b"", ev
        if self.paused:
            self.pending_request = line
            return b"", ev
        out, more = self._answer(line, now)
        return out, ev + more

    def _answer(self, line: int, now: float) -> tuple[bytes, list[Event]]:
        row = self.row_base + line
        prow = self.next_pattern_row % len(self.rows)
        self.next_pattern_row = prow + 1
        last = row >= self.n_rows - 1
        cols = self.rows[prow]
        sel = [self.start + c for c in cols]
        bm = ayab.bitmap(sel, self.mid)
        ops = []
        for c in range(self.width):
            n = self.start + c
            chosen = c in cols
            op = KNIT if chosen or self.cam == "knit" else (TUCK if self.cam == "tuck" else MISS)
            ops.append((n, op))
        self._pass = {"row": row, "ops": ops, "emitted": set(), "started": False, "direction": 0}
        self.sent_last = last
        selection = [0] * self.width
        for c in cols:
            selection[c] = 1
        ev = self._ev("row_command", now, line=line, row=row, pattern_row=prow, first_needle=self.start,
                      selection=selection, last_line=last)
        return ayab.frame("cnfLine", line=line, color=0, flags=1 if last else 0, bitmap=bm), [ev]

    # -- passes --------------------------------------------------------------------------------------------------
    def _start_pass(self, now, direction):
        p = self._pass
        p["started"], p["direction"], p["pass_id"] = True, int(direction), self.pass_id
        return self._ev("pass", now, event=START, pass_id=self.pass_id, row=p["row"], kind=KIND_KNIT,
                        direction=int(direction), racking=0.0, carriers=[CARRIER], needle_min=self.start,
                        needle_max=self.stop, ok=True, ops_done=0)

    def _emit_passed(self, now, upto=None):
        p = self._pass
        d = p["direction"]
        order = p["ops"] if d > 0 else list(reversed(p["ops"]))
        out = []
        for n, op in order:
            if n in p["emitted"]:
                continue
            if upto is not None and (n > upto if d > 0 else n < upto):
                break
            p["emitted"].add(n)
            out.append(self._ev("op", now, op=op, bed=0, needle=n, target_bed=0, target_needle=0,
                                carriers=[CARRIER], direction=d, pass_id=p["pass_id"], row=p["row"], source_line=0))
        return out

    def _finish_row(self, now):
        p = self._pass
        ev = []
        if not p["started"]:
            ev.append(self._start_pass(now, -self._last_dir))
        ev += self._emit_passed(now)
        self._last_dir = p["direction"]
        n_loops = sum(1 for _, op in p["ops"] if op != MISS)
        ev.append(self._ev("pass", now, event=END, pass_id=p["pass_id"], row=p["row"], kind=KIND_KNIT,
                           direction=p["direction"], racking=0.0, carriers=[CARRIER], needle_min=self.start,
                           needle_max=self.stop, ok=True, ops_done=len(p["ops"])))
        ev.append(self._ev("row_done", now, row=p["row"], pass_ids=[p["pass_id"]], loops=n_loops,
                           last_row=p["row"] >= self.n_rows - 1))
        self.rows_done = p["row"] + 1
        self.pass_id += 1
        self._pass = None
        return ev


def _err(code: int) -> str:
    return f"0x{code:02X} {ayab.ERRORS.get(code, 'unknown error')}"
