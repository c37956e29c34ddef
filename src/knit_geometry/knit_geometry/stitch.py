"""Stitch layout: where each loop of a topology sits, and its 11 knots (control points).

Frame (SI, metres): x along the course (increasing needle number), y up the wales (row r's feet at
y = r * course_spacing), z out of the fabric towards the technical face (the front needle bed is the
plane z = +bed_spacing/2, the back bed z = -bed_spacing/2).

A loop (stitch) is 8 Catmull-Rom segments through knots 1..9 (knots 0 and 10 are the neighbours'
shared points).  For a loop traversed left to right (knitted in direction +1):

    knot  x (pitch, from needle)  y                 elevation (x h, towards the loop's bed face)
    1     -0.50 (foot needle)     feet y0           -1   sinker, shared with the previous loop's knot 9
    2     -X2   (foot needle)     y0 + c/2           0   lower leg
    3     -X3   (head needle)     yc                +1   upper leg = top-left bonding point
    4     -X4   (head needle)     yc + c/2           0   side of the head
    5      0    (head needle)     yc + c            -1   top of the head
    6..9  mirror images of 4..1
y0 = row * c, yc = feet of the loop that is later pulled through this one (its consumer), so a held
(missed/tucked-over) loop is elongated up to where it is finally knitted; yc = y0 + c if never
consumed.  "foot needle" is where the loop was formed, "head needle" where it is knitted through
(after transfers/racking, ``Loop.final_needle/final_bed``), so a transferred loop leans.
Knots 1, 2, 8, 9 take the elevation sign of the bed the loop was formed on, knots 3..7 that of the
bed holding it at the end: face stitches (front) show legs on top and hide head and feet, reverse
stitches (back) the opposite.  With c the course spacing, this profile makes the consumer's lower
legs pass behind the held loop's upper legs and its upper legs in front of the held loop's head.
Several loops held by one consumer (old loop + tuck, decreases) are stacked: the i-th (knit loops
first, then tucks, i >= 1 for a tuck) has its upper part (knots 3..7) moved back by i*g,
g = 2.2 yarn radii, and the consumer's lower part (knots 1, 2, 8, 9) moves back by max(i)*g so its
feet still pass behind all their legs.  A tuck's lower legs (knots 2, 8) sit at -h/2, behind the
legs of the loop it is held with.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from knit_spline import catmull_rom, polyline_length

from .params import GeometryError, GeometryParams

# Knot table (k = 0..10) for direction +1.
X2, X3, X4 = 0.12, 0.25, 0.38
KNOT_DX = np.array([-1.0 + X2, -0.5, -X2, -X3, -X4, 0.0, X4, X3, X2, 0.5, 1.0 - X2])
# y: 0 -> y0, 1 -> y0 + c/2, 2 -> yc, 3 -> yc + c/2, 4 -> yc + c
_KNOT_YSEL = np.array([1, 0, 1, 2, 3, 4, 3, 2, 1, 0, 1])
KNOT_HIGH = np.array([False, False, False, True, True, True, True, True, False, False, False])
PROFILE_KNIT = np.array([0.0, -1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, -1.0, 0.0])
# share of a transferred loop's displacement (foot needle -> head needle) taken by each knot
LEAN = np.array([0, 0, 0, LEAN3 := 0.5, 1, 1, 1, LEAN3, 0, 0, 0], dtype=float)
# share of the cable-crossing offset taken by each knot (the crossing happens around knots 3 and 7)
CHILD_DZ_SHARE = np.array([0, 0, 0.5, 1, 0, 0, 0, 1, 0.5, 0, 0], dtype=float)
LEG_DZ_SHARE = np.array([0, 0, 0.5, 1, 1, 0, 1, 1, 0.5, 0, 0], dtype=float)
STACK_GAP = 2.2  # yarn radii between stacked loops (heads)
TUCK_LOWER_LEG = -0.5  # elevation (x h) of a tuck's lower legs (knots 2, 8)
LEG_STACK_GAP = 2.2  # yarn radii between the upper legs of stacked loops


@dataclass(frozen=True)
class LoopFrames:
    """Per-loop placement (arrays of length n_loops, loop id order). Units: m, except signs/indices."""

    direction: np.ndarray     # +1 / -1
    x_foot: np.ndarray        # m, needle where formed
    x_head: np.ndarray        # m, needle holding it when knitted through
    y0: np.ndarray            # m, feet
    yc: np.ndarray            # m, consumer's feet
    bed_low: np.ndarray       # 0 front / 1 back (formed)
    bed_high: np.ndarray      # 0 front / 1 back (final)
    tuck: np.ndarray          # bool
    level: np.ndarray         # stack level among the loops held by the same consumer
    stack: np.ndarray         # number of levels in that stack (1 = alone)
    feet_depth: np.ndarray    # extra depth (m) of the lower part (consumers of several loops)
    leg_dz: np.ndarray        # m, cable crossing offset of the legs (towards the face of bed_high)
    child_dz: np.ndarray      # m, offset of the upper legs of a consumer of a front-lying cable loop
    consumer: np.ndarray      # loop id of the consumer or -1


def _where(l) -> str:
    return f"loop {l.id} (row {l.row}, needle {l.needle})"


def loop_frames(topo, p: GeometryParams) -> LoopFrames:
    loops = topo.loops
    n = len(loops)
    if n == 0:
        raise GeometryError("topology has no loops", what="topology")
    rows = topo.rows
    c = p.course_spacing
    pitch = p.needle_pitch
    row_rack = np.array([float(r.racking) for r in rows]) if rows else np.zeros(0)
    for i, l in enumerate(loops):
        if l.id != i:
            raise GeometryError(f"loop ids must equal their index, found id {l.id} at index {i}",
                                what="topology.loops", where=_where(l))
        if not (0 <= l.row < len(rows)):
            raise GeometryError(f"row {l.row} is not a row of the topology ({len(rows)} rows)",
                                what="loop.row", where=_where(l))
        if l.direction not in (1, -1):
            raise GeometryError(f"direction must be +1 or -1, got {l.direction}", what="loop.direction",
                                where=_where(l))
        for q in l.through:
            if not (0 <= q < n) or q == l.id:
                raise GeometryError(f"pulled through unknown loop {q}", what="loop.through", where=_where(l))

    consumer = np.full(n, -1, dtype=int)
    for l in loops:
        for q in l.through:
            if consumer[q] < 0 or l.id < consumer[q]:
                consumer[q] = l.id
    rowi = np.array([l.row for l in loops])
    needle = np.array([l.needle for l in loops], dtype=float)
    fneedle = np.array([l.final_needle for l in loops], dtype=float)
    bed = np.array([int(l.bed) for l in loops])
    fbed = np.array([int(l.final_bed) for l in loops])
    direction = np.array([l.direction for l in loops])
    tuck = np.array([int(l.kind) == 1 for l in loops])
    rack_own = row_rack[rowi]
    has_c = consumer >= 0
    rack_head = np.where(has_c, row_rack[rowi[np.where(has_c, consumer, 0)]], rack_own)
    x_foot = (needle + np.where(bed == 1, rack_own, 0.0)) * pitch
    x_head = (fneedle + np.where(fbed == 1, rack_head, 0.0)) * pitch
    y0 = rowi * c
    yc = np.where(has_c, rowi[np.where(has_c, consumer, 0)] * c, y0 + c)
    if np.any(yc <= y0):
        bad = int(np.argmax(yc <= y0))
        raise GeometryError("loop is knitted through by a loop of the same or an earlier row",
                            what="loop.through", where=_where(loops[bad]))

    # Index of the last transfer that moved each loop (-1: never moved).
    last_xfer = np.full(n, -1, dtype=int)
    for k, t in enumerate(topo.transfers):
        for q in t.loops:
            if 0 <= q < n:
                last_xfer[q] = k
    # Stacking of the loops held by one consumer.
    level = np.zeros(n, dtype=int)
    stack = np.ones(n, dtype=int)
    feet_depth = np.zeros(n)
    g = STACK_GAP * p.yarn_radius
    for l in loops:
        held = [q for q in l.through if consumer[q] == l.id]
        if len(held) > 1 or any(tuck[q] for q in held):
            # knit loops before tucks; a loop transferred onto the needle later lies in front
            order = sorted(held, key=lambda q: (bool(tuck[q]), -last_xfer[q], l.through.index(q)))
            for i, q in enumerate(order):
                level[q] = max(i, 1) if tuck[q] else i
            top = int(max(level[q] for q in held))
            for q in held:
                stack[q] = top + 1
            feet_depth[l.id] = 0.5 * g * top

    # Cable crossings: loops of one row whose foot order and head order disagree.
    leg_dz = np.zeros(n)
    moved = np.nonzero(np.abs(x_head - x_foot) > 1e-9 * pitch)[0]
    if moved.size:
        sign = np.zeros(n)
        for r in np.unique(rowi[moved]):
            ids = np.nonzero(rowi == r)[0]
            xf, xh = x_foot[ids], x_head[ids]
            cross = ((xf[:, None] - xf[None, :]) * (xh[:, None] - xh[None, :])) < 0
            ia, ib = np.nonzero(np.triu(cross))
            for a, b in zip(ids[ia], ids[ib]):
                front, back = (a, b) if last_xfer[a] <= last_xfer[b] else (b, a)
                sign[front] += 1
                sign[back] -= 1
        leg_dz = (sign > 0) * STACK_GAP * p.yarn_radius  # the front-lying loop's legs come forward
    # the consumer of a front-lying loop brings its legs forward too, to stay in front of its head
    child_dz = np.zeros(n)
    for q in np.nonzero(leg_dz > 0)[0]:
        if consumer[q] >= 0:
            child_dz[consumer[q]] = max(child_dz[consumer[q]], leg_dz[q])

    return LoopFrames(direction, x_foot, x_head, y0, yc, bed, fbed, tuck, level, stack, feet_depth, leg_dz,
                      child_dz, consumer)


def loop_knots(f: LoopFrames, p: GeometryParams) -> np.ndarray:
    """Knots 0..10 of every loop, (n_loops, 11, 3) in m (knots 0 and 10 are virtual neighbours)."""
    c, pitch, h, r = p.course_spacing, p.needle_pitch, p.elevation, p.yarn_radius
    g = STACK_GAP * r
    d = f.direction[:, None].astype(float)
    high = KNOT_HIGH[None, :]
    lean = LEAN[None, :]
    x = f.x_foot[:, None] + lean * (f.x_head - f.x_foot)[:, None] + d * KNOT_DX[None, :] * pitch
    ycols = np.stack([f.y0, f.y0 + 0.5 * c, f.yc, f.yc + 0.5 * c, f.yc + c], axis=1)
    y = ycols[:, _KNOT_YSEL]
    s_low = np.where(f.bed_low == 0, 1.0, -1.0)[:, None]
    s_high = np.where(f.bed_high == 0, 1.0, -1.0)[:, None]
    half = 0.5 * p.bed_spacing
    s = np.where(high, s_high, s_low)
    plane = s * half
    prof = np.broadcast_to(PROFILE_KNIT * h, x.shape).copy()
    # loops held together by one consumer are stacked: legs (knots 3, 7) spread around +h, heads
    # (knots 4..6) pushed back by their level, the consumer's feet (knots 1, 9) pushed back too
    gl = LEG_STACK_GAP * r
    prof[:, [3, 7]] += (0.5 * gl * (f.stack[:, None] - 1) - gl * f.level[:, None]) * (f.stack[:, None] > 1)
    prof[:, [4, 5, 6]] -= g * f.level[:, None]
    # tucks are not pulled through anything: their lower legs stay behind the held loop's legs
    prof[np.ix_(f.tuck, [2, 8])] = TUCK_LOWER_LEG * h
    prof[:, [1, 9]] -= f.feet_depth[:, None]
    # cable crossings
    prof += f.leg_dz[:, None] * LEG_DZ_SHARE[None, :]
    prof += f.child_dz[:, None] * CHILD_DZ_SHARE[None, :]
    z = plane + s * prof
    return np.stack([x, y, z], axis=-1)


def plain_stitch_length(p: GeometryParams, samples_per_segment: int = 64) -> float:
    """Yarn length (m) absorbed by one interior stitch of a plain jersey with parameters ``p``."""
    f = LoopFrames(direction=np.array([1]), x_foot=np.zeros(1), x_head=np.zeros(1), y0=np.zeros(1),
                   yc=np.array([p.course_spacing]), bed_low=np.zeros(1, int), bed_high=np.zeros(1, int),
                   tuck=np.zeros(1, bool), level=np.zeros(1, int), stack=np.ones(1, int), feet_depth=np.zeros(1),
                   leg_dz=np.zeros(1), child_dz=np.zeros(1), consumer=np.array([-1]))
    pts = loop_knots(f, p)[0]
    return float(polyline_length(catmull_rom(p.tension), pts, 0, 8, samples_per_segment))

