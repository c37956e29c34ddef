"""Where curves are sampled: parameter grids over segments, polylines, arc lengths, stacked yarns.

A polyline through segments [b, e) of a yarn takes per_segment parameters u in [0, 1) of each segment, then
u = 1 of the last one (the curve's end); a per-segment table takes per_segment + 1 parameters from 0 to 1 (both
ends, so neighbouring segments share a point).  Functions take any basis with weights/evaluate (basis.py).
"""
from __future__ import annotations

import numpy as np


def params(per_segment: int, end: bool = False) -> np.ndarray:
    """One segment's sample parameters: per_segment equal steps from 0 (u = 1 excluded), or with ``end`` the
    per_segment + 1 parameters from 0 to 1 (a per-segment table: neighbouring segments share a point)."""
    return np.linspace(0.0, 1.0, per_segment + 1) if end else np.linspace(0.0, 1.0, per_segment, endpoint=False)


def grid(seg_begin: int, seg_end: int, per_segment: int, end: bool = True):
    """(segment (m,), u (m,)) of a polyline through segments [seg_begin, seg_end); with ``end`` the last
    segment's u = 1 is appended, so m = (seg_end - seg_begin) * per_segment (+ 1)."""
    seg = np.repeat(np.arange(seg_begin, seg_end), per_segment)
    u = np.tile(params(per_segment), seg_end - seg_begin)
    if end:
        seg = np.append(seg, seg_end - 1)
        u = np.append(u, 1.0)
    return seg, u


def midpoints(per_segment: int) -> np.ndarray:
    """The centres of per_segment equal parameter intervals of [0, 1]: (k + 0.5) / per_segment."""
    return (np.arange(per_segment) + 0.5) / per_segment


def polyline(basis, points: np.ndarray, per_segment: int = 8, seg_begin: int = 0, seg_end: int | None = None):
    """Dense polyline through segments [seg_begin, seg_end) of one yarn (default: all of it):
    ((seg_end - seg_begin) * per_segment + 1, 3), ending on the curve's point at the last segment's u = 1."""
    nseg = len(points) - 3
    if nseg < 1:
        raise ValueError(f"a yarn needs at least 4 control points, got {len(points)}")
    seg_end = nseg if seg_end is None else seg_end
    if not 0 <= seg_begin < seg_end <= nseg:
        raise ValueError(f"segments [{seg_begin}, {seg_end}) are not a non-empty range of the yarn's {nseg}")
    seg, u = grid(seg_begin, seg_end, per_segment, end=False)
    body = basis.evaluate(points, seg, u)
    last = basis.evaluate(points, np.array([seg_end - 1]), np.array([1.0]))
    return np.vstack([body, last])


def polyline_length(basis, points: np.ndarray, seg_begin: int, seg_end: int, per_segment: int = 64) -> float:
    """Arc length (m) of segments [seg_begin, seg_end) of one yarn, by dense polyline sampling."""
    nseg = seg_end - seg_begin
    u = params(per_segment, end=True)
    seg = np.repeat(np.arange(seg_begin, seg_end), per_segment + 1)
    xyz = basis.evaluate(points, seg, np.tile(u, nseg)).reshape(nseg, per_segment + 1, 3)
    return float(np.linalg.norm(np.diff(xyz, axis=1), axis=-1).sum())


def stacked_segments(sizes):
    """Segments of yarns stacked in one point array (yarn i has sizes[i] >= 4 control points, in order):
    (start (S,) index of each segment's first control point, yarn (S,) its yarn), S = sum(sizes - 3)."""
    sizes = np.asarray(sizes, dtype=np.int64)
    nseg = sizes - 3
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    first = np.concatenate([[0], np.cumsum(nseg)[:-1]])
    yarn = np.repeat(np.arange(len(sizes)), nseg)
    start = offsets[:-1][yarn] + np.arange(len(yarn)) - first[yarn]
    return start, yarn


def segment_weights(bases, seg_basis, u, derivative: int = 0) -> np.ndarray:
    """Weights at the same parameters u (m,) on every segment, each segment with its own basis:
    bases (B,), seg_basis (S,) index into bases -> (S, m, 4)."""
    return np.stack([b.weights(u, derivative) for b in bases])[np.asarray(seg_basis, dtype=int)]
