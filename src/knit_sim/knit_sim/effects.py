"""Effects: composable force and constraint modules, built only when a scene names them (registry below).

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

from .assembly import SparseAssembler, block_pattern, scatter_points
from .bending import Bending
from .errors import MaterialError, ModelError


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


def _check_array(name, a, dtype, ndim, owner):
    try:
        arr = np.asarray(a, dtype=dtype)
    except (TypeError, ValueError):
        raise ModelError(f"{owner}: {name} is not a numeric array") from None
    if arr.ndim != ndim:
        raise ModelError(f"{owner}: {name} must have {ndim} dimension(s), got shape {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise ModelError(f"{owner}: {name}[{int(np.argmax(~np.isfinite(arr)))}] is not finite")
    return arr


def _check_points(model, idx, owner, name="points"):
    idx = _check_array(name, idx, np.int64, 1, owner)
    if idx.size and (idx.min() < 0 or idx.max() >= model.n_points):
        raise ModelError(f"{owner}: {name} out of range [0, {model.n_points}): {idx.min()}..{idx.max()}")
    return idx


def _nonneg(owner, name, v):
    v = float(v)
    if not np.isfinite(v) or v < 0:
        raise MaterialError(f"{owner}: {name} must be finite and >= 0, got {v}")
    return v


# --------------------------------------------------------------------------------------------- segments ---
class _SegmentEffect(Effect):
    """Shared Hessian assembly for energies living on spline segments (4 control points each)."""

    def __init__(self, model):
        self.model = model
        self.disc = model.disc
        self._asm = self.disc.segment_assembler()

    def _assemble(self, blocks):  # blocks (S, 4, 4, 3, 3)
        return self._asm.assemble(blocks)


def _tangent_hessian_blocks(W1, Ha):
    """Element Hessian blocks from a 3x3 Hessian in the tangent a = W1 q: (S,4,4,3,3)."""
    return np.einsum("sgk,sgl,sgij->sklij", W1, W1, Ha, optimize=True)


class Stretching(_SegmentEffect):
    """Green-Lagrange stretching: eps = (|p'|^2 - |p0'|^2) / (2 |p0'|^2) at every Gauss point,
    E = sum 0.5 EA eps^2 dl (dl = rest arc length of the Gauss point). Quartic in q; exact for finite
    displacements and rotation invariant. scale multiplies EA (e.g. to soften for relaxation).
    gauss: Gauss points per segment for this energy (default 4, as the mass matrix). Fewer points soften the
    locking of nearly inextensible yarn but 2 points leave hourglass modes (measured: BDF2's convergence order
    drops to 1 at coarse steps), so the default stays at 4.
    hessian: "projected" (default; compressed Gauss points lose their negative transverse stiffness, so the
    iteration matrix is PSD) or "exact" (kept: Newton's convergence stays fast through a buckling fabric, e.g. the
    compressed wales of a course-direction tensile test, where the projected one crawls and steps get rejected)."""

    name = "stretching"

    def __init__(self, model, scale: float = 1.0, gauss: int = 4, hessian: str = "projected"):
        super().__init__(model)
        scale = _nonneg(self.name, "scale", scale)
        if hessian not in ("projected", "exact"):
            raise ModelError(f"stretching: hessian must be 'projected' or 'exact', got {hessian!r}")
        self.exact = hessian == "exact"
        from .model import SegmentQuadrature
        self.quad = qd = SegmentQuadrature.of(self.disc, gauss)
        self.EAdl = (scale * model.EA)[:, None] * qd.dl          # (S,G) N m
        a0 = qd.tangent(self.disc.rest_q)
        self.a0sq = np.einsum("sgd,sgd->sg", a0, a0)               # same arithmetic as strain(): eps(rest) = 0
        self.kS = self.EAdl / self.a0sq                            # (S,G) N m / (m/param)^2

    def strain(self, q):
        a = self.quad.tangent(q)
        return a, 0.5 * (np.einsum("sgd,sgd->sg", a, a) - self.a0sq) / self.a0sq

    def energy(self, q, t=0.0):
        _, eps = self.strain(q)
        return 0.5 * float(np.sum(self.EAdl * eps * eps))

    def evaluate(self, q, ctx, F):
        a, eps = self.strain(q)
        F -= self.quad.scatter(self.quad.W1, (self.kS * eps)[..., None] * a, self.model.n_points)
        return 0.5 * float(np.sum(self.EAdl * eps * eps))

    def hessian(self, q, ctx, psd=False):
        a, eps = self.strain(q)
        e = np.maximum(eps, 0.0) if psd and not self.exact else eps
        Ha = self.kS[..., None, None] * (np.einsum("sgi,sgj->sgij", a, a) / self.a0sq[..., None, None]
                                         + e[..., None, None] * np.eye(3))
        return self._assemble(_tangent_hessian_blocks(self.quad.W1, Ha))


class Damping(_SegmentEffect):
    """Internal (Kelvin-Voigt) damping on the Green-Lagrange strain rate: dissipation 0.5 c eps_dot^2 dl,
    c = coefficient (N s) or EA * relaxation_time. Rotation invariant: rigid motion is not damped.
    Implicit steps use eps_dot = (eps(q) - eps(alpha)) / h_e, an exact gradient (see module doc)."""

    name = "damping"
    dissipative = True

    def __init__(self, model, coefficient: Optional[float] = None, relaxation_time: Optional[float] = None):
        super().__init__(model)
        if coefficient is None and relaxation_time is None:
            raise ModelError("damping needs coefficient (N s) or relaxation_time (s)")
        c = (model.EA * _nonneg(self.name, "relaxation_time", relaxation_time) if relaxation_time is not None
             else np.full(self.disc.n_segments, _nonneg(self.name, "coefficient", coefficient)))
        d = self.disc
        self.cdl = c[:, None] * d.dl
        a0 = d.tangent(d.rest_q)
        self.a0sq = np.einsum("sgd,sgd->sg", a0, a0)

    def _eps(self, a):
        return 0.5 * (np.einsum("sgd,sgd->sg", a, a) - self.a0sq) / self.a0sq

    def evaluate(self, q, ctx, F):
        a = self.disc.tangent(q)
        if ctx.implicit:
            de = (self._eps(a) - self._eps(self.disc.tangent(ctx.alpha))) / ctx.h_e   # eps_dot
            F -= self.disc.scatter(self.disc.W1, (self.cdl * de / self.a0sq)[..., None] * a)
            return 0.5 * ctx.h_e * float(np.sum(self.cdl * de * de))
        adot = self.disc.tangent(ctx.v)
        de = np.einsum("sgd,sgd->sg", a, adot) / self.a0sq
        F -= self.disc.scatter(self.disc.W1, (self.cdl * de / self.a0sq)[..., None] * a)
        return 0.0

    def hessian(self, q, ctx, psd=False):
        if not ctx.implicit:
            return None
        a = self.disc.tangent(q)
        de = self._eps(a) - self._eps(self.disc.tangent(ctx.alpha))
        if psd:
            de = np.maximum(de, 0.0)
        k = self.cdl / (ctx.h_e * self.a0sq)
        Ha = k[..., None, None] * (np.einsum("sgi,sgj->sgij", a, a) / self.a0sq[..., None, None]
                                   + de[..., None, None] * np.eye(3))
        return self._assemble(_tangent_hessian_blocks(self.disc.W1, Ha))


# ----------------------------------------------------------------------------------------- global ones ---
class Gravity(Effect):
    """Uniform gravity g (m/s^2). Generalized force Q_i = g int rho b_i = g * (M 1)_i, exact (partition of
    unity), so M^-1 Q = g to round-off."""

    name = "gravity"

    def __init__(self, model, g=(0.0, 0.0, -9.81), ramp: float = 0.0):
        self.g = _check_array("g", g, float, 1, self.name)
        if self.g.shape != (3,):
            raise ModelError(f"gravity: g must be a 3-vector, got shape {self.g.shape}")
        self.ramp = _nonneg(self.name, "ramp", ramp)   # s: switch on smoothly instead of a step load
        self.w = model.mass.row_sum                          # kg
        self.Fg = self.w[:, None] * self.g
        self.q_ref = model.disc.rest_q                       # energy measured from the rest positions

    def _scale(self, t):
        if self.ramp == 0 or t >= self.ramp:
            return 1.0
        x = max(0.0, t / self.ramp)
        return x * x * (3 - 2 * x)                     # smoothstep: no jerk at either end

    def energy(self, q, t=0.0):
        return -self._scale(t) * float(np.sum(self.Fg * (q - self.q_ref)))

    def evaluate(self, q, ctx, F):
        s = self._scale(ctx.t)
        F += s * self.Fg if s != 1.0 else self.Fg
        return -s * float(np.sum(self.Fg * (q - self.q_ref)))


class AirDrag(Effect):
    """Linear air drag on the yarn's velocity: force per unit rest length -c p_dot (c = coefficient, N s/m^2),
    i.e. Q = -c G v with G the length-weighted Gram matrix; or mass-proportional with rate (1/s): Q = -rate M v."""

    name = "air_drag"
    dissipative = True

    def __init__(self, model, coefficient: Optional[float] = None, rate: Optional[float] = None):
        from .model import MassMatrix
        if (coefficient is None) == (rate is None):
            raise ModelError("air_drag needs exactly one of coefficient (N s/m^2) or rate (1/s)")
        if rate is not None:
            self.D = _nonneg(self.name, "rate", rate) * model.mass.csr
        else:
            gram = MassMatrix(model.disc, np.ones(model.disc.n_segments))
            self.D = _nonneg(self.name, "coefficient", coefficient) * gram.csr
        self.D = self.D.tocsr()
        self._D3 = None

    def evaluate(self, q, ctx, F):
        if ctx.implicit:
            dq = q - ctx.alpha
            Ddq = self.D @ dq
            F -= Ddq / ctx.h_e
            return 0.5 * float(np.sum(dq * Ddq)) / ctx.h_e
        F -= self.D @ ctx.v
        return 0.0

    def hessian(self, q, ctx, psd=False):
        if not ctx.implicit:
            return None
        if self._D3 is None:
            self._D3 = sp.kron(self.D, sp.identity(3), format="csr")
        return self._D3 / ctx.h_e


def _rows_from_offsets(owner, offsets, index, weight, model, what):
    off = _check_array(f"{what}offsets", offsets, np.int64, 1, owner)
    idx = _check_points(model, index, owner, f"{what}point_index")
    w = _check_array(f"{what}weight", weight, float, 1, owner)
    if off.size < 1 or off[0] != 0 or off[-1] != idx.size or np.any(np.diff(off) < 0):
        raise ModelError(f"{owner}: {what}offsets must start at 0, be non-decreasing and end at "
                         f"len({what}point_index)={idx.size}")
    if w.size != idx.size:
        raise ModelError(f"{owner}: {what}weight has {w.size} entries, {what}point_index has {idx.size}")
    if np.any(np.diff(off) == 0):
        raise ModelError(f"{owner}: {what}row {int(np.argmax(np.diff(off) == 0))} is empty")
    row = np.repeat(np.arange(off.size - 1), np.diff(off))
    return off, idx, w, row


class OrientationSprings(Effect):
    """Orientation springs: d_k = sum weight * q over spring k's rows, E = 0.5 k (|d_k| - L0_k)^2.
    Takes the Bindings.msg arrays (the binding-row arrays are accepted and ignored)."""

    name = "orientation_springs"

    def __init__(self, model, spring_offsets, spring_point_index, spring_weight, spring_rest_length,
                 spring_stiffness, stiffness_scale: float = 1.0, **_binding_rows):
        off, idx, w, row = _rows_from_offsets(self.name, spring_offsets, spring_point_index, spring_weight,
                                              model, "spring_")
        n = off.size - 1
        L0 = _check_array("spring_rest_length", spring_rest_length, float, 1, self.name)
        k = _check_array("spring_stiffness", spring_stiffness, float, 1, self.name)
        if L0.size != n or k.size != n:
            raise ModelError(f"{self.name}: {n} springs but {L0.size} rest lengths and {k.size} stiffnesses")
        if np.any(L0 < 0):
            raise MaterialError(f"{self.name}: spring_rest_length[{int(np.argmax(L0 < 0))}] < 0")
        if np.any(k < 0):
            raise MaterialError(f"{self.name}: spring_stiffness[{int(np.argmax(k < 0))}] < 0")
        self.off, self.idx, self.w, self.row = off, idx, w, row
        self.L0, self.k = L0, k * _nonneg(self.name, "stiffness_scale", stiffness_scale)
        self.N = model.n_points
        # Hessian pattern: all (m, n) entry pairs within a spring (vectorized pair enumeration)
        sizes = np.diff(off)
        pair_spring = np.repeat(np.arange(n), sizes * sizes)
        start = np.repeat(off[:-1], sizes * sizes)
        local = np.arange(pair_spring.size) - np.repeat(np.concatenate([[0], np.cumsum(sizes * sizes)[:-1]]),
                                                         sizes * sizes)
        sz = np.repeat(sizes, sizes * sizes)
        self.pm, self.pn = start + local // sz, start + local % sz
        self.pair_spring = pair_spring
        r, c = block_pattern(np.stack([idx[self.pm], idx[self.pn]], 1))
        n3 = 3 * self.N
        self._asm = SparseAssembler(r[:, 0, 1], c[:, 0, 1], (n3, n3))

    def vectors(self, q):
        return np.add.reduceat(self.w[:, None] * q[self.idx], self.off[:-1], axis=0)

    def energy(self, q, t=0.0):
        L = np.linalg.norm(self.vectors(q), axis=1)
        return 0.5 * float(np.sum(self.k * (L - self.L0) ** 2))

    def evaluate(self, q, ctx, F):
        d = self.vectors(q)
        L = np.linalg.norm(d, axis=1)
        f = (self.k * (L - self.L0) / np.maximum(L, 1e-300))[:, None] * d     # dE/dd
        F -= scatter_points(self.idx, self.w[:, None] * f[self.row], self.N)
        return 0.5 * float(np.sum(self.k * (L - self.L0) ** 2))

    def hessian(self, q, ctx, psd=False):
        d = self.vectors(q)
        L = np.maximum(np.linalg.norm(d, axis=1), 1e-300)
        dh = d / L[:, None]
        s = 1 - self.L0 / L
        if psd:
            s = np.maximum(s, 0.0)
        P = np.einsum("ki,kj->kij", dh, dh)
        H3 = self.k[:, None, None] * (P + s[:, None, None] * (np.eye(3) - P))
        vals = (self.w[self.pm] * self.w[self.pn])[:, None, None] * H3[self.pair_spring]
        return self._asm.assemble(vals)


class Load(Effect):
    """Constant (optionally ramped) external force on control points: force (3,) for all points or (k, 3),
    N; ramp (s) scales it linearly from 0 at t=0 to full at t=ramp. E = -f(t) . q."""

    name = "load"

    def __init__(self, model, points, force, ramp: float = 0.0):
        self.points = _check_points(model, points, self.name)
        f = _check_array("force", force, float, 2 if np.ndim(force) == 2 else 1, self.name)
        self.f = np.broadcast_to(f, (self.points.size, 3)).copy()
        self.ramp = _nonneg(self.name, "ramp", ramp)
        self.N = model.n_points
        self.Fq = scatter_points(self.points, self.f, self.N)
        self.q_ref = model.disc.rest_q                       # energy measured from the rest positions

    def _scale(self, t):
        return 1.0 if self.ramp == 0 else min(1.0, max(0.0, t / self.ramp))

    def energy(self, q, t=0.0):
        return -self._scale(t) * float(np.sum(self.Fq * (q - self.q_ref)))

    def evaluate(self, q, ctx, F):
        s = self._scale(ctx.t)
        F += s * self.Fq
        return -s * float(np.sum(self.Fq * (q - self.q_ref)))


class Contact(Effect):
    """Yarn-yarn penalty contact on sample points of the splines: for sample pairs closer than r_a + r_b,
    E = 0.5 k (r_a + r_b - d)^2 (k in N/m). Candidate pairs from scipy.spatial.cKDTree.query_pairs each
    evaluation; pairs on the same yarn within `exclude_neighbors` segments and pairs already overlapping at
    rest (bound contacts, handled by bindings) are skipped. Hessian: Gauss-Newton k n n^T per pair."""

    name = "contact"

    def __init__(self, model, stiffness: float, samples_per_segment: int = 3, exclude_neighbors: int = 2):
        from .model import yarn_basis
        from knit_spline import midpoints, segment_weights
        self.model = model
        self.k = _nonneg(self.name, "stiffness", stiffness)
        d = model.disc
        ns = int(samples_per_segment)
        if ns < 1:
            raise ModelError("contact: samples_per_segment must be >= 1")
        W = segment_weights([yarn_basis(y) for y in d.yarns], d.seg_yarn, midpoints(ns))   # (S, ns, 4)
        self.W = W.reshape(-1, 4)
        self.sidx = np.repeat(d.seg_idx, ns, axis=0)                                   # (P, 4)
        self.sseg = np.repeat(np.arange(d.n_segments), ns)
        self.syarn = d.seg_yarn[self.sseg]
        self.srad = np.repeat(model.radius, ns)
        self.rmax = 2 * float(self.srad.max())
        self.excl = int(exclude_neighbors)
        self.N = model.n_points
        # pairs that already overlap at rest are bound contacts (held by bindings): never pushed apart
        self.n_samples = self.W.shape[0]
        self.rest_keys = np.zeros(0, np.int64)
        P, x = self._pairs(d.rest_q, use_rest=False)
        if P.size:
            dist = np.linalg.norm(x[P[:, 0]] - x[P[:, 1]], axis=1)
            P = P[dist < (1 - 1e-9) * (self.srad[P[:, 0]] + self.srad[P[:, 1]])].astype(np.int64)
            self.rest_keys = np.sort(P[:, 0] * self.n_samples + P[:, 1])

    def _samples(self, q):
        return np.einsum("pk,pkd->pd", self.W, q[self.sidx])

    def _pairs(self, q, use_rest=True):
        from scipy.spatial import cKDTree
        x = self._samples(q)
        pr = cKDTree(x).query_pairs(self.rmax, output_type="ndarray")
        if pr.size == 0:
            return np.zeros((0, 2), int), x
        i, j = pr[:, 0], pr[:, 1]
        keep = ~((self.syarn[i] == self.syarn[j]) & (np.abs(self.sseg[i] - self.sseg[j]) <= self.excl))
        pr = pr[keep]
        if use_rest and self.rest_keys.size and pr.size:
            pr = pr[~np.isin(pr[:, 0] * self.n_samples + pr[:, 1], self.rest_keys)]
        return pr, x

    def _geometry(self, q):
        pr, x = self._pairs(q)
        if pr.size == 0:
            return pr, None, None, None
        i, j = pr[:, 0], pr[:, 1]
        dvec = x[i] - x[j]
        dist = np.linalg.norm(dvec, axis=1)
        pen = self.srad[i] + self.srad[j] - dist
        m = pen > 0
        pr, dvec, dist, pen = pr[m], dvec[m], dist[m], pen[m]
        n = dvec / np.maximum(dist, 1e-300)[:, None]
        return pr, n, pen, dist

    def energy(self, q, t=0.0):
        pr, n, pen, _ = self._geometry(q)
        return 0.0 if pr.size == 0 else 0.5 * self.k * float(np.sum(pen ** 2))

    def evaluate(self, q, ctx, F):
        pr, n, pen, _ = self._geometry(q)
        if pr.size == 0:
            return 0.0
        f = (self.k * pen)[:, None] * n                     # force on sample i (pushes apart), -f on j
        i, j = pr[:, 0], pr[:, 1]
        F += scatter_points(self.sidx[i], self.W[i][:, :, None] * f[:, None, :], self.N)
        F -= scatter_points(self.sidx[j], self.W[j][:, :, None] * f[:, None, :], self.N)
        return 0.5 * self.k * float(np.sum(pen ** 2))

    def hessian(self, q, ctx, psd=False):
        pr, n, pen, _ = self._geometry(q)
        n3 = 3 * self.N
        if pr.size == 0:
            return None
        i, j = pr[:, 0], pr[:, 1]
        pts = np.concatenate([self.sidx[i], self.sidx[j]], axis=1)              # (P, 8)
        w = np.concatenate([self.W[i], -self.W[j]], axis=1)                      # (P, 8)
        nn = self.k * np.einsum("pi,pj->pij", n, n)
        blocks = np.einsum("pk,pl,pij->pklij", w, w, nn)
        r, c = block_pattern(pts)
        return sp.csr_matrix((blocks.ravel(), (r.ravel(), c.ravel())), shape=(n3, n3))


# ------------------------------------------------------------------------------------------ constraints ---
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
                 friction: float = 0.3, contact_yarn_a=None, contact_segment_a=None, contact_u_a=None, **_springs):
        off, idx, w, row = _rows_from_offsets(self.name, row_offsets, point_index, weight, model, "")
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
            from .sliding import Slider
            k = int(sizes[0]) if n else 9
            self.slider = Slider(model, idx.reshape(n, k), w.reshape(n, k), contact_yarn_a, contact_segment_a,
                                 contact_u_a, float(friction))

    def without_rows(self, drop: np.ndarray) -> "Bindings":
        """This binding set without the rows `drop` (bool per row): rows among clamped points only are implied by
        the clamps, and kept they would make the constraint set redundant (a singular KKT matrix)."""
        import copy
        keep = ~np.asarray(drop, dtype=bool)
        new = copy.copy(self)
        new.G, new._zero = self.G[keep], self._zero[keep]
        if self.slider is not None:
            new.slider = self.slider.subset(keep)
        return new

    def slid(self, sigma, n_points: int) -> "Bindings":
        """This binding set with its contact points moved to sigma (sliding): a new effect, this one unchanged."""
        import copy
        new = copy.copy(self)
        new.slider = copy.copy(self.slider)
        new.slider.sigma = np.asarray(sigma, dtype=float)
        new.G = self.slider.matrix(new.slider.sigma, n_points)
        return new

    def target(self, t):
        return self._zero


class Pins(ConstraintEffect):
    """Pins: q_i = target_i (default: rest position) for the listed control points; clamps: for each listed
    point i (interior of its yarn) pins q_i and the vector q_{i+1} - q_{i-1}, which for Catmull-Rom fixes the
    curve's position AND tangent at q_i (a clamped end)."""

    name = "pins"

    def __init__(self, model, points=(), targets=None, clamp=()):
        pts = _check_points(model, points, self.name)
        cl = _check_points(model, clamp, self.name, "clamp")
        rest = model.disc.rest_q
        rows, cols, vals, tgt = [], [], [], []
        for k, i in enumerate(pts):
            rows.append(len(tgt)); cols.append(i); vals.append(1.0)
            tgt.append(rest[i])
        if targets is not None:
            tg = _check_array("targets", targets, float, 2, self.name)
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
        self.points = _check_points(model, points, self.name)
        self.vel = _check_array("velocity", velocity, float, 1, self.name)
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


EFFECTS = {
    "gravity": Gravity, "stretching": Stretching, "bending": Bending, "damping": Damping,
    "air_drag": AirDrag, "bindings": Bindings, "orientation_springs": OrientationSprings, "pins": Pins,
    "prescribed_motion": PrescribedMotion, "load": Load, "contact": Contact,
}


def build_effect(model, spec):
    """spec: {"name": str, **params} or (name, params) or a bare name."""
    if isinstance(spec, str):
        name, params = spec, {}
    elif isinstance(spec, dict):
        params = dict(spec)
        name = params.pop("name", None)
    elif isinstance(spec, (tuple, list)) and len(spec) == 2:
        name, params = spec[0], dict(spec[1])
    else:
        raise ModelError(f"bad effect spec {spec!r}")
    if name not in EFFECTS:
        raise ModelError(f"unknown effect {name!r}; registered: {sorted(EFFECTS)}")
    try:
        return EFFECTS[name](model, **params)
    except TypeError as exc:
        raise ModelError(f"effect {name!r}: bad parameters: {exc}") from None
