"""Physical acceptability checks of a rest state (used by the tests and for diagnostics).

min_clearance: smallest centre-line distance (m) between different yarn parts (dense sampling).
interlock_crossings: for every pull-through, how the pulled-through loop crosses the held loop's
    spanning surface (see the function's docstring for the exact test).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from knit_spline import catmull_rom, grid, polyline


def sample_yarns(rest, per_segment: int = 12):
    """Dense samples of all yarns: (points (m,3), yarn id (m,), arc length along its yarn (m,),
    segment (m,), u (m,))."""
    pts, yid, arc, seg, uu = [], [], [], [], []
    for i, q in enumerate(rest.yarns):
        basis = catmull_rom(float(rest.tension[i]))
        s, u = grid(0, len(q) - 3, per_segment)
        p = basis.evaluate(q, s, u)
        a = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        pts.append(p); yid.append(np.full(len(p), i)); arc.append(a); seg.append(s); uu.append(u)
    return (np.concatenate(pts), np.concatenate(yid), np.concatenate(arc), np.concatenate(seg),
            np.concatenate(uu))


@dataclass(frozen=True)
class Clearance:
    distance: float        # m, smallest distance between different yarn parts (inf if none within reach)
    yarn_a: int
    segment_a: int
    yarn_b: int
    segment_b: int
    ratio: float           # distance / yarn radius


def min_clearance(rest, per_segment: int = 12, exclude_arc: float | None = None, reach: float | None = None):
    """Smallest distance between centre-line samples of *different yarn parts*.

    Two samples are parts of the same yarn part when they lie on the same yarn less than
    ``exclude_arc`` apart along it (default pi * radius * 1.5: a yarn bending with the tightest
    physical radius, its own radius, comes back to 2 radii after pi radii of arc).  Only pairs closer
    than ``reach`` (default 4 radii) are examined.
    """
    r = float(np.max(rest.radius))
    ex = 1.5 * np.pi * r if exclude_arc is None else exclude_arc
    reach = 4.0 * r if reach is None else reach
    p, yid, arc, seg, _ = sample_yarns(rest, per_segment)
    tree = cKDTree(p)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return Clearance(float("inf"), -1, -1, -1, -1, float("inf"))
    i, j = pairs[:, 0], pairs[:, 1]
    same = (yid[i] == yid[j]) & (np.abs(arc[i] - arc[j]) < ex)
    i, j = i[~same], j[~same]
    if len(i) == 0:
        return Clearance(float("inf"), -1, -1, -1, -1, float("inf"))
    d = np.linalg.norm(p[i] - p[j], axis=1)
    k = int(np.argmin(d))
    return Clearance(float(d[k]), int(yid[i[k]]), int(seg[i[k]]), int(yid[j[k]]), int(seg[j[k]]), float(d[k] / r))


def _loop_samples(rest, loop: int, seg_lo: int, seg_hi: int, per: int):
    y = int(rest.stitch_yarn[loop])
    q = rest.yarns[y]
    b = int(rest.stitch_segment_begin[loop])
    return polyline(catmull_rom(float(rest.tension[y])), q, per, b + seg_lo, b + seg_hi)


def _seg_tri(P0, P1, A, B, C, eps=1e-15):
    """Segment P0->P1 (n,3) against triangles (m,3 each): hit (n,m) bool, and sign of
    (P1-P0) . ((B-A) x (C-A)) (n,m)."""
    d = (P1 - P0)[:, None, :]
    e1 = (B - A)[None]; e2 = (C - A)[None]
    h = np.cross(d, e2)
    a = np.einsum("nmk,nmk->nm", np.broadcast_to(e1, h.shape), h)
    ok = np.abs(a) > eps
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    s = P0[:, None, :] - A[None]
    u = f * np.einsum("nmk,nmk->nm", s, h)
    qv = np.cross(s, np.broadcast_to(e1, s.shape))
    v = f * np.einsum("nmk,nmk->nm", np.broadcast_to(d, qv.shape), qv)
    t = f * np.einsum("nmk,nmk->nm", np.broadcast_to(e2, qv.shape), qv)
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t < 1)
    n = np.cross(e1, e2)
    sign = np.sign(np.einsum("nmk,nmk->nm", np.broadcast_to(d, (d.shape[0], n.shape[1], 3)),
                             np.broadcast_to(n, (d.shape[0], n.shape[1], 3))))
    return hit, sign


def interlock_crossings(rest, topology, per: int = 16):
    """For every pull-through k (child c pulled through held loop p) -> (k, 2) int array.

    The held loop's spanning surface: p's centre line from knot 1 to knot 9 (its 8 segments), closed
    by the straight chord between its feet, triangulated as a fan from the centroid.  Column 0 is the
    signed number of times the first half of c (knot 1 -> 5: foot, leg, head) crosses it, column 1
    that of the second half (knot 5 -> 9).  Signs are taken against the surface normal oriented
    towards the technical face (+z) and multiplied by the child's bed sign (+1 front, -1 back), so a
    correct pull-through gives exactly (+1, -1): the leg enters from behind the held loop and leaves
    in front of it on the child's face side, the other leg returns.  A wrong elevation (the child's
    legs behind the held head, or in front of the held legs) gives 0 or 2 crossings or flipped signs.
    """
    pairs = topology.pull_through_pairs()
    out = np.zeros((len(pairs), 2), dtype=int)
    for k, (ch, pa) in enumerate(pairs):
        ring = _loop_samples(rest, pa, 0, 8, per)                   # knot1 .. knot9
        chord = np.linspace(ring[-1], ring[0], per + 1)[1:]          # back to knot 1 (closes the loop)
        ring = np.vstack([ring, chord])
        cen = ring.mean(axis=0)
        A = np.broadcast_to(cen, (len(ring) - 1, 3)); B = ring[:-1]; C = ring[1:]
        # orient the fan normal towards +z (on average)
        nz = np.cross(B - A, C - A)[:, 2].sum()
        flip = 1.0 if nz >= 0 else -1.0
        bed = topology.loops[ch].bed
        s_child = 1 if int(bed) == 0 else -1
        for half, (lo, hi) in enumerate(((0, 4), (4, 8))):
            cs = _loop_samples(rest, ch, lo, hi, per)
            hit, sign = _seg_tri(cs[:-1], cs[1:], A, B, C)
            out[k, half] = int((sign[hit] * flip).sum()) * s_child
    return out
