"""Topology <-> flat arrays named exactly like the fields of knit_interfaces/msg/Topology.msg.

``to_fields`` fills everything except ``header``, ``generation`` and ``pattern_text`` (the node's
job), so the node is a plain ``setattr`` loop. Arrays have the message's element types.

The message has no "held" list nor transfer racking: ``from_fields`` rebuilds
- transfer racking from the needles (front needle - back needle: a transfer is only possible
  when they face each other), exact;
- held stacks as the unconsumed loops grouped by where they sit at the end (final bed/needle).
  Exact unless the program dropped loops (knitout ``drop``) or split, whose loops are not
  distinguishable in the message.
"""
from __future__ import annotations

import numpy as np

from .model import Bed, Loop, LoopKind, Row, Topology, Transfer

SCALARS = ("source", "format", "gauge", "min_needle", "needle_count")
ARRAYS = {
    "loop_row": np.int32, "loop_needle": np.int32, "loop_bed": np.uint8, "loop_kind": np.uint8,
    "loop_yarn": np.int32, "loop_yarn_order": np.int32, "loop_direction": np.int8,
    "loop_final_needle": np.int32, "loop_final_bed": np.uint8,
    "through_child": np.uint32, "through_parent": np.uint32,
    "row_racking": np.float64, "row_direction": np.int8, "row_yarn": np.int32, "row_source_line": np.uint32,
    "transfer_row": np.uint32, "transfer_from_bed": np.uint8, "transfer_from_needle": np.int32,
    "transfer_to_bed": np.uint8, "transfer_to_needle": np.int32, "transfer_loop_count": np.uint32,
    "transfer_loops": np.uint32, "unconsumed": np.uint32,
}
FIELDS = SCALARS + tuple(ARRAYS)


def to_fields(topo: Topology) -> dict:
    L = topo.loops
    cols = np.array([(l.row, l.needle, l.bed, l.kind, l.yarn, l.yarn_order, l.direction, l.final_needle,
                      l.final_bed) for l in L], dtype=np.int64).reshape(len(L), 9)
    pairs = np.array(topo.pull_through_pairs(), dtype=np.int64).reshape(-1, 2)
    rows = topo.rows
    xf = topo.transfers
    f = {
        "source": str(topo.source), "format": str(topo.format), "gauge": float(topo.gauge),
        "min_needle": int(topo.min_needle), "needle_count": int(topo.needle_count),
    }
    for k, name in enumerate(("loop_row", "loop_needle", "loop_bed", "loop_kind", "loop_yarn", "loop_yarn_order",
                              "loop_direction", "loop_final_needle", "loop_final_bed")):
        f[name] = cols[:, k].astype(ARRAYS[name])
    f["through_child"] = pairs[:, 0].astype(np.uint32)
    f["through_parent"] = pairs[:, 1].astype(np.uint32)
    f["row_racking"] = np.array([r.racking for r in rows], dtype=np.float64)
    f["row_direction"] = np.array([r.direction for r in rows], dtype=np.int8)
    f["row_yarn"] = np.array([r.yarn for r in rows], dtype=np.int32)
    f["row_source_line"] = np.array([r.source_line for r in rows], dtype=np.uint32)
    f["transfer_row"] = np.array([x.row for x in xf], dtype=np.uint32)
    f["transfer_from_bed"] = np.array([x.from_bed for x in xf], dtype=np.uint8)
    f["transfer_from_needle"] = np.array([x.from_needle for x in xf], dtype=np.int32)
    f["transfer_to_bed"] = np.array([x.to_bed for x in xf], dtype=np.uint8)
    f["transfer_to_needle"] = np.array([x.to_needle for x in xf], dtype=np.int32)
    f["transfer_loop_count"] = np.array([len(x.loops) for x in xf], dtype=np.uint32)
    f["transfer_loops"] = np.array([i for x in xf for i in x.loops], dtype=np.uint32)
    f["unconsumed"] = np.array(topo.unconsumed, dtype=np.uint32)
    return f


def from_fields(d) -> Topology:
    """Rebuild a Topology from a dict (or any object with the message's attributes)."""
    get = d.__getitem__ if isinstance(d, dict) else (lambda k: getattr(d, k))
    a = {k: np.asarray(get(k)).astype(np.int64) if k != "row_racking" else np.asarray(get(k), dtype=np.float64)
         for k in ARRAYS}
    n = len(a["loop_row"])
    for k in ("loop_needle", "loop_bed", "loop_kind", "loop_yarn", "loop_yarn_order", "loop_direction",
              "loop_final_needle", "loop_final_bed"):
        if len(a[k]) != n:
            raise ValueError(f"field {k} has {len(a[k])} entries, loop_row has {n}")
    if len(a["through_child"]) != len(a["through_parent"]):
        raise ValueError("through_child and through_parent differ in length")
    through: list[list[int]] = [[] for _ in range(n)]
    for c, p in zip(a["through_child"].tolist(), a["through_parent"].tolist()):
        if not (0 <= c < n and 0 <= p < n):
            raise ValueError(f"pull-through pair ({c}, {p}) names a loop outside 0..{n - 1}")
        through[c].append(p)
    lr = a["loop_row"].tolist()
    beds, kinds = (Bed.FRONT, Bed.BACK), {int(k): k for k in LoopKind}
    try:
        loops = tuple(
            Loop(i, r, n, beds[b], kinds[k], y, o, dr, tuple(th), fn, beds[fb])
            for i, (r, n, b, k, y, o, dr, th, fn, fb) in enumerate(zip(
                lr, a["loop_needle"].tolist(), a["loop_bed"].tolist(), a["loop_kind"].tolist(),
                a["loop_yarn"].tolist(), a["loop_yarn_order"].tolist(), a["loop_direction"].tolist(), through,
                a["loop_final_needle"].tolist(), a["loop_final_bed"].tolist())))
    except (IndexError, KeyError) as e:
        raise ValueError(f"bad bed or kind code in loop fields: {e}") from None
    nrows = len(a["row_direction"])
    row_loops: list[list[int]] = [[] for _ in range(nrows)]
    for i, r in enumerate(lr):  # loop ids are creation (= yarn) order within a row
        if not 0 <= r < nrows:
            raise ValueError(f"loop {i} is in row {r}, outside 0..{nrows - 1}")
        row_loops[r].append(i)
    rows = tuple(Row(r, int(a["row_direction"][r]), float(a["row_racking"][r]), int(a["row_yarn"][r]),
                     tuple(row_loops[r]), int(a["row_source_line"][r])) for r in range(nrows))
    counts = a["transfer_loop_count"].tolist()
    flat = a["transfer_loops"].tolist()
    if sum(counts) != len(flat):
        raise ValueError("transfer_loop_count does not add up to len(transfer_loops)")
    xfers, k = [], 0
    for t, c in enumerate(counts):
        fb, tb = int(a["transfer_from_bed"][t]), int(a["transfer_to_bed"][t])
        fn, tn = int(a["transfer_from_needle"][t]), int(a["transfer_to_needle"][t])
        front, back = (fn, tn) if fb == 0 else (tn, fn)
        xfers.append(Transfer(int(a["transfer_row"][t]), tuple(flat[k:k + c]), Bed(fb), fn, Bed(tb), tn,
                              float(front - back)))
        k += c
    unconsumed = tuple(a["unconsumed"].tolist())
    stacks: dict = {}
    for i in unconsumed:
        l = loops[i]
        stacks.setdefault((l.final_bed, l.final_needle), []).append(i)
    held = tuple((key, tuple(sorted(v))) for key, v in sorted(stacks.items()))
    return Topology(loops=loops, rows=rows, transfers=tuple(xfers), needle_count=int(get("needle_count")),
                    min_needle=int(get("min_needle")), held=held, unconsumed=unconsumed,
                    source=str(get("source")), format=str(get("format")), gauge=float(get("gauge")))
