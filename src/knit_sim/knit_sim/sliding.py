"""Sliding bindings: the yarn pulled through a loop slides through it (the paper's fixed bindings cannot).

A binding row holds the contact point P(sigma) of the pulled-through yarn a (Catmull-Rom segment floor(sigma),
parameter sigma - floor(sigma), the row's first four entries) at fixed affine coordinates in the frame of the held
loop (the other five). With sliding on, sigma is a state of the binding that moves between steps:

- the binding's force lambda_k (N) comes from the quasi-static multipliers, (G G^T) lambda = -G Q;
- it splits into the part along the yarn's tangent, f_t = lambda . t, and the normal part N = |lambda - f_t t|;
- Coulomb friction with coefficient mu: below the cone (|f_t| <= mu N) the binding sticks; above it, the contact
  point moves along the yarn by the slip that brings |f_t| back to the cone, (|f_t| - mu N) / k_t, where k_t is the
  tangential stiffness of the yarn held between this contact and its neighbours on the same yarn
  (EA / l_prev + EA / l_next). That is a return mapping: the stick phase is regularized by the yarn's own
  elasticity, the slip is rate-independent, and half of the predicted slip is taken per step (a Jacobi update of
  coupled contacts converges, a full one can overshoot);
- sigma stays on its yarn: it moves on to the next segment (the row's point indices shift), and stops a quarter of a
  segment before either end; a slip is at most MAX_SLIP_RATE * h per step.

A new sigma is a new constraint matrix: `slide` returns a re-bound Model (everything else shared) that the
Simulator swaps in; the solver refactors its stored Hessian for it (no reassembly). With sliding off nothing here
runs.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .discretization import yarn_basis
from .errors import ModelError

RELAX = 0.5          # fraction of the predicted slip taken per step
MAX_SLIP = 0.25      # segments per step: the next step's constraint correction stays a small move
MAX_SLIP_RATE = 2.0  # segments per second (about 2 mm/s): the yarn is pulled through at a finite speed, so the
                     # correction a slip asks of the next step shrinks with the step (no velocity jump)
MIN_SLIP = 1e-2      # segments: a smaller slip waits (its force excess grows) rather than cost a refactorization
END_MARGIN = 0.25    # segments kept free at either end of a yarn


class Slider:
    """The sliding part of a Bindings effect: per-row yarn, sigma, the fixed frame part and the basis per yarn."""

    def __init__(self, model, idx: np.ndarray, w: np.ndarray, yarn, segment, u, friction: float):
        n = idx.shape[0]
        if yarn is None or segment is None or u is None:
            raise ModelError("bindings: sliding needs the rest state's contact_yarn_a, contact_segment_a and "
                             "contact_u_a (where each row's contact point is)")
        yarn = np.asarray(yarn, dtype=np.int64).reshape(-1)
        segment = np.asarray(segment, dtype=np.int64).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        if not (yarn.size == segment.size == u.size == n):
            raise ModelError(f"bindings: sliding needs contact_yarn_a, contact_segment_a, contact_u_a per "
                             f"constraint ({n}), got {yarn.size}, {segment.size}, {u.size}")
        if not (np.isfinite(friction) and friction >= 0):
            raise ModelError(f"bindings: friction must be >= 0, got {friction!r}")
        if idx.shape[1] < 5:
            raise ModelError("bindings: sliding needs rows of the contact point (4 entries) and its frame")
        disc = model.disc
        if n and (yarn.max() >= len(disc.yarns) or yarn.min() < 0):
            raise ModelError("bindings: contact_yarn_a names a yarn the model does not have")
        self.yarn, self.friction = yarn, float(friction)
        self.offset = disc.yarn_offsets[yarn]
        self.n_seg = (np.diff(disc.yarn_offsets) - 3)[yarn]
        self.coeffs = np.stack([yarn_basis(y).coeffs for y in disc.yarns])[yarn]      # (n, 4, 4)
        expect = self.offset[:, None] + segment[:, None] + np.arange(4)
        bad = np.any(idx[:, :4] != expect, axis=1) | ~np.all(np.isclose(w[:, :4], self.weights(u), atol=1e-9), axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ModelError(f"bindings: sliding needs each row to start with its contact point on yarn a "
                             f"(segment {segment[k]}, u {u[k]:.3g}); row {k} does not")
        self.frame_idx, self.frame_w = idx[:, 4:], w[:, 4:]
        self.sigma = (segment + u).astype(float)
        self.EA = model.EA[np.minimum(disc.yarn_offsets[yarn] - 3 * yarn + segment, model.EA.size - 1)]

    def subset(self, keep: np.ndarray) -> "Slider":
        import copy
        new = copy.copy(self)
        for name in ("yarn", "offset", "n_seg", "coeffs", "frame_idx", "frame_w", "sigma", "EA"):
            setattr(new, name, getattr(self, name)[keep])
        return new

    def split(self, sigma):
        """sigma -> (segment, u in [0, 1])."""
        seg = np.minimum(np.floor(sigma).astype(np.int64), self.n_seg - 1)
        return seg, sigma - seg

    def weights(self, u, derivative: int = 0) -> np.ndarray:
        """Basis weights (n, 4) at local parameters u (n,) of each row's yarn."""
        one = np.ones_like(u)
        if derivative == 0:
            pw = np.stack([one, u, u * u, u * u * u], axis=-1)
        else:
            pw = np.stack([0 * u, one, 2 * u, 3 * u * u], axis=-1)
        return np.einsum("np,nkp->nk", pw, self.coeffs)

    def matrix(self, sigma: np.ndarray, n_points: int) -> sp.csr_matrix:
        seg, u = self.split(sigma)
        idx = np.concatenate([self.offset[:, None] + seg[:, None] + np.arange(4), self.frame_idx], axis=1)
        w = np.concatenate([self.weights(u), self.frame_w], axis=1)
        rows = np.repeat(np.arange(idx.shape[0]), idx.shape[1])
        return sp.csr_matrix((w.ravel(), (rows, idx.ravel())), shape=(idx.shape[0], n_points))

    def _gather(self, q, sigma, derivative):
        seg, u = self.split(sigma)
        pts = q[self.offset[:, None] + seg[:, None] + np.arange(4)]            # (n, 4, 3)
        return np.einsum("nk,nkd->nd", self.weights(u, derivative), pts)

    def slip(self, q: np.ndarray, lam: np.ndarray, h: float = np.inf, held=None) -> np.ndarray:
        """New sigma for binding forces lam (n, 3) at positions q, after a step of h s. held (bool per point): points
        clamps move; a binding that touches one, or would slide onto one, stays (a row among clamped points only
        would conflict with the clamps)."""
        s = self.sigma
        d1 = self._gather(q, s, 1)
        speed = np.linalg.norm(d1, axis=1)                                       # m per unit sigma
        t = d1 / np.maximum(speed, 1e-300)[:, None]
        ft = np.einsum("nd,nd->n", lam, t)
        normal = np.linalg.norm(lam - ft[:, None] * t, axis=1)
        excess = np.abs(ft) - self.friction * normal
        moving = excess > 0
        if not moving.any():
            return s
        # neighbours on the same yarn (by sigma): the free yarn length either side of each contact
        order = np.lexsort((s, self.yarn))
        ys, ss = self.yarn[order], s[order]
        same_prev = np.r_[False, ys[1:] == ys[:-1]]
        same_next = np.r_[ys[1:] == ys[:-1], False]
        gap_prev = np.where(same_prev, ss - np.r_[ss[0], ss[:-1]], ss)
        gap_next = np.where(same_next, np.r_[ss[1:], ss[-1]] - ss, self.n_seg[order] - ss)
        l_prev, l_next = np.empty_like(s), np.empty_like(s)
        l_prev[order], l_next[order] = gap_prev, gap_next
        length = np.maximum(speed, 1e-12)
        k_t = self.EA * (1.0 / np.maximum(l_prev * length, 1e-9) + 1.0 / np.maximum(l_next * length, 1e-9))
        dist = RELAX * np.where(moving, excess, 0.0) / k_t                        # m along the yarn
        cap = min(MAX_SLIP, MAX_SLIP_RATE * h)
        ds = np.clip(np.sign(ft) * dist / length, -cap, cap)
        new = np.clip(s + ds, END_MARGIN, self.n_seg - END_MARGIN)
        if held is not None and held.any():
            seg_new, _ = self.split(new)
            seg_old, _ = self.split(s)
            four = np.arange(4)
            touch = held[self.frame_idx].any(axis=1) | held[self.offset[:, None] + seg_new[:, None] + four].any(axis=1) \
                | held[self.offset[:, None] + seg_old[:, None] + four].any(axis=1)
            new = np.where(touch, s, new)
        return new


def constraint_multipliers(model, q, v, t, aux, cache: dict) -> np.ndarray:
    """Quasi-static constraint forces lambda (m, 3) in N: (G G^T) lambda = -G Q(q, v, t). G G^T is factored once per
    model (cache: {model: factor})."""
    return multipliers_for(model, model.force(q, v, t, aux), cache)


def multipliers_for(model, F: np.ndarray, cache: dict) -> np.ndarray:
    """lambda (m, 3) with (G G^T) lambda = -G F: the least-squares constraint forces against generalized forces F
    (N, 3), so F + G^T lambda is the part of F the constraints cannot hold."""
    lu = cache.get("lu") if cache.get("model") is model else None
    if lu is None:
        lu = splu((model.G @ model.G.T).tocsc())
        cache.clear()
        cache.update(model=model, lu=lu)
    return lu.solve(np.asarray(model.G @ (-F)))


def slide(model, state, h: float, cache: dict):
    """The model re-bound after a step of h s of sliding, or `model` itself when no binding slips."""
    b = model.sliding
    lam = constraint_multipliers(model, state.q, state.v, state.t, model.aux_of(state), cache)
    row = 0
    for c in model.constraints:
        if c is b:
            break
        row += c.G.shape[0]
    sigma = b.slider.slip(state.q, lam[row:row + b.G.shape[0]], h, getattr(model, "held", None))
    if np.max(np.abs(sigma - b.slider.sigma), initial=0.0) < MIN_SLIP:
        return model
    return model.rebound(b, b.slid(sigma, model.n_points))
