"""Constraint effects: linear holonomic constraints G q = c(t) (stitch bindings, pins and clamps, prescribed
motion), and what the model does with the set of them."""
from __future__ import annotations

import copy
from typing import Optional

import numpy as np
import scipy.sparse as sp

from ..errors import ModelError
from ..sliding import Slider, constraint_multipliers
from .base import ConstraintEffect, check_array, check_points, rows_from_offsets


class Bindings(ConstraintEffect):
    """Stitch bindings (Bindings.msg sparse rows): constraint k is sum weight[m] q[point_index[m]] = 0 for
    m in [row_offsets[k], row_offsets[k+1]), the same weights for x, y, z. Holonomic and linear, so G is
    constant between slips. Drift control: the integrators enforce G q = c at the POSITION level in every step
    (a KKT solve, exact for linear constraints, SHAKE-like), so no Baumgarte term is needed and the residual stays
    at round-off. Spring arrays are accepted and ignored (see orientation_springs).

    sliding=True (with the rows' contact_yarn_a/contact_segment_a/contact_u_a): the pulled-through yarn slides
    through the binding with Coulomb friction coefficient `friction` (knit_sim.sliding)."""

    name = "bindings"

    def __init__(self, model, row_offsets, point_index, weight, rest_tolerance: float = 1e-9, sliding: bool = False,
                 friction: float = 0.3, held_slides: bool = False, contact_yarn_a=None, contact_segment_a=None,
                 contact_u_a=None, contact_yarn_b=None, contact_segment_b=None, contact_u_b=None, **_springs):
        off, idx, w, row = rows_from_offsets(self.name, row_offsets, point_index, weight, model, "")
        n = off.size - 1
        self.G = sp.csr_matrix((w, (row, idx)), shape=(n, model.n_points))
        res = np.linalg.norm(self.G @ model.disc.rest_q, axis=1)
        scale = max(1.0, float(np.abs(model.disc.rest_q).max()))
        if n and res.max() > rest_tolerance * scale:
            k = int(np.argmax(res))
            raise ModelError(f"bindings: constraint {k} does not hold at rest (residual {res[k]:.3g} m)")
        self._zero = np.zeros((n, 3))
        self.slider = None
        if sliding:
            sizes = np.diff(off)
            if n and np.any(sizes != sizes[0]):
                raise ModelError("bindings: sliding needs rows of equal length (contact point + frame)")
            k = int(sizes[0]) if n else 9
            held = (contact_yarn_b, contact_segment_b, contact_u_b) if held_slides else None
            self.slider = Slider(model, idx.reshape(n, k), w.reshape(n, k), contact_yarn_a, contact_segment_a,
                                 contact_u_a, float(friction), held)
            if held is not None:
                self.G = self.slider.matrix(model.n_points)

    def without_rows(self, drop: np.ndarray) -> "Bindings":
        """This binding set without the rows `drop` (bool per row): rows among clamped points only are implied by
        the clamps, and kept they would make the constraint set redundant (a singular KKT matrix)."""
        keep = ~np.asarray(drop, dtype=bool)
        new = copy.copy(self)
        new.G, new._zero = self.G[keep], self._zero[keep]
        if self.slider is not None:
            new.slider = self.slider.subset(keep)
        return new

    def slid(self, sigma, n_points: int) -> "Bindings":
        """This binding set with its contact points moved to sigma (sliding): a new effect, this one unchanged."""
        new = copy.copy(self)
        new.slider = self.slider.with_sigma(sigma)
        new.G = new.slider.matrix(n_points)
        return new

    def target(self, t):
        return self._zero


class Pins(ConstraintEffect):
    """Pins: q_i = target_i (default: rest position) for the listed control points; clamps: for each listed
    point i (interior of its yarn) pins q_i and the vector q_{i+1} - q_{i-1}, which for Catmull-Rom fixes the
    curve's position AND tangent at q_i (a clamped end)."""

    name = "pins"

    def __init__(self, model, points=(), targets=None, clamp=()):
        pts = check_points(model, points, self.name)
        cl = check_points(model, clamp, self.name, "clamp")
        rest = model.disc.rest_q
        rows, cols, vals, tgt = [], [], [], []
        for k, i in enumerate(pts):
            rows.append(len(tgt)); cols.append(i); vals.append(1.0)
            tgt.append(rest[i])
        if targets is not None:
            tg = check_array("targets", targets, float, 2, self.name)
            if tg.shape != (pts.size, 3):
                raise ModelError(f"pins: targets shape {tg.shape} != ({pts.size}, 3)")
            tgt = list(tg)
        yp = model.disc.yarn_of_point()
        for i in cl:
            if i - 1 < 0 or i + 1 >= model.n_points or yp[i - 1] != yp[i] or yp[i + 1] != yp[i]:
                raise ModelError(f"pins: clamp point {i} needs neighbours on its own yarn")
            r = len(tgt)
            rows.append(r); cols.append(i); vals.append(1.0); tgt.append(rest[i])
            rows += [r + 1, r + 1]; cols += [i + 1, i - 1]; vals += [1.0, -1.0]; tgt.append(rest[i + 1] - rest[i - 1])
        self.G = sp.csr_matrix((vals, (rows, cols)), shape=(len(tgt), model.n_points))
        self._target = np.array(tgt, dtype=float).reshape(-1, 3)

    def target(self, t):
        return self._target


class PrescribedMotion(ConstraintEffect):
    """Prescribed motion of control points: q_i(t) = rest_i + velocity * s(t), s(t) = t - start for "linear",
    or a triangle wave of the given period for "back_and_forth" (the paper's back-and-forth extension:
    out at |velocity| for period/2, back for period/2)."""

    name = "prescribed_motion"

    def __init__(self, model, points, velocity, mode: str = "linear", period: Optional[float] = None,
                 start: float = 0.0):
        self.points = check_points(model, points, self.name)
        self.vel = check_array("velocity", velocity, float, 1, self.name)
        if self.vel.shape != (3,):
            raise ModelError("prescribed_motion: velocity must be a 3-vector (m/s)")
        if mode not in ("linear", "back_and_forth"):
            raise ModelError(f"prescribed_motion: unknown mode {mode!r}")
        if mode == "back_and_forth" and (period is None or not float(period) > 0):
            raise ModelError("prescribed_motion: back_and_forth needs period > 0 (s)")
        self.mode, self.period, self.start = mode, (float(period) if period else None), float(start)
        n = self.points.size
        self.G = sp.csr_matrix((np.ones(n), (np.arange(n), self.points)), shape=(n, model.n_points))
        self.rest = model.disc.rest_q[self.points]

    def s(self, t):
        tau = max(0.0, t - self.start)
        if self.mode == "linear":
            return tau
        P = self.period
        ph = tau % P
        return ph if ph <= P / 2 else P - ph

    def target(self, t):
        return self.rest + self.s(t) * self.vel


# -- the constraint set of a model -------------------------------------------------------------------------------
def drop_implied_bindings(constraints: list, n_points: int) -> tuple[np.ndarray, list]:
    """(held, constraints): the points a pin or a prescribed motion moves, and the constraints with every binding row
    among held points only dropped (see Bindings.without_rows)."""
    held = np.zeros(n_points, bool)
    for c in constraints:
        if c.name == "prescribed_motion":
            held[c.points] = True
        elif c.name == "pins":
            single = np.diff(c.G.indptr) == 1          # a pinned point (not a clamp's tangent row)
            held[c.G.indices[c.G.indptr[:-1][single]]] = True
    constraints = list(constraints)
    if not held.any():
        return held, constraints
    for i, c in enumerate(constraints):
        if c.name == "bindings" and c.G.shape[0]:
            G = c.G.tocsr()
            free = np.add.reduceat((~held[G.indices]).astype(np.int64), G.indptr[:-1])
            drop = (free == 0) & (np.diff(G.indptr) > 0)
            if drop.any():
                constraints[i] = c.without_rows(drop)
    return held, constraints


DENSE_LSTSQ = 1000  # points up to which admissible() solves the neighbourhood of violated rows densely (lsqr took
                    # 64 ms to 1e-14 for the 244 points around a 20x20 swatch's moved pin row, dense 8 ms)


def admissible(model, q: np.ndarray, free: np.ndarray, t: float, project, tol: float = 1e-10) -> np.ndarray:
    """Smallest change of the free control points that satisfies G q = c(t); if that is not enough, also of the
    points of the rows still violated and of the rows they share; all points if even that is not enough, by
    `project(model, q, c)` (the integrators' mass-metric projection, passed in: this module sits below them)."""
    if not model.n_constraints:
        return q
    c = model.constraint_target(t)
    q = _least_change(model.G, q, free, c)
    bad = np.flatnonzero(np.abs(model.G @ q - c).max(axis=1) > tol)
    if bad.size:
        # rows the free points cannot meet: an edit that moves a pin (the pinned top row removed: the row below is
        # now pinned where it sagged). Their neighbourhood meets them at a fraction of a whole-fabric projection.
        G = model.G.tocsr()
        near = np.unique(G[bad].indices)
        rows = np.unique(model.G.tocsc()[:, near].indices)
        wider = free.copy()
        wider[np.unique(G[rows].indices)] = True
        q = _least_change(G, q, wider, c, dense=wider.sum() <= DENSE_LSTSQ)
    if model.constraint_residual(q, t) > tol:
        q = project(model, q, c)
    return q


def _least_change(G, q: np.ndarray, free: np.ndarray, c: np.ndarray, dense: bool = False) -> np.ndarray:
    """q with its free points moved by the least-squares smallest change towards G q = c."""
    from scipy.sparse.linalg import lsqr

    if not free.any():
        return q
    r = c - G @ q
    Gf = G[:, np.flatnonzero(free)].tocsr()
    rows = np.flatnonzero(np.diff(Gf.indptr))          # only the rows a free point is in: the others it cannot
    Gf, r = Gf[rows], r[rows]                          # change (an edit's new row: a few hundred of thousands)
    q = q.copy()
    if dense:
        q[free] += np.linalg.lstsq(Gf.toarray(), r, rcond=None)[0]
        return q
    for axis in range(3):
        q[free, axis] += lsqr(Gf, r[:, axis], atol=1e-14, btol=1e-14, iter_lim=10 * Gf.shape[1])[0]
    return q


def reaction_forces(model, state, cache: dict) -> dict:
    """Total force (N, (3,)) that each pins / prescribed_motion effect applies to the fabric, quasi-static:
    the constraint forces G^T lambda balance the generalized forces Q, lambda from (G G^T) lambda = -G Q
    (G G^T factorized once per model, kept in `cache`)."""
    wanted = [c for c in model.constraints if c.name in ("pins", "prescribed_motion")]
    if not wanted:
        return {}
    lam = constraint_multipliers(model, state.q, state.v, state.t, model.aux_of(state), cache)
    out, row = {}, 0
    for c in model.constraints:
        n = c.G.shape[0]
        if c in wanted:
            out[c.name] = lam[row:row + n].sum(axis=0)
        row += n
    return out
