"""A V-bed knitting machine state: which loops each needle of both beds holds.

Shared by the alphabet and knitout parsers so that both formats mean the same thing.
Rules (what a machine does; see README.md "Machine model"):

- knit: the new loop is pulled through *every* loop held on the needle (old loop and any stacked
  tucks); those loops are knocked over (consumed) and the needle then holds only the new loop.
  A knit on an empty needle starts a loop with no parents (cast-on / increase): allowed.
- tuck: the new loop is laid in the hook next to the held loops; nothing is consumed.
- split (knitout): like knit, but the old loops move to the opposite needle instead of being
  knocked over.
- xfer: all loops of a needle move to the opposite bed's needle facing it at the current racking
  (front f faces back b when f == b + racking) and stack there. Transferring from an empty needle
  is an error by default (it is almost always a racking mistake); ``allow_empty_transfer`` makes
  it a no-op.
- drop: loops leave the needle without being knitted through; they stay "unconsumed".

Loop ids are creation order. ``through`` and held stacks are sorted by id (the stack order does
not change topology: a knit pulls through all of them together).
"""
from __future__ import annotations

from .errors import LimitError, MachineError
from .model import Bed, Loop, LoopKind, Row, Topology, Transfer

FRONT, BACK = 0, 1
KNIT, TUCK, SPLIT = 0, 1, 2
_BEDS = (Bed.FRONT, Bed.BACK)
_KINDS = (LoopKind.KNIT, LoopKind.TUCK, LoopKind.SPLIT)
_BED_NAME = ("front", "back")


class Machine:
    """Mutable machine state; call ``finish()`` once for the immutable ``Topology``."""

    def __init__(self, *, source: str, max_rack: float, needle_lo: int | None, needle_hi: int | None,
                 max_width: int, max_loops: int, allow_empty_transfer: bool = False):
        self.source = source
        self.max_rack = float(max_rack)
        self.needle_lo = needle_lo      # fixed bed (alphabet): needles needle_lo..needle_hi
        self.needle_hi = needle_hi
        self.max_width = int(max_width)  # free bed (knitout): width of the used range
        self.max_loops = int(max_loops)
        self.allow_empty_transfer = allow_empty_transfer
        self.rack = 0.0
        self.held: dict[tuple[int, int], list[int]] = {}
        # loop columns (struct of arrays; Loop objects are built once at the end)
        self.l_row: list[int] = []
        self.l_needle: list[int] = []
        self.l_bed: list[int] = []
        self.l_kind: list[int] = []
        self.l_yarn: list[int] = []
        self.l_order: list[int] = []
        self.l_dir: list[int] = []
        self.l_through: list[tuple[int, ...]] = []
        self.f_needle: list[int] = []
        self.f_bed: list[int] = []
        self.consumed: list[bool] = []
        self.yarn_next: dict[int, int] = {}
        self.rows: list[Row] = []
        self.transfers: list[Transfer] = []
        self.used_lo: int | None = None
        self.used_hi: int | None = None
        self._row = None  # [direction, racking, yarn, loops, source_line]

    # -- helpers -----------------------------------------------------------------------------
    def error(self, cls, code, msg, line, col):
        return cls(msg, source=self.source, line=line, column=col, code=code)

    def _touch(self, bed: int, n: int, line: int, col: int) -> None:
        if self.needle_lo is not None and not (self.needle_lo <= n <= self.needle_hi):
            raise self.error(MachineError, "needle-out-of-bed",
                             f"{_BED_NAME[bed]} needle {n} is outside the bed "
                             f"(needles {self.needle_lo}..{self.needle_hi}, racking {_fmt(self.rack)})",
                             line, col)
        lo, hi = self.used_lo, self.used_hi
        if lo is None:
            self.used_lo = self.used_hi = n
            return
        if n < lo:
            lo = self.used_lo = n
        elif n > hi:
            hi = self.used_hi = n
        if hi - lo + 1 > self.max_width:
            raise self.error(LimitError, "too-wide",
                             f"needle range {lo}..{hi} is wider than the bed ({self.max_width} needles)",
                             line, col)

    # -- rows --------------------------------------------------------------------------------
    def begin_row(self, direction: int, yarn: int, source_line: int) -> None:
        self.end_row()
        self._row = [direction, self.rack, yarn, [], source_line]

    def end_row(self) -> None:
        r = self._row
        if r is not None and r[3]:
            self.rows.append(Row(index=len(self.rows), direction=r[0], racking=r[1], yarn=r[2],
                                 loops=tuple(r[3]), source_line=r[4]))
        self._row = None

    @property
    def row_open(self) -> bool:
        return self._row is not None

    # -- operations --------------------------------------------------------------------------
    def set_rack(self, rack: float, line: int, col: int) -> None:
        if abs(rack) > self.max_rack + 1e-9:
            raise self.error(MachineError, "rack-limit",
                             f"racking {_fmt(rack)} is beyond the machine's limit of ±{_fmt(self.max_rack)} needles",
                             line, col)
        self.rack = float(rack)

    def _new_loop(self, bed, n, kind, through, line, col) -> int:
        r = self._row
        lid = len(self.l_row)
        if lid >= self.max_loops:
            raise self.error(LimitError, "too-many-loops", f"more than {self.max_loops} loops", line, col)
        yarn = r[2]
        order = self.yarn_next.get(yarn, 0)
        self.yarn_next[yarn] = order + 1
        self.l_row.append(len(self.rows))
        self.l_needle.append(n)
        self.l_bed.append(bed)
        self.l_kind.append(kind)
        self.l_yarn.append(yarn)
        self.l_order.append(order)
        self.l_dir.append(r[0])
        self.l_through.append(through)
        self.f_needle.append(n)
        self.f_bed.append(bed)
        self.consumed.append(False)
        r[3].append(lid)
        return lid

    def knit(self, bed: int, n: int, line: int, col: int) -> int:
        self._touch(bed, n, line, col)
        parents = self.held.pop((bed, n), None)
        if parents:
            parents.sort()
            consumed = self.consumed
            for p in parents:
                consumed[p] = True
            through = tuple(parents)
        else:
            through = ()
        lid = self._new_loop(bed, n, KNIT, through, line, col)
        self.held[(bed, n)] = [lid]
        return lid

    def tuck(self, bed: int, n: int, line: int, col: int) -> int:
        self._touch(bed, n, line, col)
        lid = self._new_loop(bed, n, TUCK, (), line, col)
        self.held.setdefault((bed, n), []).append(lid)
        return lid

    def _check_pair(self, bed, n, bed2, n2, line, col, what):
        if bed2 == bed:
            raise self.error(MachineError, "same-bed",
                             f"{what} from {_BED_NAME[bed]} {n} to the same bed ({_BED_NAME[bed2]} {n2})", line, col)
        front, back = (n, n2) if bed == FRONT else (n2, n)
        if abs(front - back - self.rack) > 1e-9:
            raise self.error(MachineError, "misaligned",
                             f"{what} between front {front} and back {back} needs racking {front - back}, "
                             f"but the racking is {_fmt(self.rack)}", line, col)

    def _move(self, loops, bed2, n2, bed, n):
        for lid in loops:
            self.f_needle[lid] = n2
            self.f_bed[lid] = bed2
        self.held.setdefault((bed2, n2), []).extend(loops)
        self.transfers.append(Transfer(row=len(self.rows), loops=tuple(sorted(loops)), from_bed=_BEDS[bed],
                                       from_needle=n, to_bed=_BEDS[bed2], to_needle=n2, racking=self.rack))

    def split(self, bed: int, n: int, bed2: int, n2: int, line: int, col: int) -> int:
        self._check_pair(bed, n, bed2, n2, line, col, "split")
        self._touch(bed, n, line, col)
        self._touch(bed2, n2, line, col)
        parents = sorted(self.held.pop((bed, n), ()))
        for p in parents:
            self.consumed[p] = True
        lid = self._new_loop(bed, n, SPLIT, tuple(parents), line, col)
        self.held[(bed, n)] = [lid]
        if parents:
            self._move(parents, bed2, n2, bed, n)
        return lid

    def xfer(self, bed: int, n: int, bed2: int, n2: int, line: int, col: int) -> None:
        self._check_pair(bed, n, bed2, n2, line, col, "transfer")
        loops = self.held.pop((bed, n), None)
        if not loops:
            if self.allow_empty_transfer:
                return
            raise self.error(MachineError, "empty-transfer",
                             f"transfer from empty {_BED_NAME[bed]} needle {n} (to {_BED_NAME[bed2]} {n2}, "
                             f"racking {_fmt(self.rack)}): nothing is held there", line, col)
        self._touch(bed, n, line, col)
        self._touch(bed2, n2, line, col)
        self._move(loops, bed2, n2, bed, n)

    def drop(self, bed: int, n: int, line: int, col: int) -> None:
        self.held.pop((bed, n), None)  # dropped loops stay unconsumed (a live edge / ladder)

    # -- result ------------------------------------------------------------------------------
    def finish(self, *, fmt: str, gauge: float, header: dict) -> Topology:
        self.end_row()
        beds, kinds = _BEDS, _KINDS
        loops = tuple(
            Loop(i, r, n, beds[b], kinds[k], y, o, d, th, fn, beds[fb])
            for i, (r, n, b, k, y, o, d, th, fn, fb) in enumerate(zip(
                self.l_row, self.l_needle, self.l_bed, self.l_kind, self.l_yarn, self.l_order,
                self.l_dir, self.l_through, self.f_needle, self.f_bed)))
        held = tuple(((beds[b], n), tuple(sorted(ids)))
                     for (b, n), ids in sorted(self.held.items()) if ids)
        unconsumed = tuple(i for i, c in enumerate(self.consumed) if not c)
        lo = self.used_lo if self.used_lo is not None else 0
        hi = self.used_hi if self.used_hi is not None else -1
        return Topology(loops=loops, rows=tuple(self.rows), transfers=tuple(self.transfers),
                        needle_count=hi - lo + 1, min_needle=lo, held=held, unconsumed=unconsumed,
                        source=self.source, format=fmt, gauge=float(gauge), header=dict(header))


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else str(x)
