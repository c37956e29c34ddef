"""Spline bases for Dynamic Material Splines.

A yarn with n control points q_0..q_{n-1} has n-3 segments; segment j is
    p_j(u) = sum_{k=0..3} b_k(u) q_{j+k},   u in [0, 1].
Every basis here has this 4-point local support, so a basis is fully described by its
blending polynomials; everything else (mass matrix, energies, geometry) works for any of them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SplineBasis:
    """Cubic 4-point basis given by its coefficient matrix C (4x4): b_k(u) = sum_p C[k, p] u^p."""

    name: str
    coeffs: np.ndarray  # (4 blending functions, 4 powers u^0..u^3)

    def weights(self, u, derivative: int = 0) -> np.ndarray:
        """Blending weights at parameters u (shape (...,)) -> (..., 4). derivative in {0,1,2}."""
        u = np.asarray(u, dtype=float)
        powers = np.stack([np.ones_like(u), u, u * u, u * u * u], axis=-1)
        if derivative == 0:
            return powers @ self.coeffs.T
        if derivative == 1:
            dp = np.stack([np.zeros_like(u), np.ones_like(u), 2 * u, 3 * u * u], axis=-1)
            return dp @ self.coeffs.T
        if derivative == 2:
            ddp = np.stack([np.zeros_like(u), np.zeros_like(u), 2 * np.ones_like(u), 6 * u], axis=-1)
            return ddp @ self.coeffs.T
        raise ValueError(f"derivative must be 0, 1 or 2, got {derivative}")

    def evaluate(self, points: np.ndarray, segment, u, derivative: int = 0) -> np.ndarray:
        """Position (or derivative) on one yarn: points (n,3), segment (...,) int, u (...,) -> (...,3)."""
        segment = np.asarray(segment, dtype=int)
        w = self.weights(u, derivative)                      # (..., 4)
        idx = segment[..., None] + np.arange(4)              # (..., 4)
        return np.einsum("...k,...kd->...d", w, points[idx])

    def sample(self, points: np.ndarray, per_segment: int = 8) -> np.ndarray:
        """Dense polyline through a whole yarn: ((n-3)*per_segment + 1, 3)."""
        nseg = len(points) - 3
        if nseg < 1:
            raise ValueError(f"a yarn needs at least 4 control points, got {len(points)}")
        u = np.linspace(0.0, 1.0, per_segment, endpoint=False)
        seg = np.repeat(np.arange(nseg), per_segment)
        uu = np.tile(u, nseg)
        body = self.evaluate(points, seg, uu)
        end = self.evaluate(points, np.array([nseg - 1]), np.array([1.0]))
        return np.vstack([body, end])


def catmull_rom(tension: float = 0.5) -> SplineBasis:
    """Cardinal (Catmull-Rom with tension tau) basis; tau = 0.5 is classic Catmull-Rom.

    b0 = -t u^3 + 2t u^2 - t u,  b1 = (2-t) u^3 + (t-3) u^2 + 1,
    b2 = (t-2) u^3 + (3-2t) u^2 + t u,  b3 = t u^3 - t u^2.  Interpolates q_{j+1} at u=0, q_{j+2} at u=1.
    """
    t = float(tension)
    if not (0.0 < t <= 2.0) or not np.isfinite(t):
        raise ValueError(f"Catmull-Rom tension must be in (0, 2], got {tension}")
    c = np.array([
        [0.0, -t, 2 * t, -t],
        [1.0, 0.0, t - 3, 2 - t],
        [0.0, t, 3 - 2 * t, t - 2],
        [0.0, 0.0, -t, t],
    ])
    return SplineBasis(f"catmull_rom(tau={t:g})", c)


def uniform_bspline() -> SplineBasis:
    """Uniform cubic B-spline (C2, approximating)."""
    c = np.array([
        [1.0, -3.0, 3.0, -1.0],
        [4.0, 0.0, -6.0, 3.0],
        [1.0, 3.0, 3.0, -3.0],
        [0.0, 0.0, 0.0, 1.0],
    ]) / 6.0
    return SplineBasis("uniform_bspline", c)
