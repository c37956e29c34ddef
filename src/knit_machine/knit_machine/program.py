"""A knitting job as the machine runs it: carriage passes of needle operations. Pure (no ROS).

``from_knitout(text)`` keeps the program's own operations (and line numbers) and cuts them into carriage passes
with the same rule as ``knit_topology``'s knitout import (a pass = consecutive stitches with one direction, carrier
and racking whose positions advance in that direction, no needle twice); ``from_alphabet(text)`` knits the rows
of the point-paper pattern as ``knit_topology`` reads them (transfer pass, racking, knitting pass per row).
Both are checked by parsing them whole with ``knit_topology`` first, so a bad program fails here, with the
parser's line and column, before the machine starts.

A program is a list of chunks, one per row: the racking changes, carrier moves and transfer passes that lead up
to a knitting pass, and that pass. An alphabet job's chunks can be knitted in another order (SetNextRow).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import knit_topology as kt

from .events import (BACK, C_IN, C_INHOOK, C_OUT, C_OUTHOOK, C_RELEASEHOOK, DROP, FRONT, KIND_DROP, KIND_KNIT,
                     KIND_MIXED, KIND_XFER, KNIT, MISS, SPLIT, TUCK, XFER)

_NEEDLE = re.compile(r"^(f|b)(-?[0-9]+)$")
_CARRIER_OPS = {"in": C_IN, "out": C_OUT, "inhook": C_INHOOK, "releasehook": C_RELEASEHOOK, "outhook": C_OUTHOOK}


@dataclass(frozen=True)
class Op:
    op: int                       # events.KNIT ... DROP
    bed: int
    needle: int
    target_bed: int = 0
    target_needle: int = 0
    carriers: tuple[str, ...] = ()
    direction: int = 0
    line: int = 0                 # 1-based source line (0 = generated)

    @property
    def forms_loop(self) -> bool:
        return self.op in (KNIT, TUCK, SPLIT)

    def position(self, racking: float) -> float:
        """Where the needle sits along the bed, in front-needle units (back b faces front b + racking)."""
        return self.needle + racking if self.bed == BACK else float(self.needle)


@dataclass
class Pass:
    kind: int                     # events.KIND_*
    direction: int                # +1 / -1
    racking: float                # needles
    carriers: tuple[str, ...]
    ops: list[Op] = field(default_factory=list)

    @property
    def forms_loops(self) -> bool:
        return any(o.forms_loop for o in self.ops)

    def reversed(self) -> "Pass":
        """The same pass knitted in the other direction (a pattern row whose carriage is on the other side)."""
        ops = [Op(o.op, o.bed, o.needle, o.target_bed, o.target_needle, o.carriers,
                  -o.direction if o.direction else 0, o.line) for o in reversed(self.ops)]
        return Pass(self.kind, -self.direction, self.racking, self.carriers, ops)


@dataclass(frozen=True)
class Rack:
    to: float                     # needles


@dataclass(frozen=True)
class Carrier:
    event: int                    # events.C_*
    carriers: tuple[str, ...]


@dataclass
class Program:
    chunks: list[list]            # per row: [Rack | Carrier | Pass ...], ending with the row's knitting pass
    topology: kt.Topology         # the whole program parsed at once (the reference the twin must reach)
    carriers: tuple[str, ...]     # carrier names (yarn id = index)
    fmt: str                      # "alphabet" or "knitout"
    text: str
    reorderable: bool = False     # chunks may be knitted in another order (alphabet)
    header: dict = field(default_factory=dict)

    @property
    def rows(self) -> int:
        return sum(1 for c in self.chunks if c and isinstance(c[-1], Pass) and c[-1].forms_loops)

    def width(self) -> tuple[int, int]:
        ns = [o.needle for c in self.chunks for s in c if isinstance(s, Pass) for o in s.ops]
        return (min(ns), max(ns)) if ns else (0, -1)


def load(text: str | bytes, fmt: str | None = None, source: str = "<text>", **limits) -> Program:
    if isinstance(text, bytes):
        text = text.decode("utf-8")
    fmt = fmt or kt.detect_format(text)
    return from_knitout(text, source, **limits) if fmt == "knitout" else from_alphabet(text, source, **limits)


def load_named(name: str) -> Program:
    return from_alphabet(kt.named_text(name), f"<tying:{name}>")


def load_file(path: str) -> Program:
    with open(path, "rb") as f:
        raw = f.read()
    fmt = "knitout" if path.endswith(".k") else ("alphabet" if path.endswith(".knit") else None)
    return load(raw, fmt, source=path)


# -- alphabet -----------------------------------------------------------------------------------------------------
def from_alphabet(text: str, source: str = "<text>", carrier: str = "1", **limits) -> Program:
    """Rows of an alphabet pattern as passes. The parse decides every needle op; this only schedules them."""
    topo = kt.parse_alphabet(text, source=source, **limits)
    by_row: dict[int, list] = {}
    for x in topo.transfers:
        by_row.setdefault(x.row, []).append(x)
    chunks: list[list] = []
    rack = 0.0
    for r in range(len(topo.rows) + 1):
        chunk: list = [Carrier(C_IN, (carrier,))] if r == 0 else []
        run = None
        for x in by_row.get(r, ()):
            if x.racking != rack:
                chunk.append(Rack(x.racking))
                rack, run = x.racking, None
            if run is None:
                run = Pass(KIND_XFER, 1, rack, ())
                chunk.append(run)
            run.ops.append(Op(XFER, int(x.from_bed), x.from_needle, int(x.to_bed), x.to_needle))
        if r < len(topo.rows):
            row = topo.rows[r]
            if row.racking != rack:
                chunk.append(Rack(row.racking))
                rack = row.racking
            p = Pass(KIND_KNIT, row.direction, rack, (carrier,))
            for lid in row.loops:
                lp = topo.loops[lid]
                p.ops.append(Op(KNIT if lp.kind == kt.LoopKind.KNIT else TUCK, int(lp.bed), lp.needle,
                                carriers=(carrier,), direction=row.direction, line=row.source_line))
            chunk.append(p)
        if chunk:
            chunks.append(chunk)
    return Program(chunks, topo, (carrier,), "alphabet", text, reorderable=True, header=dict(topo.header))


# -- knitout --------------------------------------------------------------------------------------------------------
def _needle(tok: str) -> tuple[int, int]:
    m = _NEEDLE.match(tok)
    if not m:  # a slider (fs/bs): the parse accepts it on a profile with sliders, the machine twin has none
        raise ValueError(f"needle {tok!r}: the machine twin knits front and back needles only (no sliders)")
    return (FRONT if m.group(1) == "f" else BACK), int(m.group(2))


def from_knitout(text: str, source: str = "<text>", **limits) -> Program:
    topo = kt.parse_knitout(text, source=source, **limits)  # validates everything (errors name line/column)
    carriers: tuple[str, ...] = ()
    steps: list = []
    rack = 0.0
    cur: Pass | None = None   # open knitting pass
    used: set = set()
    last_pos = 0.0
    xrun: Pass | None = None  # open transfer/drop pass

    def close():
        nonlocal cur, xrun
        cur, xrun = None, None

    in_header = True
    for ln, raw in enumerate(text.splitlines(), 1):
        if ln == 1:
            continue
        if in_header and raw.startswith(";;"):
            key, _, value = raw[2:].partition(":")
            if key.strip() == "Carriers":
                carriers = tuple(t for t in re.split(r"[\s,;]+", value.strip()) if t)
            continue
        toks = raw.split(";", 1)[0].split()
        if not toks:
            continue
        in_header = False
        op, args = toks[0], toks[1:]
        if op in ("knit", "tuck", "split", "miss"):
            d = 1 if args[0] == "+" else -1
            bed, n = _needle(args[1])
            if op == "split":
                bed2, n2 = _needle(args[2])
                cs = tuple(args[3:])
            else:
                bed2, n2 = 0, 0
                cs = tuple(args[2:])
            if not cs:  # knit = drop, split = xfer, tuck = amiss (nothing), miss = nothing
                cur = None
                if op in ("knit", "split"):
                    kind = KIND_DROP if op == "knit" else KIND_XFER
                    if xrun is None or xrun.kind != kind:
                        xrun = Pass(kind, 1, rack, ())
                        steps.append(xrun)
                    xrun.ops.append(Op(DROP, bed, n, line=ln) if op == "knit" else
                                    Op(XFER, bed, n, bed2, n2, line=ln))
                continue
            if op == "miss":
                if cur is not None and cur.direction != d:
                    cur = None
                if cur is None:
                    cur = Pass(KIND_KNIT, d, rack, cs)
                    steps.append(cur)
                    used, last_pos = set(), (n + rack if bed == BACK else float(n))
                    xrun = None
                cur.ops.append(Op(MISS, bed, n, carriers=cs, direction=d, line=ln))
                continue
            pos = n + rack if bed == BACK else float(n)
            if (cur is None or cur.direction != d or cur.carriers != cs or (pos - last_pos) * d < 0
                    or (bed, n) in used):
                cur = Pass(KIND_KNIT, d, rack, cs)
                steps.append(cur)
                used = set()
                xrun = None
            last_pos = pos
            used.add((bed, n))
            cur.ops.append(Op({"knit": KNIT, "tuck": TUCK, "split": SPLIT}[op], bed, n, bed2, n2, cs, d, ln))
        elif op in ("xfer", "drop"):
            cur = None
            kind = KIND_XFER if op == "xfer" else KIND_DROP
            if xrun is None or xrun.kind != kind:
                xrun = Pass(kind, 1, rack, ())
                steps.append(xrun)
            bed, n = _needle(args[0])
            if op == "xfer":
                bed2, n2 = _needle(args[1])
                xrun.ops.append(Op(XFER, bed, n, bed2, n2, line=ln))
            else:
                xrun.ops.append(Op(DROP, bed, n, line=ln))
        elif op == "amiss":
            cur = None
        elif op == "rack":
            r = float(args[0])
            if r != rack:
                close()
                steps.append(Rack(r))
                rack = r
        elif op in _CARRIER_OPS:
            cs = tuple(args)
            steps.append(Carrier(_CARRIER_OPS[op], cs))
            if op in ("out", "outhook") and cur is not None and set(cur.carriers) & set(cs):
                cur = None
            xrun = None
        # stitch, pause, x-*: tune the machine, change no loop
    chunks: list[list] = []
    chunk: list = []
    for s in steps:
        chunk.append(s)
        if isinstance(s, Pass) and s.kind == KIND_KNIT and s.forms_loops:
            chunks.append(chunk)
            chunk = []
    if chunk:
        chunks.append(chunk)
    for c in chunks:  # a knitting pass with misses only forms no row: mark it MIXED so it is not counted
        for s in c:
            if isinstance(s, Pass) and s.kind == KIND_KNIT and not s.forms_loops:
                s.kind = KIND_MIXED
    return Program(chunks, topo, carriers, "knitout", text, reorderable=False, header=dict(topo.header))
