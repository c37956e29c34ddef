"""Knitout (``;!knitout-2``) import into the same machine model as the alphabet.

Written here rather than taken from PyPI: knitout's line grammar is small, and the PyPI
``knitout-interpreter`` grammar lacks negative needles, ``amiss``, ``stitch`` and ``x-*``.

Rows: consecutive loop-forming ops (knit/tuck/split) with the same direction, carrier and
racking whose needle positions advance monotonically in that direction (front f sits at f, back
b at b + racking) form one row (carriage pass). xfer, drop, amiss, a racking change, a miss in
the other direction, or a needle repeated within the pass start a new row.
Yarn id = index (0-based) of the carrier in the ``;;Carriers:`` header.

The program is counted before it is run (loop-forming and transfer operations, at C speed), and
read line by line: ``parse_knitout_lines`` takes any iterable of (line number, text), e.g. a file
streamed by ``_text.file_lines``.
"""
from __future__ import annotations

import re

from .errors import MachineError, PatternError, PatternSyntaxError, UnsupportedError
from .machine import BACK, BACK_SLIDER, FRONT, FRONT_SLIDER, Machine
from .profiles import select as select_profile
from ._text import check_counts, decode, knitout_counts, limits as _limits, lines

_NEEDLE = re.compile(r"^(fs|bs|f|b)(-?[0-9]+)$")
_SLOTS = {"f": FRONT, "b": BACK, "fs": FRONT_SLIDER, "bs": BACK_SLIDER}
_TOKEN = re.compile(r"\S+")
_MAGIC = re.compile(r"^;!knitout-([0-9]+)\s*$")
# x-* extensions that only tune the machine (stitch size, speed, rollers...) and cannot change which
# loop goes through which: kept as row settings (Row.settings). Unknown x-* are ignored with a warning,
# as the specification asks.
KNOWN_EXTENSIONS = frozenset({
    "x-stitch-number", "x-speed-number", "x-sub-roller-number", "x-presser-mode",
    "x-xfer-stitch-number", "x-roller-advance", "x-add-roller-advance", "x-xfer-style",
    "x-presser-speed", "x-presser-roller", "x-park-carriage", "x-carrier-spacing",
    "x-carrier-stopping-distance", "x-vis-color", "x-end-pass",
})
OPS = ("in", "inhook", "releasehook", "out", "outhook", "stitch", "rack", "knit", "tuck", "split",
       "drop", "amiss", "xfer", "miss", "pause")


class _K:
    def __init__(self, source, lim):
        self.source = source
        self.lim = lim
        self.needles = {}

    def err(self, msg, line, col, code="syntax", cls=PatternSyntaxError):
        return cls(msg, source=self.source, line=line, column=col, code=code)

    def needle(self, tok, line, code, i):
        hit = self.needles.get(tok)   # programs name the same few hundred needles over and over
        if hit is not None:
            return hit
        m = _NEEDLE.match(tok)
        if not m:
            raise self.err(f"bad needle {tok!r} (expected f<N>, b<N>, fs<N> or bs<N>, e.g. f12, b-3)", line,
                           _col(code, i), code="bad-needle")
        if len(m.group(2)) > 9:
            raise self.err(f"needle number in {tok!r} is too large", line, _col(code, i), code="bad-needle")
        hit = self.needles[tok] = (_SLOTS[m.group(1)], int(m.group(2)))
        return hit

    def direction(self, tok, line, code, i):
        if tok == "+":
            return 1
        if tok == "-":
            return -1
        raise self.err(f"bad direction {tok!r} (expected + or -)", line, _col(code, i), code="bad-direction")

    def carriers(self, toks, start, line, code):
        index = self.carrier_index
        for j in range(start, len(toks)):
            if toks[j] not in index:
                raise self.err(f"unknown carrier {toks[j]!r} (;;Carriers: {' '.join(self.carrier_names)})",
                               line, _col(code, j), code="carrier", cls=MachineError)
        return toks[start:]


def _col(code: str, i: int) -> int:
    """1-based column of the i-th whitespace-separated token of ``code`` (only computed for errors)."""
    for j, mt in enumerate(_TOKEN.finditer(code)):
        if j == i:
            return mt.start() + 1
    return 1


def parse_knitout(text: str | bytes, source: str = "<text>", **limits):
    """Parse knitout text into a ``Topology``. Limits and options: ``_text.DEFAULT_LIMITS``, ``_text.OPTIONS``."""
    lim = _limits(source, limits)
    s = decode(text, source, lim["max_bytes"])
    check_counts(*knitout_counts([s]), lim, source)
    return parse_knitout_lines(lines(s), source, lim)


def parse_knitout_lines(line_iter, source: str, lim: dict):
    """Parse (line number, text) pairs of a knitout program; ``lim`` from ``_text.limits``."""
    k = _K(source, lim)
    m = None
    header: dict = {}
    in_header = True
    carriers_in: set[str] = set()
    hooked: dict[str, bool] = {}       # carrier -> stitched since inhook
    k.carrier_names, k.carrier_index = [], {}
    row = None  # [direction, carrier, last_position, used needles]
    x_count = 0
    settings: dict[str, str] = {}
    notes = []
    first = True
    for ln, raw in line_iter:
        if first:
            first = False
            mv = _MAGIC.match(raw.lstrip("\ufeff"))
            if not mv:
                raise k.err("not a knitout file: the first line must be ';!knitout-2'", ln, 1, code="magic")
            if int(mv.group(1)) > 2:  # the spec: accept any version, warn when it is later than known
                notes.append(("knitout-version", f"knitout version {mv.group(1)} is later than 2, the newest "
                              f"this reader knows; read as version 2", ln, 1, None))
            header["version"] = mv.group(1)
            continue
        if in_header and raw.startswith(";;"):
            key, sep, value = raw[2:].partition(":")
            if not sep or not key.strip():
                raise k.err("bad header line (expected ';;Name: value')", ln, 1, code="header")
            key, value = key.strip(), value.strip()
            if key in header:
                raise k.err(f"header ';;{key}:' given twice", ln, 1, code="header")
            header[key] = value
            if key == "Carriers":
                names = [t for t in re.split(r"[\s,;]+", value) if t]
                if not names or len(set(names)) != len(names):
                    raise k.err("';;Carriers:' needs distinct carrier names", ln, 1, code="header")
                k.carrier_names = names
                k.carrier_index = {n: i for i, n in enumerate(names)}
                k.carriers_line = ln
            elif key == "Gauge":
                try:
                    g = float(value)
                except ValueError:
                    g = -1.0
                if not (0 < g < 1000):
                    raise k.err(f"';;Gauge:' must be a positive number of needles per inch, not {value!r}",
                                ln, 1, code="header")
            elif key == "Machine":
                k.machine_line = ln
            elif key.startswith("X-"):
                notes.append(("unknown-extension", f"extension header ';;{key}:' is not supported: ignored",
                              ln, 1, "hdr:" + key))
            continue
        code = raw[:raw.index(";")] if ";" in raw else raw
        toks = code.split()
        if not toks:
            continue
        if in_header:
            in_header = False
            if not k.carrier_names:
                raise k.err("missing ';;Carriers:' header before the first operation", ln, 1, code="header")
            m = _machine(k, header, lim, notes)
        op = toks[0]
        nt = len(toks)
        if op in _STITCH_OPS:
            if nt < (4 if op == "split" else 3):
                raise _arity(k, op, ln, code)
            d = k.direction(toks[1], ln, code, 1)
            bed, n = k.needle(toks[2], ln, code, 2)
            c0 = 3
            if op == "split":
                bed2, n2 = k.needle(toks[3], ln, code, 3)
                c0 = 4
            if nt == c0:  # no carriers: knit = drop, tuck = amiss, split = xfer, miss = nothing
                m.end_row()
                row = None
                if op == "knit":
                    m.drop(bed, n, ln, 1)
                elif op == "split":
                    m.xfer(bed, n, bed2, n2, ln, 1)
                continue
            c = toks[c0]
            if c not in k.carrier_index:
                k.carriers(toks, c0, ln, code)
            if nt > c0 + 1:
                k.carriers(toks, c0, ln, code)
                raise k.err("several carriers in one operation (plating) are not supported", ln,
                            _col(code, c0 + 1), cls=UnsupportedError, code="unsupported")
            if c not in carriers_in:
                raise k.err(f"carrier {c} is not in (bring it in with 'in' or 'inhook' first)", ln, _col(code, c0),
                            cls=MachineError, code="carrier")
            if op == "miss":
                if row is not None and row[0] != d:
                    m.end_row()
                    row = None
                continue
            if c in hooked:
                hooked[c] = True
            pos = n + m.rack if bed % 2 == BACK else n
            if (row is None or row[0] != d or row[1] != c or (pos - row[2]) * d < 0
                    or (bed, n) in row[3]):
                m.begin_row(d, k.carrier_index[c], ln)
                row = [d, c, pos, set()]
            row[2] = pos
            row[3].add((bed, n))
            if op == "knit":
                m.knit(bed, n, ln, 1)
            elif op == "tuck":
                m.tuck(bed, n, ln, 1)
            else:
                m.split(bed, n, bed2, n2, ln, 1)
        elif op == "xfer":
            if nt != 3:
                raise _arity(k, op, ln, code)
            bed, n = k.needle(toks[1], ln, code, 1)
            bed2, n2 = k.needle(toks[2], ln, code, 2)
            m.end_row()
            row = None
            m.xfer(bed, n, bed2, n2, ln, 1)
        elif op in ("drop", "amiss"):
            if nt != 2:
                raise _arity(k, op, ln, code)
            bed, n = k.needle(toks[1], ln, code, 1)
            m.end_row()
            row = None
            if op == "drop":
                m.drop(bed, n, ln, 1)
        elif op == "rack":
            if nt != 2:
                raise _arity(k, op, ln, code)
            try:
                r = float(toks[1])
                if r != r or abs(r) == float("inf"):
                    raise ValueError
            except ValueError:
                raise k.err(f"bad racking {toks[1]!r}", ln, _col(code, 1), code="bad-number") from None
            if r != m.rack:
                m.end_row()
                row = None
            m.set_rack(r, ln, _col(code, 1))
        elif op in ("in", "inhook", "out", "outhook", "releasehook"):
            if nt < 2:
                raise _arity(k, op, ln, code)
            k.carriers(toks, 1, ln, code)
            for j in range(1, nt):
                c = toks[j]
                if op in ("in", "inhook"):
                    if c in carriers_in:
                        raise k.err(f"carrier {c} is already in", ln, _col(code, j), cls=MachineError,
                                    code="carrier")
                    carriers_in.add(c)
                    if op == "inhook":
                        hooked[c] = False
                elif op == "releasehook":
                    if c not in hooked:
                        raise k.err(f"releasehook: carrier {c} is not held by the hook", ln, _col(code, j),
                                    cls=MachineError, code="carrier")
                    if not hooked.pop(c):
                        m.warn("early-releasehook", f"releasehook {c} before any stitch with carrier {c}: the "
                               f"hook lets go of a yarn that holds nothing yet", ln, _col(code, j))
                else:
                    if c not in carriers_in:
                        raise k.err(f"carrier {c} is not in", ln, _col(code, j), cls=MachineError, code="carrier")
                    carriers_in.discard(c)
                    hooked.pop(c, None)
                    if row is not None and row[1] == c:
                        m.end_row()
                        row = None
        elif op == "stitch":
            if nt != 3:
                raise _arity(k, op, ln, code)
            for j in (1, 2):
                try:
                    float(toks[j])
                except ValueError:
                    raise k.err(f"bad stitch value {toks[j]!r}", ln, _col(code, j), code="bad-number") from None
            settings["stitch"] = f"{toks[1]} {toks[2]}"
            m.settings = tuple(settings.items())
        elif op == "pause":
            pass
        elif op.startswith("x-"):
            x_count += 1
            if op in KNOWN_EXTENSIONS:
                if op == "x-end-pass":
                    m.end_row()
                    row = None
                else:
                    settings[op] = " ".join(toks[1:])
                    m.settings = tuple(settings.items())
            else:
                m.warn("unknown-extension", f"extension {op!r} is not supported: ignored", ln, _col(code, 0),
                       key=op)
        else:
            raise k.err(f"unknown operation {op!r} (expected one of {' '.join(OPS)} or x-*)", ln, _col(code, 0),
                        cls=UnsupportedError if op.isidentifier() else PatternSyntaxError,
                        code="unknown-op")
    if first:
        raise k.err("empty pattern (no rows)", 0, 0, code="empty")
    if m is None:
        raise k.err("knitout program forms no loops", 0, 0, code="empty")
    m.end_row()
    if not m.l_rec:
        raise k.err("knitout program forms no loops", 0, 0, code="empty")
    for c, stitched in hooked.items():
        if c in carriers_in:
            m.warn("hook-not-released", f"carrier {c} is still held by the yarn inserting hook at the end "
                   f"(no releasehook)", getattr(k, "carriers_line", 0), 1, key="hook:" + c)
    if x_count:
        header["x-extensions"] = str(x_count)
    if settings:
        header["settings"] = "; ".join(f"{a} {b}" for a, b in settings.items())
    gauge = float(header["Gauge"]) if "Gauge" in header else 0.0
    return m.finish(fmt="knitout", gauge=gauge, header=header)


_STITCH_OPS = frozenset(("knit", "tuck", "miss", "split"))
_ARITY = {"knit": "D N CS (direction, needle, carriers)", "tuck": "D N CS (direction, needle, carriers)",
          "miss": "D N CS (direction, needle, carriers)", "split": "D N N2 CS", "xfer": "N N2", "drop": "N",
          "amiss": "N", "rack": "a racking R", "stitch": "L T (stitch size)"}


def _arity(k, op, ln, code):
    return k.err(f"'{op}' expects {_ARITY.get(op, 'a carrier set')}", ln, _col(code, 0), code="arity")


def _machine(k: _K, header: dict, lim: dict, notes: list) -> Machine:
    """The machine for the program: profile from the caller or ';;Machine:', carriers checked against it."""
    mline = getattr(k, "machine_line", 0)
    try:
        prof, note = select_profile(lim["machine"], header.get("Machine"), ";;Machine:")
    except PatternError as e:
        raise k.err(e.message, mline, 1, code=e.code, cls=MachineError) from None
    m = Machine(source=k.source, profile=prof, lim=lim, max_width=lim["max_needles"], max_rack=lim["max_rack"])
    if note:
        m.warn("machine-profile", note, mline, 1)
    for code, msg, ln, col, key in notes:
        m.warn(code, msg, ln, col, key=key)
    if prof.carriers is not None:
        cl = getattr(k, "carriers_line", 0)
        if len(k.carrier_names) > len(prof.carriers):
            raise k.err(f"';;Carriers:' names {len(k.carrier_names)} carriers; the {prof.name!r} profile has "
                        f"{len(prof.carriers)} ({' '.join(prof.carriers)})", cl, 1, cls=MachineError,
                        code="carrier")
        odd = [c for c in k.carrier_names if c not in prof.carriers]
        if odd:
            m.warn("carrier-names", f"carrier name(s) {' '.join(odd)} are not the {prof.name!r} profile's "
                   f"({' '.join(prof.carriers)}); carriers are taken in ';;Carriers:' order", cl, 1)
    return m
