"""Rest-state work budgets: what a build will produce, counted from the topology before any geometry is built.

``estimate(topology, params)`` is exact for control points, yarns and bindings (the layout's counts are fixed by
the rows: 8 points per stitch plus a few per row or yarn) and costs O(rows + loops) of plain counting. A build
whose counts exceed a budget is refused with ``RestStateLimitError`` naming the budget and how to raise it, in
well under a second, instead of running for minutes. Defaults: ``REST_LIMITS`` (README "Limits").
"""
from __future__ import annotations

import numpy as np

from .params import GeometryError

REST_LIMITS = {
    "max_control_points": 250_000,   # yarn control points (an 80 x 125 knitout program: 81,021)
    "max_constraints": 250_000,      # binding constraint rows (2 per pull-through; 4 when symmetric)
    "max_relax_samples": 2_000_000,  # spline samples the clearance relaxation examines in each pass
}
SAMPLES_PER_SEGMENT = 12             # relax.relax_clearance's per_segment
TURN_POINTS = 2                      # rest_state.TURN_POINTS


class RestStateLimitError(GeometryError):
    """A topology whose rest state is over a work budget; ``limit`` names the budget (parameter)."""

    code = "rest-state-limit"

    def __init__(self, message: str, *, limit: str, value: int, count: int):
        self.limit, self.value, self.count = limit, value, count
        super().__init__(message, what=limit)


def estimate(topology, params) -> dict:
    """Counts a build of ``topology`` with ``params`` (GeometryParams) will produce; no geometry is computed."""
    n_rows = len(topology.rows)
    loops = topology.loops
    row_loops = np.fromiter((len(r.loops) for r in topology.rows), np.int64, n_rows)
    row_yarn = np.fromiter((r.yarn for r in topology.rows), np.int64, n_rows)
    row_rack = np.fromiter((r.racking for r in topology.rows), float, n_rows)
    n_through = np.fromiter((len(l.through) for l in loops), np.int64, len(loops))
    a = np.array([(l.row, l.needle, int(l.bed), int(l.kind)) for l in loops], dtype=float).reshape(-1, 4)
    return _estimate(row_loops, row_yarn, row_rack, n_through, a[:, 0].astype(np.int64), a[:, 1], a[:, 2],
                     bool(np.any(a[:, 3] == 1)) or bool(topology.transfers), params)


def estimate_fields(f, params) -> dict:
    """The same counts from Topology message fields (knit_ros.msgconv.arrays), with numpy only: the rest-state
    node checks its budgets on these before rebuilding any Loop object."""
    get = f.__getitem__ if isinstance(f, dict) else (lambda k: getattr(f, k))
    loop_row = np.asarray(get("loop_row"), np.int64)
    n_rows = len(get("row_direction"))
    if loop_row.size and (loop_row.min() < 0 or loop_row.max() >= n_rows):
        raise GeometryError(f"loop_row names a row outside 0..{n_rows - 1}", what="topology.loop_row")
    needle = np.asarray(get("loop_needle"), float)
    bed = np.asarray(get("loop_bed"), float)
    if needle.shape != loop_row.shape or bed.shape != loop_row.shape:
        raise GeometryError("loop_needle / loop_bed differ in length from loop_row", what="topology.loop_row")
    row_loops = np.bincount(loop_row, minlength=n_rows)
    child = np.asarray(get("through_child"), np.int64)
    n_through = np.bincount(child, minlength=len(loop_row)) if child.size else np.zeros(len(loop_row), np.int64)
    special = bool(len(get("transfer_row"))) or bool(np.any(np.asarray(get("loop_kind")) == 1))
    return _estimate(row_loops, np.asarray(get("row_yarn"), np.int64), np.asarray(get("row_racking"), float),
                     n_through, loop_row, needle, bed, special, params)


def _estimate(row_loops, row_yarn, row_rack, n_through, loop_row, loop_needle, loop_bed, special, params) -> dict:
    # relaxation runs when some loop is special (rest_state._special_loops): tucks, transfers and stacks (above),
    # floats over empty needles, yarns that skip rows, back-bed loops under a racking that changes (conservative)
    if not special and len(loop_row) > 1:
        pos = loop_needle + np.where(loop_bed == 1, row_rack[loop_row], 0.0) if len(row_rack) else loop_needle
        same_row = loop_row[1:] == loop_row[:-1]
        special = bool(np.any(same_row & (np.abs(np.diff(pos)) > 1.01)))
        special = special or (bool(np.any(loop_bed == 1)) and len(np.unique(row_rack)) > 1)
        if not special:
            last: dict[int, int] = {}
            for r in np.flatnonzero(row_loops > 0).tolist():
                y = int(row_yarn[r])
                if y in last and last[y] != r - 1:
                    special = True
                    break
                last[y] = r
    used = row_loops > 0
    if params.yarn_mode == "per_row":
        points = int(np.sum(8 * row_loops[used] + 3))
        yarns = int(used.sum())
    else:
        ys, inv = np.unique(row_yarn[used], return_inverse=True)
        per = np.bincount(inv, weights=8 * row_loops[used] + 1, minlength=len(ys))
        nrow = np.bincount(inv, minlength=len(ys))
        points = int(np.sum(2 + per + TURN_POINTS * (nrow - 1)))
        yarns = len(ys)
    pulls = int(n_through.sum())
    special = special or bool(np.any(n_through > 1))
    per_pull = 4 if params.constraint_mode == "symmetric" else 2
    relax = params.relax_iterations > 0 and special
    return {
        "loops": int(len(n_through)), "rows": int(used.sum()), "yarns": yarns, "control_points": points,
        "pull_throughs": pulls, "constraints": per_pull * pulls, "springs": 4 * pulls,
        "binding_entries": 9 * per_pull * pulls + 8 * 4 * pulls,
        "relaxed": relax, "relax_samples": SAMPLES_PER_SEGMENT * (points - 3 * yarns) if relax else 0,
        "dofs": 3 * points,
    }


def check(est: dict, limits: dict | None = None, *, where: str = "") -> None:
    """Raise RestStateLimitError for the first count of ``est`` over its budget (``limits`` override REST_LIMITS;
    0 turns a budget off)."""
    lim = dict(REST_LIMITS)
    lim.update({k: v for k, v in (limits or {}).items() if v is not None})
    unknown = set(lim) - set(REST_LIMITS)
    if unknown:
        raise TypeError(f"unknown rest-state limit(s) {sorted(unknown)}; expected some of {sorted(REST_LIMITS)}")
    for name, key, what in (("max_control_points", "control_points", "control points"),
                            ("max_constraints", "constraints", "binding constraint rows"),
                            ("max_relax_samples", "relax_samples", "clearance-relaxation samples per pass")):
        value = int(lim[name])
        if value > 0 and est[key] > value:
            at = f"{where}: " if where else ""
            raise RestStateLimitError(
                f"{at}the rest state would have {est[key]:,} {what} ({est['loops']:,} loops), over the limit "
                f"{name}={value:,} (raise it with the {name}= argument of build_rest_state or the rest_state "
                f"node's ROS parameter {name}, e.g. -p {name}:={max(2 * est[key], value)})",
                limit=name, value=value, count=int(est[key]))


def declare(node) -> None:
    """Declare each budget as an integer ROS parameter of ``node`` (duck-typed: no rclpy here)."""
    for name, value in REST_LIMITS.items():
        if not node.has_parameter(name):
            node.declare_parameter(name, int(value))


def read(node) -> dict:
    return {name: int(node.get_parameter(name).value) for name in REST_LIMITS}
