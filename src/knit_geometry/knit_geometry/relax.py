"""Clearance relaxation: push apart yarn parts that the stitch layout left closer than the target.

The layout (stitch.py) is exact for plain tyings (>= 2.2 yarn radii everywhere), but stacked held
loops, floats and steep cable legs come closer.  This pass moves control points, never across
another yarn: each too-close pair of centre-line samples is pushed apart along its own separation
vector, the push being spread over the control points of both samples by least squares
(delta q_k = w_k * delta / sum w^2, w the spline basis weights).  Iterates until every pair of
different yarn parts is at least ``target`` apart or ``iterations`` are spent.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from knit_spline import catmull_rom, params, stacked_segments


def _samples(yarns, tension, per):
    start, yarn = stacked_segments([len(q) for q in yarns])
    # every segment is sampled at the same u: the basis weights of one segment, repeated
    W = np.tile(catmull_rom(tension).weights(params(per)), (len(start), 1))
    I = np.repeat(start, per)[:, None] + np.arange(4)                   # (m, 4) global control points
    return W, I, np.repeat(yarn, per)


def relax_clearance(yarns, tension: float, radius: float, target_ratio: float = 2.05,
                    iterations: int = 60, per_segment: int = 12, exclude_ratio: float = 1.5 * np.pi,
                    focus: np.ndarray | None = None):
    """Return (new yarns, iterations used, smallest examined distance in radii before the last pass).

    The first pass examines every sample; later passes only the region where points can move: samples
    that share a control point with a too-close pair, and every sample within target + 3 radii of those
    (a point moves less than 1.5 radii in all). When a pair brings in a control point outside that
    region, the region is grown from a full pass again. So a fabric with a few special loops (a tuck
    cast-on, one decrease) costs one full pass plus passes over its neighbourhood. ``focus`` (bool per
    control point: the points of the special loops, where the layout is not the plain one) skips even
    the full first pass: the region starts as those points' samples and their neighbourhood.
    """
    sizes = np.array([len(y) for y in yarns])
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    q = np.concatenate(yarns, axis=0).copy()
    W, I, yid = _samples(yarns, tension, per_segment)
    target = target_ratio * radius
    ex = exclude_ratio * radius
    used = 0
    worst = np.inf
    region = None          # sample indices examined (None = all)
    movable = None         # control points that may move (bool), when region is set
    arc = None
    reach = target + 3.0 * radius
    if focus is not None and focus.any():
        p_full = np.einsum("mj,mjd->md", W, q[I])
        step = np.linalg.norm(np.diff(p_full, axis=0), axis=1)
        step[yid[1:] != yid[:-1]] = 0.0
        arc = np.concatenate([[0.0], np.cumsum(step)])
        movable = np.asarray(focus, bool).copy()
        near = np.flatnonzero(movable[I].any(axis=1))
        dist, _ = cKDTree(p_full[near]).query(p_full, distance_upper_bound=reach)
        region, tree_full = np.flatnonzero(np.isfinite(dist)), None
    for it in range(iterations):
        idx = slice(None) if region is None else region
        p = np.einsum("mj,mjd->md", W[idx], q[I[idx]])
        if region is None:
            # arc length along each yarn (for the same-part exclusion)
            step = np.linalg.norm(np.diff(p, axis=0), axis=1)
            step[yid[1:] != yid[:-1]] = 0.0
            arc = np.concatenate([[0.0], np.cumsum(step)])
            sid = np.arange(len(W))
        else:
            sid = region
            # keep the arc lengths current where points moved (the exclusion of a yarn's own neighbours)
            p_full[region] = p
            k = np.union1d(region, region - 1)
            k = k[(k >= 0) & (k < len(step))]
            d = np.linalg.norm(p_full[k + 1] - p_full[k], axis=1)
            d[yid[k + 1] != yid[k]] = 0.0
            step[k] = d
            arc = np.concatenate([[0.0], np.cumsum(step)])
        pairs = cKDTree(p).query_pairs(target, output_type="ndarray")
        if len(pairs):
            a, b = sid[pairs[:, 0]], sid[pairs[:, 1]]
            keep = ~((yid[a] == yid[b]) & (np.abs(arc[a] - arc[b]) < ex))
            pa, pb = pairs[keep, 0], pairs[keep, 1]
            a, b = a[keep], b[keep]
        else:
            a = b = pa = pb = np.zeros(0, np.int64)
        if len(a) == 0:
            worst = np.inf
            break
        touched = np.unique(I[np.concatenate([a, b])].reshape(-1))
        if region is None:
            movable = np.zeros(len(q), bool)
            movable[touched] = True
            near = np.flatnonzero(movable[I].any(axis=1))          # samples that can move
            dist, _ = cKDTree(p[near]).query(p, distance_upper_bound=reach)
            region = np.flatnonzero(np.isfinite(dist))
            p_full, tree_full = p.copy(), None                       # positions outside the region stay put
            pos = p
        else:
            pos = None
            new = touched[~movable[touched]]
            if new.size:   # points not yet movable will move: add their samples' neighbourhood to the region
                movable[new] = True
                grow = np.zeros(len(W), bool)
                grow[np.flatnonzero(np.isin(I, new).any(axis=1))] = True
                grow[region] = False
                if tree_full is None:
                    tree_full = cKDTree(p_full, copy_data=True)
                extra = tree_full.query_ball_point(p_full[np.flatnonzero(grow)], reach)
                add = np.unique(np.concatenate([np.asarray(e, np.int64) for e in extra] + [np.flatnonzero(grow)]))
                region = np.union1d(region, add)
        d = (p[pa] - p[pb]) if pos is None else (pos[a] - pos[b])
        dist = np.linalg.norm(d, axis=1)
        worst = float(dist.min() / radius)
        n = d / np.maximum(dist, 1e-15)[:, None]
        push = 0.5 * (target * 1.02 - dist)[:, None] * n                   # each side moves half
        dq = np.zeros_like(q)
        cnt = np.zeros(len(q))
        for side, sgn in ((a, 1.0), (b, -1.0)):
            w = W[side]
            coef = w / (w * w).sum(axis=1, keepdims=True)                   # least-squares spread
            np.add.at(dq, I[side].reshape(-1), (coef[:, :, None] * (sgn * push)[:, None, :]).reshape(-1, 3))
            np.add.at(cnt, I[side].reshape(-1), np.abs(coef).reshape(-1))
        q += 0.7 * dq / np.maximum(cnt, 1.0)[:, None]
        used = it + 1
    return [q[offsets[i]:offsets[i + 1]] for i in range(len(yarns))], used, worst
