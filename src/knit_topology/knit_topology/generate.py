"""Knitout programs generated here (for tests, benchmarks and `knit check` demos): no third-party programs.

``jersey_program(needles, rows)`` writes the way real V-bed programs do: an alternating tuck cast-on with
the yarn inserting hook, ``releasehook``, plain rows in alternating directions, stitch settings, and a
final pass of transfers that includes empty needles (a no-op on a machine).
"""
from __future__ import annotations


def jersey_program(needles: int, rows: int, *, carrier: str = "3", machine: str = "SWG091N2",
                   empty_xfers: bool = True) -> str:
    out = [";!knitout-2", f";;Machine: {machine}", ";;Gauge: 15", ";;Carriers: 1 2 3 4 5 6 7 8 9 10",
           ";;Position: Center", f"inhook {carrier}", "x-stitch-number 61", "stitch 5 5"]
    hi = needles - 1
    out += [f"tuck - f{n} {carrier}" for n in range(hi, -1, -2)]
    out += [f"tuck + f{n} {carrier}" for n in range(hi % 2 == 0, needles, 2)]
    out.append(f"releasehook {carrier}")
    for r in range(rows):
        rng = range(hi, -1, -1) if r % 2 == 0 else range(needles)
        d = "-" if r % 2 == 0 else "+"
        out += [f"knit {d} f{n} {carrier}" for n in rng]
    if empty_xfers:  # move every other loop to the back, then all back needles to the front (half are empty)
        out += [f"xfer f{n} b{n}" for n in range(0, needles, 2)]
        out += [f"xfer b{n} f{n}" for n in range(needles)]
    out.append(f"outhook {carrier}")
    return "\n".join(out) + "\n"
