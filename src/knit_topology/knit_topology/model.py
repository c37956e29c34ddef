"""Knit topology: the machine's view of a fabric, independent of geometry.

This module is the contract between the pattern parsers (alphabet, knitout) and every consumer
(rest-state geometry, mechanics, messages). It imports nothing from ROS.

Conventions
- Needles are integers; knitout direction ``+`` means increasing needle number (left to right
  as the machine operator sees the front bed).
- Racking ``r`` (in needles) follows knitout: back needle ``b`` faces front needle ``b + r``.
- Rows count from 0 in knitting order (row 0 is the cast-on/first course, knitted first, at
  the bottom of the fabric).
- Loop ids are their index in ``Topology.loops``; yarn order is the order along the yarn path.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum


class Bed(IntEnum):
    FRONT = 0
    BACK = 1


class LoopKind(IntEnum):
    KNIT = 0   # a new loop pulled through the loops held on the needle (face stitch on front bed)
    TUCK = 1   # a new loop laid into the hook; the held loops stay, the tuck is held with them
    SPLIT = 2  # knitout split: new loop formed while the old ones move to the other bed


@dataclass(frozen=True)
class Loop:
    """One loop of yarn formed on a needle."""

    id: int
    row: int                 # row (course) in which the loop was formed
    needle: int              # needle on which the loop was formed
    bed: Bed                 # bed on which it was formed: FRONT = face stitch, BACK = reverse stitch
    kind: LoopKind
    yarn: int                # carrier / yarn id
    yarn_order: int          # 0, 1, 2 ... along this yarn's path
    direction: int           # +1 or -1: carriage direction when formed
    through: tuple[int, ...] = ()  # ids of the loops it was pulled through (the loops it holds)
    # Where the loop sits when it is finally knitted through (or at the end of the program):
    final_needle: int = 0
    final_bed: Bed = Bed.FRONT


@dataclass(frozen=True)
class Transfer:
    """Loops moved from one needle to another (xfer, T/t symbols, split)."""

    row: int
    loops: tuple[int, ...]
    from_bed: Bed
    from_needle: int
    to_bed: Bed
    to_needle: int
    racking: float
    from_slider: bool = False  # knitout fs/bs: the loops left (or went to) the slider of that bed's needle
    to_slider: bool = False


@dataclass(frozen=True)
class Row:
    """One course: what the carriage did on one pass that formed loops."""

    index: int
    direction: int           # +1 or -1
    racking: float           # racking (needles) while this row was knitted
    yarn: int
    loops: tuple[int, ...]   # loop ids formed in this row, in yarn order
    source_line: int = 0     # line in the source file (1-based; 0 if generated)
    # machine settings in force for this pass (knitout `stitch`, `x-stitch-number`, `x-speed-number`...):
    # ((name, value), ...) as written; metadata only, not part of the fabric's identity
    settings: tuple[tuple[str, str], ...] = field(default=(), compare=False)


@dataclass(frozen=True)
class Topology:
    loops: tuple[Loop, ...]
    rows: tuple[Row, ...]
    transfers: tuple[Transfer, ...] = ()
    needle_count: int = 0            # width of the needle range used (needles 0..needle_count-1)
    min_needle: int = 0
    # Loops still held on needles at the end: ((bed, needle), (loop ids...)) pairs, sorted.
    held: tuple[tuple[tuple[Bed, int], tuple[int, ...]], ...] = ()
    unconsumed: tuple[int, ...] = ()  # loops never knitted through at the end (the live top edge)
    source: str = ""
    format: str = ""                 # "alphabet" or "knitout"
    gauge: float = 0.0               # needles per inch, 0 if unknown
    header: dict = field(default_factory=dict, compare=False, hash=False)
    warnings: tuple = field(default=(), compare=False, hash=False)   # errors.PatternWarning, file:line:column
    profile: str = field(default="", compare=False, hash=False)     # machine profile the program was checked on
    stats: dict = field(default_factory=dict, compare=False, hash=False)  # work counts (machine.Machine.stats)

    def pull_through_pairs(self) -> list[tuple[int, int]]:
        """(child, parent): child loop was pulled through parent loop."""
        return [(l.id, p) for l in self.loops for p in l.through]
