"""Rest-state work budgets: what a build will produce, counted from the topology before any geometry is built.

``estimate(topology, params)`` is exact for control points, yarns and bindings (the layout's counts are fixed by
the rows: 8 points per stitch plus a few per row or yarn) and costs O(rows + loops) of plain counting. A build
whose counts exceed a budget is refused with ``RestStateLimitError`` naming the budget and how to raise it, in
well under a second, instead of running for minutes. Defaults: ``REST_LIMITS`` (README "Limits").
"""
from __future__ import annotations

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
    rows = [r for r in topology.rows if len(r.loops) > 0]
    if params.yarn_mode == "per_row":
        points = sum(8 * len(r.loops) + 3 for r in rows)
        yarns = len(rows)
    else:
        per_yarn: dict[int, list[int]] = {}
        for r in rows:
            c = per_yarn.setdefault(r.yarn, [0, 0])
            c[0] += 8 * len(r.loops) + 1
            c[1] += 1
        points = sum(2 + s + TURN_POINTS * (n - 1) for s, n in per_yarn.values())
        yarns = len(per_yarn)
    pulls = 0
    special = bool(topology.transfers)
    for l in topology.loops:
        k = len(l.through)
        pulls += k
        if k > 1 or int(l.kind) == 1:
            special = True
    per_pull = 4 if params.constraint_mode == "symmetric" else 2
    segments = points - 3 * yarns
    relax = params.relax_iterations > 0 and special
    return {
        "loops": len(topology.loops), "rows": len(rows), "yarns": yarns, "control_points": points,
        "pull_throughs": pulls, "constraints": per_pull * pulls, "springs": 4 * pulls,
        "binding_entries": 9 * per_pull * pulls + 8 * 4 * pulls,
        "relaxed": relax, "relax_samples": SAMPLES_PER_SEGMENT * segments if relax else 0,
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
