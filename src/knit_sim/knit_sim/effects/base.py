"""The effects' one small interface: the step context, the Effect and ConstraintEffect bases, and the validators
every effect runs on its parameters.

Every force effect contributes a scalar "Phi part" whose gradient is minus its generalized force:
- conservative effects: the potential energy E(q) (J);
- dissipative effects in an implicit step: a discrete dissipation potential Psi(q) such that
  h_e^2 grad Psi = h_e D(q) v(q) with v(q) = (q - alpha) / h_e, so the implicit step stays a minimization
  (line search on one merit function); in an explicit step they use the given velocities.
Forces F are (N, 3) arrays in N (generalized forces on control points). Hessians are 3N x 3N csr matrices in
interleaved DoF ordering (3*i + axis). All per-segment work is vectorized over (segment, Gauss point).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.sparse as sp

from ..errors import MaterialError, ModelError


@dataclass(frozen=True)
class StepContext:
    t: float
    implicit: bool = False
    v: Optional[np.ndarray] = None        # explicit velocities (N,3)
    alpha: Optional[np.ndarray] = None    # implicit: v(q) = (q - alpha) / h_e
    h_e: float = 1.0
    aux: Optional[dict] = None            # per-effect state at the start of the step (State.aux)

    @staticmethod
    def explicit(t, v, aux=None):
        return StepContext(float(t), False, v, None, 1.0, aux)

    @staticmethod
    def implicit_step(t, alpha, h_e, aux=None):
        return StepContext(float(t), True, None, alpha, float(h_e), aux)

    def velocity(self, q):
        return (q - self.alpha) / self.h_e if self.implicit else self.v


class Effect:
    name = ""
    dissipative = False

    def energy(self, q, t) -> float:
        """Stored potential energy (J); 0 for dissipative effects."""
        return 0.0

    def evaluate(self, q, ctx: StepContext, F: np.ndarray) -> float:
        """Add the generalized force into F (N, 3); return this effect's Phi part (J)."""
        return 0.0

    def hessian(self, q, ctx: StepContext, psd: bool = False):
        """Hessian of the Phi part (csr 3N x 3N) or None if it does not depend on q."""
        return None


class ConstraintEffect:
    """Linear holonomic constraints G q = c(t): G (m x N) csr, same weights for x, y, z; constant Jacobian."""

    name = ""
    G: sp.csr_matrix

    def target(self, t) -> np.ndarray:
        raise NotImplementedError


def check_array(name, a, dtype, ndim, owner):
    try:
        arr = np.asarray(a, dtype=dtype)
    except (TypeError, ValueError):
        raise ModelError(f"{owner}: {name} is not a numeric array") from None
    if arr.ndim != ndim:
        raise ModelError(f"{owner}: {name} must have {ndim} dimension(s), got shape {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise ModelError(f"{owner}: {name}[{int(np.argmax(~np.isfinite(arr)))}] is not finite")
    return arr


def check_points(model, idx, owner, name="points"):
    idx = check_array(name, idx, np.int64, 1, owner)
    if idx.size and (idx.min() < 0 or idx.max() >= model.n_points):
        raise ModelError(f"{owner}: {name} out of range [0, {model.n_points}): {idx.min()}..{idx.max()}")
    return idx


def nonneg(owner, name, v):
    v = float(v)
    if not np.isfinite(v) or v < 0:
        raise MaterialError(f"{owner}: {name} must be finite and >= 0, got {v}")
    return v


def rows_from_offsets(owner, offsets, index, weight, model, what):
    off = check_array(f"{what}offsets", offsets, np.int64, 1, owner)
    idx = check_points(model, index, owner, f"{what}point_index")
    w = check_array(f"{what}weight", weight, float, 1, owner)
    if off.size < 1 or off[0] != 0 or off[-1] != idx.size or np.any(np.diff(off) < 0):
        raise ModelError(f"{owner}: {what}offsets must start at 0, be non-decreasing and end at "
                         f"len({what}point_index)={idx.size}")
    if w.size != idx.size:
        raise ModelError(f"{owner}: {what}weight has {w.size} entries, {what}point_index has {idx.size}")
    if np.any(np.diff(off) == 0):
        raise ModelError(f"{owner}: {what}row {int(np.argmax(np.diff(off) == 0))} is empty")
    row = np.repeat(np.arange(off.size - 1), np.diff(off))
    return off, idx, w, row
