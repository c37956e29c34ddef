"""A V-bed knitting machine state: which loops each needle (and slider) of both beds holds.

Shared by the alphabet and knitout parsers so that both formats mean the same thing.
Rules (what a machine does, as the knitout specification says; see README.md "Machine model"):

- knit: the new loop is pulled through *every* loop held on the needle (old loop and any stacked
  tucks); those loops are knocked over (consumed) and the needle then holds only the new loop.
  A knit on an empty needle starts a loop with no parents (cast-on / increase).
- tuck: the new loop is laid in the hook next to the held loops; nothing is consumed.
- split: like knit, but the old loops move to the opposite needle instead of being knocked over.
- xfer: all loops of a needle move to the opposite bed's needle (or slider) facing it at the current
  racking (front f faces back b when f == b + racking) and stack there. From an empty needle it moves
  nothing: a no-op with a warning (``empty_transfer="error"`` makes it an error, "ignore" silent).
- sliders (knitout ``fs``/``bs``, when the profile has them): they only hold loops; loops go to and from
  them by xfer, and a knit on the needle leaves its slider's loops alone.
- drop: loops leave the needle without being knitted through; they stay "unconsumed".

Work is O(1) per operation: a transfer moves the needle's stack (a list) by reference; stacking onto a
non-empty needle appends the smaller stack to the larger, at most ``max_stack`` ids. Which loops each
transfer moved is recorded as (stack, length) and only spelled out by ``finish()``; stacks only grow
while held, so that prefix never changes. A loop's final needle is set when it leaves the needles
(knitted through, dropped) or at the end. Every budget (loops, rows, transfers, loop moves, stack height)
is checked as it is reached, in O(1), before any of that output is built.

Loop ids are creation order. ``through`` and held stacks are sorted by id (the stack order does not
change topology: a knit pulls through all of them together).
"""
from __future__ import annotations

from .errors import MachineError, PatternWarning, over_limit
from .model import Bed, Loop, LoopKind, Row, Topology, Transfer
from .profiles import MachineProfile

FRONT, BACK = 0, 1
FRONT_SLIDER, BACK_SLIDER = 2, 3          # a slot is bed + 2 * slider
KNIT, TUCK, SPLIT = 0, 1, 2
_BEDS = (Bed.FRONT, Bed.BACK, Bed.FRONT, Bed.BACK)
_KINDS = (LoopKind.KNIT, LoopKind.TUCK, LoopKind.SPLIT)
_SLOT_NAME = ("front", "back", "front slider", "back slider")
_KNITOUT = ("f", "b", "fs", "bs")


def needle_name(slot: int, n: int) -> str:
    return f"{_KNITOUT[slot]}{n}"


class Machine:
    """Mutable machine state; call ``finish()`` once for the immutable ``Topology``."""

    def __init__(self, *, source: str, profile: MachineProfile, lim: dict, needle_lo: int | None = None,
                 needle_hi: int | None = None, max_width: int | None = None, max_rack: float | None = None):
        self.source = source
        self.profile = profile
        self.max_rack = float(profile.max_rack if max_rack is None else max_rack)
        self.needle_lo = needle_lo      # fixed bed (alphabet): needles needle_lo..needle_hi
        self.needle_hi = needle_hi
        self.max_width = int(profile.needles if max_width is None else max_width)  # knitout: used range width
        self.max_loops = int(lim["max_loops"])
        self.max_rows = int(lim["max_rows"])
        self.max_transfers = int(lim["max_transfers"])
        self.max_moves = int(lim["max_loop_moves"])
        self.max_stack = int(lim["max_stack"])
        self.empty_transfer = lim["empty_transfer"]
        self.rack = 0.0
        self.held: dict[tuple[int, int], list[int]] = {}
        # loops: (row, needle, bed, kind, yarn, yarn order, direction, through) records; Loop objects are
        # built once at the end, with the final needle/bed columns
        self.l_rec: list[tuple] = []
        self.f_needle: list[int] = []
        self.f_bed: list[int] = []
        self.consumed: list[bool] = []
        self.yarn_next: dict[int, int] = {}
        self.rows: list[Row] = []
        self.n_rows = 0
        self._xrec: list[tuple] = []    # (row, stack, length, from_slot, n, to_slot, n2, racking)
        self.n_xfer_ops = 0
        self.n_moves = 0
        self.max_held = 0
        self.ids_copied = 0             # loop ids copied by stack merges (each at most max_stack per transfer)
        self.used_lo: int | None = None
        self.used_hi: int | None = None
        self.settings: tuple = ()      # machine settings in force, copied into each row
        self._warn: dict[str, PatternWarning] = {}
        self._row = None  # [direction, racking, yarn, loops, source_line, settings]

    # -- helpers -----------------------------------------------------------------------------
    def error(self, cls, code, msg, line, col):
        return cls(msg, source=self.source, line=line, column=col, code=code)

    def warn(self, code: str, message: str, line: int, col: int, key: str | None = None) -> None:
        """Record a warning; repeats of one code (or key) are counted (the first location is kept)."""
        key = key or code
        w = self._warn.get(key)
        if w is None:
            self._warn[key] = PatternWarning(code, message, source=self.source, line=line, column=col)
        else:
            w.count += 1

    @property
    def warnings(self) -> tuple:
        return tuple(self._warn.values())

    def _slot_ok(self, slot: int, n: int, line: int, col: int, what: str) -> None:
        p = self.profile
        if slot >= 2 and not p.sliders:
            raise self.error(MachineError, "no-sliders",
                             f"{what} on slider {needle_name(slot, n)}: the {p.name!r} profile has no sliders "
                             f"(select a machine with sliders, e.g. machine=swg_vbed or ;;Machine: SWG091N2)",
                             line, col)
        if slot % 2 == BACK and p.beds < 2:
            raise self.error(MachineError, "no-back-bed",
                             f"{what} on back-bed {needle_name(slot, n)}: the {p.name!r} profile has a single bed",
                             line, col)

    def _touch(self, slot: int, n: int, line: int, col: int) -> None:
        if self.needle_lo is not None and not (self.needle_lo <= n <= self.needle_hi):
            raise self.error(MachineError, "needle-out-of-bed",
                             f"{_SLOT_NAME[slot]} needle {n} is outside the bed "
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
            raise self.error(MachineError, "too-wide",
                             f"needle range {lo}..{hi} is wider than the bed ({self.max_width} needles, "
                             f"profile {self.profile.name!r})", line, col)

    def _height(self, stack: list, slot: int, n: int, line: int, col: int) -> None:
        h = len(stack)
        if h > self.max_held:
            self.max_held = h
            if h > self.max_stack:
                raise over_limit(f"loops held on needle {needle_name(slot, n)}", h, "max_stack", self.max_stack,
                                 source=self.source, line=line, column=col, code="stack-too-high")
        lpn = self.profile.loops_per_needle
        if lpn and h > lpn:
            self.warn("needle-overload", f"needle {needle_name(slot, n)} holds {h} loops, more than the "
                      f"{self.profile.name!r} profile's {lpn} (a machine may drop or break them)", line, col)

    # -- rows --------------------------------------------------------------------------------
    def begin_row(self, direction: int, yarn: int, source_line: int) -> None:
        self.end_row()
        self._row = [direction, self.rack, yarn, [], source_line, self.settings]

    def end_row(self) -> None:
        r = self._row
        if r is not None and r[3]:
            if len(self.rows) >= self.max_rows:
                raise over_limit("rows (carriage passes that form loops)", len(self.rows) + 1, "max_rows",
                                 self.max_rows, source=self.source, line=r[4], code="too-many-rows",
                                 at_least=True)
            self.rows.append(Row(index=len(self.rows), direction=r[0], racking=r[1], yarn=r[2],
                                 loops=tuple(r[3]), source_line=r[4], settings=r[5]))
        self._row = None

    @property
    def row_open(self) -> bool:
        return self._row is not None

    # -- operations --------------------------------------------------------------------------
    def set_rack(self, rack: float, line: int, col: int) -> None:
        p = self.profile
        if abs(rack) > self.max_rack + 1e-9:
            raise self.error(MachineError, "rack-limit",
                             f"racking {_fmt(rack)} is beyond the machine's limit of ±{_fmt(self.max_rack)} needles "
                             f"(profile {p.name!r}; another machine: machine=NAME or the pattern's machine header)",
                             line, col)
        if not p.rack_allowed(rack):
            raise self.error(MachineError, "rack-fraction",
                             f"racking {_fmt(rack)} is not one the {p.name!r} profile can set ({p.rack_text()})",
                             line, col)
        self.rack = float(rack)

    def _new_loop(self, bed, n, kind, through, line, col) -> int:
        r = self._row
        lid = len(self.l_rec)
        if lid >= self.max_loops:
            raise over_limit("loops", lid + 1, "max_loops", self.max_loops, source=self.source, line=line,
                             column=col, code="too-many-loops", at_least=True)
        yarn = r[2]
        order = self.yarn_next.get(yarn, 0)
        self.yarn_next[yarn] = order + 1
        self.l_rec.append((len(self.rows), n, bed, kind, yarn, order, r[0], through))
        self.f_needle.append(n)
        self.f_bed.append(bed)
        self.consumed.append(False)
        r[3].append(lid)
        return lid

    def _leave(self, loops, bed: int, n: int, consumed: bool) -> None:
        """Loops leave the needles at (bed, n): knitted through (consumed) or dropped."""
        fn, fb, cons = self.f_needle, self.f_bed, self.consumed
        for p in loops:
            fn[p] = n
            fb[p] = bed
            if consumed:
                cons[p] = True

    def _stitch_slot(self, slot, n, line, col, what):
        if slot == FRONT or (slot == BACK and self.profile.beds == 2):  # the common case, cheap
            self._touch(slot, n, line, col)
            return
        if slot >= 2:
            self._slot_ok(slot, n, line, col, what)
            raise self.error(MachineError, "slider-stitch",
                             f"{what} on slider {needle_name(slot, n)}: sliders only hold loops "
                             f"(transfer them to a needle first)", line, col)
        self._slot_ok(slot, n, line, col, what)
        self._touch(slot, n, line, col)

    def knit(self, bed: int, n: int, line: int, col: int) -> int:
        self._stitch_slot(bed, n, line, col, "knit")
        parents = self.held.pop((bed, n), None)
        if parents:
            through = tuple(sorted(parents))
            self._leave(through, bed, n, True)
        else:
            through = ()
        lid = self._new_loop(bed, n, KNIT, through, line, col)
        self.held[(bed, n)] = [lid]
        return lid

    def tuck(self, bed: int, n: int, line: int, col: int) -> int:
        self._stitch_slot(bed, n, line, col, "tuck")
        lid = self._new_loop(bed, n, TUCK, (), line, col)
        stack = self.held.get((bed, n))
        if stack is None:
            self.held[(bed, n)] = [lid]
        else:
            stack.append(lid)
            self._height(stack, bed, n, line, col)
        return lid

    def _check_pair(self, slot, n, slot2, n2, line, col, what):
        self._slot_ok(slot, n, line, col, what)
        self._slot_ok(slot2, n2, line, col, what)
        if slot2 % 2 == slot % 2:
            raise self.error(MachineError, "same-bed",
                             f"{what} from {needle_name(slot, n)} to the same bed ({needle_name(slot2, n2)})",
                             line, col)
        front, back = (n, n2) if slot % 2 == FRONT else (n2, n)
        if abs(front - back - self.rack) > 1e-9:
            raise self.error(MachineError, "misaligned",
                             f"{what} between front {front} and back {back} needs racking {front - back}, "
                             f"but the racking is {_fmt(self.rack)}", line, col)

    def _move(self, loops: list, slot2: int, n2: int, slot: int, n: int, line: int, col: int) -> None:
        """Stack ``loops`` (a held list, not copied) onto (slot2, n2); record the transfer."""
        k = len(loops)
        self.n_moves += k
        if self.n_moves > self.max_moves:
            raise over_limit("loop moves by transfers (loops carried, summed over transfers)", self.n_moves,
                             "max_loop_moves", self.max_moves, source=self.source, line=line, column=col,
                             code="too-many-loop-moves", at_least=True)
        self._xrec.append((len(self.rows), loops, k, slot, n, slot2, n2, self.rack))
        dst = self.held.get((slot2, n2))
        if not dst:
            self.held[(slot2, n2)] = loops
            if k > 1:
                self._height(loops, slot2, n2, line, col)
            return
        self.ids_copied += min(k, len(dst))
        if len(dst) >= k:      # append the smaller stack to the larger one: prefixes never change
            dst.extend(loops)
        else:
            loops.extend(dst)
            self.held[(slot2, n2)] = dst = loops
        self._height(dst, slot2, n2, line, col)

    def _count_xfer(self, line, col):
        self.n_xfer_ops += 1
        if self.n_xfer_ops > self.max_transfers:
            raise over_limit("transfer operations", self.n_xfer_ops, "max_transfers", self.max_transfers,
                             source=self.source, line=line, column=col, code="too-many-transfers", at_least=True)

    def split(self, bed: int, n: int, bed2: int, n2: int, line: int, col: int) -> int:
        self._check_pair(bed, n, bed2, n2, line, col, "split")
        self._stitch_slot(bed, n, line, col, "split")
        self._touch(bed2, n2, line, col)
        self._count_xfer(line, col)
        parents = self.held.pop((bed, n), None)
        through = tuple(sorted(parents)) if parents else ()
        for p in through:
            self.consumed[p] = True
        lid = self._new_loop(bed, n, SPLIT, through, line, col)
        self.held[(bed, n)] = [lid]
        if parents:
            self._move(parents, bed2, n2, bed, n, line, col)
        return lid

    def xfer(self, slot: int, n: int, slot2: int, n2: int, line: int, col: int) -> None:
        self._check_pair(slot, n, slot2, n2, line, col, "transfer")
        self._count_xfer(line, col)
        loops = self.held.pop((slot, n), None)
        if not loops:
            mode = self.empty_transfer
            if mode == "error":
                raise self.error(MachineError, "empty-transfer",
                                 f"transfer from empty {_SLOT_NAME[slot]} needle {n} (to {needle_name(slot2, n2)}, "
                                 f"racking {_fmt(self.rack)}): nothing is held there", line, col)
            if mode == "warn":
                self.warn("empty-transfer", f"transfer from empty needle {needle_name(slot, n)} to "
                          f"{needle_name(slot2, n2)} moves nothing (a no-op, as on a machine)", line, col)
            return
        self._touch(slot, n, line, col)
        self._touch(slot2, n2, line, col)
        self._move(loops, slot2, n2, slot, n, line, col)

    def drop(self, slot: int, n: int, line: int, col: int) -> None:
        self._slot_ok(slot, n, line, col, "drop")
        loops = self.held.pop((slot, n), None)  # dropped loops stay unconsumed (a live edge / ladder)
        if loops:
            self._leave(loops, slot % 2, n, False)

    # -- result ------------------------------------------------------------------------------
    def finish(self, *, fmt: str, gauge: float, header: dict) -> Topology:
        self.end_row()
        beds, kinds = _BEDS, _KINDS
        stacks: dict = {}
        for (slot, n), ids in self.held.items():
            if ids:
                self._leave(ids, slot % 2, n, False)
                stacks.setdefault((beds[slot], n), []).extend(ids)  # a slider's loops sit at its needle
        loops = tuple(
            Loop(i, r, n, beds[b], kinds[k], y, o, d, th, fn, beds[fb])
            for i, ((r, n, b, k, y, o, d, th), fn, fb) in enumerate(zip(self.l_rec, self.f_needle, self.f_bed)))
        held = tuple((key, tuple(sorted(ids))) for key, ids in sorted(stacks.items()))
        unconsumed = tuple(i for i, c in enumerate(self.consumed) if not c)
        transfers = tuple(Transfer(row=r, loops=tuple(sorted(st[:k])), from_bed=beds[s], from_needle=n,
                                   to_bed=beds[s2], to_needle=n2, racking=rk, from_slider=s >= 2, to_slider=s2 >= 2)
                          for r, st, k, s, n, s2, n2, rk in self._xrec)
        lo = self.used_lo if self.used_lo is not None else 0
        hi = self.used_hi if self.used_hi is not None else -1
        return Topology(loops=loops, rows=tuple(self.rows), transfers=transfers,
                        needle_count=hi - lo + 1, min_needle=lo, held=held, unconsumed=unconsumed,
                        source=self.source, format=fmt, gauge=float(gauge), header=dict(header),
                        warnings=self.warnings, profile=self.profile.name, stats=self.stats())

    def stats(self) -> dict:
        """Work done: counts the budgets bound (and the ids stack merges copied)."""
        return {"loops": len(self.l_rec), "rows": len(self.rows), "transfer_ops": self.n_xfer_ops,
                "transfers": len(self._xrec), "loop_moves": self.n_moves, "ids_copied": self.ids_copied,
                "max_stack": max(self.max_held, 1 if self.l_rec else 0)}


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else str(x)
