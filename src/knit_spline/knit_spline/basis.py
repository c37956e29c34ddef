"""Cubic 4-point spline bases: blending weights, their u-derivatives, and points on a curve.

A yarn with n control points q_0..q_{n-1} has n-3 segments; segment j is
    p_j(u) = sum_{k=0..3} b_k(u) q_{j+k},   u in [0, 1].
Every basis here has this 4-point local support, so a basis is fully described by its blending polynomials;
everything else (mass matrix, energies, geometry, drawing) works for any of them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Cardinal (Catmull-Rom) blending coefficients are linear in the tension t: C(t) = CARDINAL_CONST + t * CARDINAL_TENSION
# (rows: blending functions b0..b3, columns: powers u^0..u^3).
CARDINAL_CONST = np.array([[0, 0, 0, 0], [1, 0, -3, 2], [0, 0, 3, -2], [0, 0, 0, 0]], dtype=float)
CARDINAL_TENSION = np.array([[0, -1, 2, -1], [0, 0, 1, -1], [0, 1, -2, 1], [0, 0, -1, 1]], dtype=float)
for _m in (CARDINAL_CONST, CARDINAL_TENSION):
    _m.setflags(write=False)


def powers(u, derivative: int = 0) -> np.ndarray:
    """The monomials u^0..u^3 (or their first/second u-derivative) at parameters u (...,) -> (..., 4)."""
    u = np.asarray(u, dtype=float)
    if derivative == 0:
        return np.stack([np.ones_like(u), u, u * u, u * u * u], axis=-1)
    if derivative == 1:
        return np.stack([np.zeros_like(u), np.ones_like(u), 2 * u, 3 * u * u], axis=-1)
    if derivative == 2:
        return np.stack([np.zeros_like(u), np.zeros_like(u), 2 * np.ones_like(u), 6 * u], axis=-1)
    raise ValueError(f"derivative must be 0, 1 or 2, got {derivative}")


def combine(weights: np.ndarray, points: np.ndarray, start) -> np.ndarray:
    """sum_k weights[..., k] points[start + k]: weights (..., 4), start (...,) index of each segment's first
    control point in points (n, 3) -> (..., 3).  With several yarns stacked in one array, start is the
    yarn's offset plus the segment number."""
    idx = np.asarray(start, dtype=int)[..., None] + np.arange(4)      # (..., 4)
    return np.einsum("...k,...kd->...d", weights, points[idx])


@dataclass(frozen=True)
class SplineBasis:
    """Cubic 4-point basis given by its coefficient matrix C (4x4): b_k(u) = sum_p C[k, p] u^p."""

    name: str
    coeffs: np.ndarray  # (4 blending functions, 4 powers u^0..u^3)

    def weights(self, u, derivative: int = 0) -> np.ndarray:
        """Blending weights at parameters u (shape (...,)) -> (..., 4). derivative in {0,1,2}."""
        return powers(u, derivative) @ self.coeffs.T

    def evaluate(self, points: np.ndarray, segment, u, derivative: int = 0) -> np.ndarray:
        """Position (or derivative) on one yarn: points (n,3), segment (...,) int, u (...,) -> (...,3)."""
        return combine(self.weights(u, derivative), points, segment)

    def sample(self, points: np.ndarray, per_segment: int = 8) -> np.ndarray:
        """Dense polyline through a whole yarn: ((n-3)*per_segment + 1, 3)."""
        from .sampling import polyline
        return polyline(self, points, per_segment)


def catmull_rom(tension: float = 0.5) -> SplineBasis:
    """Cardinal (Catmull-Rom with tension tau) basis; tau = 0.5 is classic Catmull-Rom.

    b0 = -t u^3 + 2t u^2 - t u,  b1 = (2-t) u^3 + (t-3) u^2 + 1,
    b2 = (t-2) u^3 + (3-2t) u^2 + t u,  b3 = t u^3 - t u^2.  Interpolates q_{j+1} at u=0, q_{j+2} at u=1.
    """
    t = float(tension)
    if not (0.0 < t <= 2.0) or not np.isfinite(t):
        raise ValueError(f"Catmull-Rom tension must be in (0, 2], got {tension}")
    return SplineBasis(f"catmull_rom(tau={t:g})", CARDINAL_CONST + t * CARDINAL_TENSION)


def cardinal_weights(u, tension, derivative: int = 0) -> np.ndarray:
    """Catmull-Rom weights with a tension per parameter (one basis per yarn, many yarns at once):
    u and tension broadcast together (...,) -> (..., 4).  Tensions are not checked here."""
    pw = powers(u, derivative)
    return pw @ CARDINAL_CONST.T + np.asarray(tension, dtype=float)[..., None] * (pw @ CARDINAL_TENSION.T)


def uniform_bspline() -> SplineBasis:
    """Uniform cubic B-spline (C2, approximating)."""
    c = np.array([
        [1.0, -3.0, 3.0, -1.0],
        [4.0, 0.0, -6.0, 3.0],
        [1.0, 3.0, 3.0, -3.0],
        [0.0, 0.0, 0.0, 1.0],
    ]) / 6.0
    return SplineBasis("uniform_bspline", c)
