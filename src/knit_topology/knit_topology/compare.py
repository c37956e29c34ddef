"""Compare two topologies as fabrics (ignoring where they came from)."""
from __future__ import annotations

from dataclasses import replace

from .model import Topology


def fabric_key(t: Topology):
    """Everything that defines the fabric: loops, rows (without source lines), transfers, held,
    unconsumed and needle range. Within a run of transfers at one racking before one row (one
    transfer pass) the order is normalised: the alphabet writes them by column, knitout in any
    order, and the loops' final needles already pin down what happened."""
    rows = tuple(replace(r, source_line=0) for r in t.rows)
    xfers, run = [], []
    for x in t.transfers:
        if run and (run[-1].row, run[-1].racking) != (x.row, x.racking):
            xfers.extend(sorted(run, key=_xkey))
            run = []
        run.append(x)
    xfers.extend(sorted(run, key=_xkey))
    return (t.loops, rows, tuple(xfers), t.held, t.unconsumed, t.needle_count, t.min_needle)


def _xkey(x):
    return (x.from_bed, x.from_needle, x.to_bed, x.to_needle, x.loops)


def fabric_diff(a: Topology, b: Topology) -> str:
    """'' if the fabrics are the same, else a description of the first difference."""
    ka, kb = fabric_key(a), fabric_key(b)
    names = ("loops", "rows", "transfers", "held", "unconsumed", "needle_count", "min_needle")
    for name, x, y in zip(names, ka, kb):
        if x == y:
            continue
        if isinstance(x, tuple) and isinstance(y, tuple):
            if len(x) != len(y):
                return f"{name}: {len(x)} vs {len(y)} entries"
            for i, (u, v) in enumerate(zip(x, y)):
                if u != v:
                    return f"{name}[{i}]: {u} != {v}"
        return f"{name}: {x} != {y}"
    return ""


def same_fabric(a: Topology, b: Topology) -> bool:
    return fabric_key(a) == fabric_key(b)
