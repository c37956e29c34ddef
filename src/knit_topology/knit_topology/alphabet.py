"""Parser of the point-paper ("vermiculation") alphabet of Chalençon et al. (grammar: README.md).

One line is one row of the point paper. A column is a needle *position*: column c is front
needle c, and the rear needle facing it at racking r (back b faces front b + r), i.e. rear
needle c - r. Rows alternate carriage direction, starting with ``@direction`` (default ``+``,
increasing needle numbers, left to right as written).
"""
from __future__ import annotations

import re

from .errors import LimitError, MachineError, PatternError, PatternSyntaxError, over_limit
from .machine import BACK, FRONT, Machine
from .profiles import select as select_profile
from ._text import decode, limits as _limits, lines

SYMBOLS = "gevnTt-"
EXPECTED = "expected one of g e v n T t R r -"
_MAX_DEPTH = 32
HEADER_KEYS = ("machine", "gauge", "yarn", "needles", "max-rack", "direction", "name", "description")
_RUN = re.compile(r"[gevnTt-]+")   # a run of plain symbols, consumed at C speed


class _Row:
    """A compiled row line: shifts, transfers, and loop-forming ops grouped by column."""

    __slots__ = ("line", "shifts", "transfers", "cols", "n_loops")

    def __init__(self, line, shifts, transfers, cols):
        self.line = line
        self.shifts = shifts          # [(delta_rack, column)]
        self.transfers = transfers    # [(c, 'T'|'t', column)]
        self.cols = cols              # [(c, ((sym, column), ...))] sorted by c
        self.n_loops = sum(len(ops) for _, ops in cols)


class _Parser:
    def __init__(self, source, lim):
        self.source = source
        self.lim = lim
        self.notes = []      # warnings found while reading (code, message, line, column)

    def err(self, msg, line, col, code="syntax", cls=PatternSyntaxError):
        return cls(msg, source=self.source, line=line, column=col, code=code)

    # -- numbers -------------------------------------------------------------------------
    def number(self, s, i, line, what, signed=False):
        j = i
        if signed and j < len(s) and s[j] in "+-":
            j += 1
        k = j
        while k < len(s) and s[k].isdigit() and s[k].isascii():
            k += 1
        if k == j:
            raise self.err(f"{what} needs a whole number here", line, i + 1)
        if k - j > 9:
            raise self.err(f"{what}: number {s[i:k]!r} is too large", line, i + 1, code="bad-number")
        return int(s[i:k]), k

    def count(self, s, i, line, what):
        """Parse '*N' at s[i]; return (N, next index)."""
        if i >= len(s) or s[i] != "*":
            raise self.err(f"{what} needs a repeat count '*N'", line, i + 1)
        n, k = self.number(s, i + 1, line, "repeat count")
        if n < 1:
            raise self.err("repeat count must be at least 1", line, i + 2, code="bad-number")
        return n, k

    # -- row cells -------------------------------------------------------------------------
    def cells(self, s, i, line, depth, closing):
        """Parse atoms until `closing` (or end); return (items, index after)."""
        if depth > _MAX_DEPTH:
            raise self.err(f"groups nested deeper than {_MAX_DEPTH}", line, i + 1, code="too-deep")
        items = []
        n = len(s)
        while True:
            while i < n and s[i] in " \t":
                i += 1
            if i >= n:
                if closing:
                    raise self.err(f"missing '{closing}'", line, i + 1, code="unbalanced")
                return items, i
            ch = s[i]
            col = i + 1
            if ch == closing:
                return items, i + 1
            if ch in SYMBOLS:
                m = _RUN.match(s, i)
                j = m.end()
                if j < n and s[j] == "*":
                    j -= 1          # the last symbol takes the repeat
                if j - i > 1:
                    items.append(("s", s[i:j], col))
                    i = j
                    continue
                atom, i = ("c", ch, col), i + 1
            elif ch == "[":
                j = s.find("]", i + 1)
                if j < 0:
                    raise self.err("missing ']' closing the two-bed cell", line, col, code="unbalanced")
                atom, i = ("c", self.stack(s, i + 1, j, line), col), j + 1
            elif ch == "(":
                inner, i = self.cells(s, i + 1, line, depth + 1, ")")
                if not inner:
                    raise self.err("empty group '()'", line, col, code="syntax")
                if i < n and s[i] == "*":
                    cnt, i = self.count(s, i, line, "group")
                else:
                    cnt = 1
                atom = ("g", inner, cnt, col)
            elif ch in "Rr":
                raise self.err(f"shift '{ch}' must come before the row's cells", line, col, code="shift-position")
            elif ch in ")]}":
                raise self.err(f"unexpected '{ch}'", line, col, code="unbalanced")
            else:
                raise self.err(f"unknown symbol {ch!r} ({EXPECTED})", line, col, code="unknown-symbol")
            if atom[0] == "c" and i < n and s[i] == "*":
                cnt, i = self.count(s, i, line, "cell")
                atom = ("g", [atom], cnt, col)
            items.append(atom)

    def stack(self, s, a, b, line):
        """A two-bed cell '[..]': ops at one column, done in the written order."""
        ops = []
        front = rear = xfer = 0
        for k in range(a, b):
            ch = s[k]
            if ch in " \t":
                continue
            if ch not in "gevnTt":
                what = "'-' is not allowed in a two-bed cell" if ch == "-" else f"unknown symbol {ch!r} ({EXPECTED})"
                raise self.err(what, line, k + 1, code="unknown-symbol" if ch != "-" else "bad-cell")
            if ch in "gv":
                front += 1
            elif ch in "en":
                rear += 1
            else:
                xfer += 1
            if front > 1 or rear > 1 or xfer > 1:
                raise self.err("a two-bed cell has at most one front op (g/v), one rear op (e/n) "
                               "and one transfer (T/t)", line, k + 1, code="bad-cell")
            ops.append((ch, k + 1))
        if not ops:
            raise self.err("empty two-bed cell '[]'", line, a, code="bad-cell")
        return tuple(ops)

    def width(self, items, limit, line, start=0):
        """Width of the expanded cells; raise as soon as it passes `limit`."""
        w = start
        for it in items:
            if it[0] == "c":
                w += 1
                if w > limit:
                    raise self.too_wide(limit, line, it[2])
            elif it[0] == "s":
                w += len(it[1])
                if w > limit:
                    raise self.too_wide(limit, line, it[2] + len(it[1]) - (w - limit))
            else:
                inner = self.width(it[1], limit, line)
                if inner and w + inner * it[2] > limit:
                    raise self.too_wide(limit, line, it[3])
                w += inner * it[2]
        return w

    def too_wide(self, limit, line, col):
        return self.err(f"row is wider than the bed ({limit} needles)", line, col,
                        code="too-wide", cls=MachineError)

    def expand(self, items, out):
        for it in items:
            if it[0] == "c":
                out.append((it[1], it[2]))
            elif it[0] == "s":
                out.extend(zip(it[1], range(it[2], it[2] + len(it[1]))))
            else:
                for _ in range(it[2]):
                    self.expand(it[1], out)
        return out

    def row(self, s, i, line, bed_width):
        """Compile a row line (shifts then cells) from s[i:]."""
        shifts = []
        n = len(s)
        while True:
            while i < n and s[i] in " \t":
                i += 1
            if i < n and s[i] in "Rr":
                k, j = self.number(s, i + 1, line, f"shift '{s[i]}'", signed=True)
                shifts.append((k if s[i] == "R" else -k, i + 1))  # R: front bed left = +rack
                i = j
            else:
                break
        items, _ = self.cells(s, i, line, 0, None)
        self.width(items, bed_width, line)
        flat = self.expand(items, [])
        transfers, cols = [], []
        t_app, c_app = transfers.append, cols.append
        for c, (cell, col) in enumerate(flat):
            if cell.__class__ is str:   # one symbol (the common case, kept cheap)
                if cell == "-":
                    continue
                if cell == "T" or cell == "t":
                    t_app((c, cell, col))
                else:
                    c_app((c, ((cell, col),)))
                continue
            loops = tuple(op for op in cell if op[0] in "gevn")
            transfers.extend((c, op[0], op[1]) for op in cell if op[0] in "Tt")
            if loops:
                c_app((c, loops))
        return _Row(line, shifts, transfers, cols)

    # -- file structure ----------------------------------------------------------------------
    def parse(self, text):
        """Compile the text into a tree of rows and blocks, counting rows, loops and transfers as it goes:
        a budget is refused as soon as the part read so far exceeds it (an open block counts once)."""
        lim = self.lim
        self.prescan(text)
        header, hlines = {}, {}
        self.profile = None
        bed_width = max_rack = None
        root = []
        # (items, line of '{', column, [lines, loops, transfer ops] inside this block, expanded)
        stack = [(root, 0, 0, [0, 0, 0])]
        for ln, raw in lines(text):
            s = raw.split("#", 1)[0]
            t = s.strip(" \t")
            if not t:
                continue
            first = len(s) - len(s.lstrip(" \t"))
            if t[0] == "@":
                if self.profile is not None:
                    raise self.err("header lines must come before the first row", ln, first + 1, code="header")
                parts = t[1:].split(None, 1)
                key = parts[0].lower() if parts else ""
                value = parts[1].strip() if len(parts) > 1 else ""
                self.header(key, value, header, ln, first + 1)
                hlines[key] = (ln, first + 1)
                continue
            if self.profile is None:
                bed_width, max_rack = self.machine(header, hlines)
            if t == "{":
                if len(stack) > _MAX_DEPTH:
                    raise self.err(f"blocks nested deeper than {_MAX_DEPTH}", ln, first + 1, code="too-deep")
                stack.append(([], ln, first + 1, [0, 0, 0]))
            elif t[0] == "}":
                if len(stack) == 1:
                    raise self.err("'}' without a matching '{'", ln, first + 1, code="unbalanced")
                cnt, k = self.count(s, first + 1, ln, "block '}'")
                self.trailing(s, k, ln)
                items, _, _, inner = stack.pop()
                if not items:  # would only spin: refuse rather than loop over nothing N times
                    raise self.err("empty block '{ }'", ln, first + 1, code="syntax")
                stack[-1][0].append(("b", items, cnt, ln))
                self.add(stack, [c * cnt for c in inner], ln)
            elif t[0] == "{":
                j = s.find("}", first)
                if j < 0:
                    raise self.err("missing '}' (a block spanning lines opens with '{' alone on its line)",
                                   ln, first + 1, code="unbalanced")
                cnt, k = self.count(s, j + 1, ln, "block '}'")
                self.trailing(s, k, ln)
                inner = s[:j]
                row = self.row(inner, first + 1, ln, bed_width)
                stack[-1][0].append(("b", [("r", row)], cnt, ln))
                self.add(stack, [cnt, cnt * row.n_loops, cnt * len(row.transfers)], ln)
            else:
                row = self.row(s, first, ln, bed_width)
                stack[-1][0].append(("r", row))
                self.add(stack, [1, row.n_loops, len(row.transfers)], ln)
        if len(stack) > 1:
            _, ln, col, _ = stack[-1]
            raise self.err("block '{' is never closed", ln, col, code="unbalanced")
        if self.profile is None or stack[0][3][0] == 0:
            raise self.err("empty pattern (no rows)", 0, 0, code="empty")
        self.counts = stack[0][3]
        return root, header, bed_width, max_rack

    def prescan(self, text):
        """Lower bounds before compiling anything: every row line is at least one row and every g/e/v/n symbol at
        least one loop (repeats only multiply). A budget already crossed is refused at that line, cheaply."""
        max_rows, max_loops = self.lim["max_rows"], self.lim["max_loops"]
        rows = loops = 0
        for ln, raw in lines(text):
            t = raw.split("#", 1)[0].strip(" \t")
            if not t or t[0] in "@}" or t == "{":
                continue
            rows += 1
            loops += t.count("g") + t.count("e") + t.count("v") + t.count("n")
            if rows > max_rows:
                raise over_limit("rows (lines after expanding repeats)", rows, "max_rows", max_rows,
                                 source=self.source, line=ln, code="too-many-rows", at_least=True)
            if loops > max_loops:
                raise over_limit("loops", loops, "max_loops", max_loops, source=self.source, line=ln,
                                 code="too-many-loops", at_least=True)

    def add(self, stack, counts, ln):
        """Add a row's or a closed block's counts to the innermost block; check the totals read so far."""
        stack[-1][3][0] += counts[0]
        stack[-1][3][1] += counts[1]
        stack[-1][3][2] += counts[2]
        lim = self.lim
        for i, (what, name, code) in enumerate((("rows (lines after expanding repeats)", "max_rows", "too-many-rows"),
                                                ("loops", "max_loops", "too-many-loops"),
                                                ("transfer operations", "max_transfers", "too-many-transfers"))):
            total = sum(f[3][i] for f in stack)
            if total > lim[name]:
                raise over_limit(what, total, name, lim[name], source=self.source, line=ln, code=code,
                                 at_least=len(stack) > 1)

    def machine(self, header, hlines):
        """Resolve the machine profile once the headers are read; (bed width, max rack)."""
        try:
            prof, note = select_profile(self.lim["machine"], header.get("machine"), "@machine")
        except PatternError as e:
            ln, col = hlines.get("machine", (0, 0))
            raise self.err(e.message, ln, col, code=e.code, cls=MachineError) from None
        self.profile = prof
        if note:
            ln, col = hlines.get("machine", (0, 0))
            self.notes.append(("machine-profile", note, ln, col))
        width = int(self.lim["max_needles"] or prof.needles)
        rack = float(prof.max_rack if self.lim["max_rack"] is None else self.lim["max_rack"])
        if "needles" in header:
            v = int(header["needles"])
            if v > width:
                ln, col = hlines["needles"]
                raise self.err(f"@needles {v} is wider than the bed ({width} needles, profile {prof.name!r})",
                               ln, col, code="header")
            width = v
        if "max-rack" in header:
            v = float(header["max-rack"])
            if v > rack:
                ln, col = hlines["max-rack"]
                raise self.err(f"@max-rack {header['max-rack']} is beyond the machine's racking (±{rack:g}, "
                               f"profile {prof.name!r})", ln, col, code="header")
            rack = v
        return width, rack

    def trailing(self, s, k, ln):
        rest = s[k:].strip(" \t")
        if rest:
            raise self.err(f"unexpected {rest[0]!r} after the repeat count", ln, k + 1 + (len(s[k:]) - len(s[k:].lstrip(" \t"))))

    def header(self, key, value, header, ln, col):
        if key not in HEADER_KEYS:
            raise self.err(f"unknown header '@{key}' (expected one of "
                           + " ".join("@" + k for k in HEADER_KEYS) + ")", ln, col, code="header")
        if key in header:
            raise self.err(f"header '@{key}' given twice", ln, col, code="header")
        if not value:
            raise self.err(f"header '@{key}' needs a value", ln, col, code="header")
        if key == "gauge":
            try:
                g = float(value)
            except ValueError:
                g = -1.0
            if not (0 < g < 1000):
                raise self.err(f"@gauge must be a positive number of needles per inch, not {value!r}", ln, col,
                               code="header")
        elif key == "needles":
            if not value.isdigit() or not (1 <= int(value) <= 100_000):
                raise self.err(f"@needles must be a whole number of needles (at most the bed's), not {value!r}",
                               ln, col, code="header")
        elif key == "max-rack":
            if not value.isdigit():
                raise self.err(f"@max-rack must be a whole number of needles (at most the machine's), "
                               f"not {value!r}", ln, col, code="header")
        elif key == "direction" and value not in ("+", "-"):
            raise self.err(f"@direction must be '+' or '-', not {value!r}", ln, col, code="header")
        header[key] = value


def _walk(items):
    """Rows in knitting order, blocks expanded lazily."""
    for it in items:
        if it[0] == "r":
            yield it[1]
        else:
            for _ in range(it[2]):
                yield from _walk(it[1])


def parse_alphabet(text: str | bytes, source: str = "<text>", **limits):
    """Parse alphabet text into a ``Topology``. Limits and options: ``_text.DEFAULT_LIMITS``, ``_text.OPTIONS``."""
    lim = _limits(source, limits)
    s = decode(text, source, lim["max_bytes"])
    p = _Parser(source, lim)
    root, header, bed_width, max_rack = p.parse(s)
    m = Machine(source=source, profile=p.profile, lim=lim, needle_lo=0, needle_hi=bed_width - 1,
                max_width=bed_width, max_rack=max_rack)
    for code, msg, ln, col in p.notes:
        m.warn(code, msg, ln, col)
    direction = -1 if header.get("direction") == "-" else 1
    rack = 0
    knit, tuck, xfer = m.knit, m.tuck, m.xfer
    nrow = 0
    for row in _walk(root):
        ln = row.line
        try:
            for delta, col in row.shifts:
                rack += delta
                m.set_rack(rack, ln, col)
            for c, sym, col in row.transfers:
                if sym == "T":
                    xfer(BACK, c - rack, FRONT, c, ln, col)
                else:
                    xfer(FRONT, c, BACK, c - rack, ln, col)
            if row.cols:
                m.begin_row(direction, 0, ln)
                for c, ops in (row.cols if direction > 0 else reversed(row.cols)):
                    for sym, col in ops:
                        if sym == "g":
                            knit(FRONT, c, ln, col)
                        elif sym == "e":
                            knit(BACK, c - rack, ln, col)
                        elif sym == "v":
                            tuck(FRONT, c, ln, col)
                        else:
                            tuck(BACK, c - rack, ln, col)
                m.end_row()
                direction = -direction
        except LimitError:
            raise
        except PatternError as e:
            raise type(e)(f"{e.message} (pattern line {nrow + 1} after expanding repeats)", source=e.source,
                          line=e.line, column=e.column, code=e.code) from None
        nrow += 1
    gauge = float(header.get("gauge", 0.0))
    return m.finish(fmt="alphabet", gauge=gauge, header=header)
