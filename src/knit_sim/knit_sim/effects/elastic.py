"""Elastic effects on the spline segments: Green-Lagrange stretching, its Kelvin-Voigt damping and curvature-vector
bending (each vectorized over segment and Gauss point, with a Hessian assembled on the segments' shared pattern)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..discretization import SegmentQuadrature
from ..errors import MaterialError, ModelError
from .base import Effect, nonneg


class _SegmentEffect(Effect):
    """Shared Hessian assembly for energies living on spline segments (4 control points each)."""

    def __init__(self, model):
        self.model = model
        self.disc = model.disc

    def _assemble(self, blocks):  # blocks (S, 4, 4, 3, 3); the pattern is analysed at the first Hessian
        return self.disc.segment_assembler().assemble(blocks)


def _tangent_hessian_blocks(W1, Ha):
    """Element Hessian blocks from a 3x3 Hessian in the tangent a = W1 q: (S,4,4,3,3)."""
    return np.einsum("sgk,sgl,sgij->sklij", W1, W1, Ha, optimize=True)


class Stretching(_SegmentEffect):
    """Green-Lagrange stretching: eps = (|p'|^2 - |p0'|^2) / (2 |p0'|^2) at every Gauss point, dl = its rest arc
    length. Quartic in q; exact for finite displacements and rotation invariant.

    E = 0.5 EA [pointwise * sum eps^2 dl + (1 - pointwise) * sum_segments eps_mean^2 l0], eps_mean the segment's
    dl-weighted mean strain and l0 its rest length. A cubic segment cannot keep |p'| constant along a curve, so
    taking the whole energy pointwise (pointwise 1) asks for more stretch conditions than the yarn has DoFs and
    locks a nearly inextensible yarn (measured: a stiff catenary sagged 3.8 % short of it); the mean strain is one
    condition per segment, as many as the yarn has axial DoFs (0.003, the default: +0.31 %). A small pointwise
    share keeps the parametric speed inside a segment from drifting freely. Below 1, a yarn's end segment whose
    phantom end point is free takes two mean strains (see set_held).
    scale multiplies EA (e.g. to soften for relaxation). gauss: Gauss points per segment (default 4, as the mass
    matrix).
    hessian: "projected" (default; where the strain the transverse stiffness sees is negative it is dropped, so the
    iteration matrix is PSD) or "exact" (kept: Newton's convergence stays fast through a buckling fabric, e.g. the
    compressed wales of a course-direction tensile test, where the projected one crawls and steps get rejected)."""

    name = "stretching"

    def __init__(self, model, scale: float = 1.0, gauss: int = 4, hessian: str = "projected",
                 pointwise: float = 0.003):
        super().__init__(model)
        scale = nonneg(self.name, "scale", scale)
        if hessian not in ("projected", "exact"):
            raise ModelError(f"stretching: hessian must be 'projected' or 'exact', got {hessian!r}")
        beta = nonneg(self.name, "pointwise", pointwise)
        if beta > 1.0:
            raise MaterialError(f"stretching: pointwise is a fraction of the energy (0..1), got {pointwise!r}")
        self.exact = hessian == "exact"
        self.beta = float(beta)
        self.quad = qd = SegmentQuadrature.of(self.disc, gauss)
        self.EAdl = (scale * model.EA)[:, None] * qd.dl          # (S,G) N m
        a0 = qd.tangent(self.disc.rest_q)
        self.a0sq = np.einsum("sgd,sgd->sg", a0, a0)               # same arithmetic as strain(): eps(rest) = 0
        self.kS = self.EAdl / self.a0sq                            # (S,G) N m / (m/param)^2
        self._EAmean = (1.0 - self.beta) * scale * model.EA                 # (S,) N
        self.set_held(np.zeros(self.disc.n_points, bool))

    def set_held(self, held: np.ndarray):
        """Set the mean-strain groups from the points constraints hold (the Model calls this once its constraints
        are built). A segment has one mean strain; a yarn's end segment whose phantom end point is free has two,
        its Gauss points in two halves: that phantom is one more axial DoF than a single mean strain holds (with
        one, a free end has a near-zero-energy mode that a swinging yarn excites until Newton stalls), and a held
        phantom is one fewer (two would lock the end). Held means pinned or moved by a prescribed motion; a clamp's
        tangent row does not count (no shipped scene clamps a mean-strain yarn). A one-segment yarn with both ends
        free gets two mean strains, not three."""
        qd, d = self.quad, self.disc
        S, G = qd.dl.shape
        split = np.zeros(S, bool)
        if G > 1 and self.beta < 1.0:
            first = d.yarn_offsets[:-1]
            last = d.yarn_offsets[1:] - 1
            seg_first = np.searchsorted(d.seg_idx[:, 0], first)          # a yarn's first segment starts at it
            seg_last = np.searchsorted(d.seg_idx[:, 3], last)            # its last one ends at its last point
            split[seg_first[~held[first]]] = True
            split[seg_last[~held[last]]] = True
        half = np.arange(G) < (G + 1) // 2
        # (mask (S,G) or None for all points, weights of the group's dl-weighted mean (S,G), weights / a0sq, EA l (S,))
        self.groups = []
        for mask in (np.where(split[:, None], half[None, :], True), np.where(split[:, None], ~half[None, :], False)):
            if not mask.any():
                continue
            dl = qd.dl * mask
            l = dl.sum(axis=1)
            w = dl / np.where(l > 0, l, 1.0)[:, None]
            self.groups.append((None if mask.all() else mask.astype(float), w, w / self.a0sq, self._EAmean * l))

    def strain(self, q):
        a = self.quad.tangent(q)
        return a, 0.5 * (np.einsum("sgd,sgd->sg", a, a) - self.a0sq) / self.a0sq

    def _energy(self, eps):
        pointwise = 0.5 * float(np.sum(self.EAdl * eps * eps))
        if self.beta == 1.0:
            return pointwise
        out = self.beta * pointwise
        for _, w, _, EAl in self.groups:
            em = np.einsum("sg,sg->s", w, eps)
            out += 0.5 * float(np.sum(EAl * em * em))
        return out

    def _effective(self, eps):
        """dE/d(eps_g) / (EA dl_g): the strain each Gauss point's force and transverse stiffness see."""
        if self.beta == 1.0:
            return eps
        out = self.beta * eps
        for mask, w, _, _ in self.groups:
            em = (1.0 - self.beta) * np.einsum("sg,sg->s", w, eps)[:, None]
            out = out + (em if mask is None else mask * em)
        return out

    def energy(self, q, t=0.0):
        return self._energy(self.strain(q)[1])

    def evaluate(self, q, ctx, F):
        a, eps = self.strain(q)
        F -= self.quad.scatter(self.quad.W1, (self.kS * self._effective(eps))[..., None] * a, self.model.n_points)
        return self._energy(eps)

    def hessian(self, q, ctx, psd=False):
        a, eps = self.strain(q)
        e = self._effective(eps)
        if psd and (not self.exact or psd == "strict"):
            e = np.maximum(e, 0.0)
        aa = np.einsum("sgi,sgj->sgij", a, a) / self.a0sq[..., None, None]
        Ha = self.kS[..., None, None] * ((aa if self.beta == 1.0 else self.beta * aa) + e[..., None, None] * np.eye(3))
        blocks = _tangent_hessian_blocks(self.quad.W1, Ha)
        if self.beta < 1.0:
            # each mean strain's gradient per control point, c (S,4,3): its outer product couples the whole segment
            for _, _, w_a0sq, EAl in self.groups:
                c = np.einsum("sg,sgk,sgi->ski", w_a0sq, self.quad.W1, a, optimize=True)
                blocks += EAl[:, None, None, None, None] * np.einsum("ski,slj->sklij", c, c)
        return self._assemble(blocks)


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
        c = (model.EA * nonneg(self.name, "relaxation_time", relaxation_time) if relaxation_time is not None
             else np.full(self.disc.n_segments, nonneg(self.name, "coefficient", coefficient)))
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


# ---------------------------------------------------------------------------------------------- bending ---
def _skew(v):
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def _dot(x, y):
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]


def _cross(x, y):
    """np.cross for (..., 3) arrays, ~3x faster on the engine's (S, G, 3) arrays (no axis juggling)."""
    out = np.empty(np.broadcast_shapes(x.shape, y.shape), np.result_type(x, y))   # complex for the complex step
    x0, x1, x2, y0, y1, y2 = x[..., 0], x[..., 1], x[..., 2], y[..., 0], y[..., 1], y[..., 2]
    np.subtract(x1 * y2, x2 * y1, out=out[..., 0])
    np.subtract(x2 * y0, x0 * y2, out=out[..., 1])
    np.subtract(x0 * y1, x1 * y0, out=out[..., 2])
    return out


def transport(t0: np.ndarray, t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Parallel transport of v (perpendicular to the unit vector t0) to the unit vector t: the rotation about
    t0 x t that takes t0 to t, P v = c v + b x v + (b.v)/(1+c) b with b = t0 x t, c = t0 . t."""
    c = _dot(t0, t)
    b = _cross(t0, t)
    return c[..., None] * v + _cross(b, v) + (_dot(b, v) / (1.0 + c))[..., None] * b


class Bending(_SegmentEffect):
    """Bending of a naturally curved yarn: the curvature VECTOR against the rest curvature carried by a frame.

    At each Gauss point the curvature vector of the spline is u = (p' x p'') / |p'|^3 (1/m; curvature times binormal,
    independent of the parametrization speed and smooth wherever p' != 0, also where the yarn is straight or
    inflected). The energy compares it with the rest curvature vector k carried along with the yarn:

        E = sum_g 0.5 EI |u - k(t)|^2 dl_g,     k(t) = P(t_ref -> t) k_ref,

    where t = p'/|p'| and P is the parallel transport (the smallest rotation) from the tangent t_ref at the start of the
    step to t. (t_ref, k_ref) is per-Gauss-point state carried in State.aux: within a step E is a smooth function of q
    (P is smooth except at t = -t_ref, a half turn of the tangent in one step). Between steps the frame is transported
    to the new tangent (time-parallel transport); optionally (twist_relaxation: tau in s) it is then turned about the
    tangent towards the current curvature vector (a yarn whose twist relaxes; tau -> 0 is the free-twist limit of the
    old unsigned-curvature energy, whose loops can turn their plane at no cost). Without a twist degree of freedom the
    frame does not follow a spin of the yarn about its own tangent: that spin meets the bending stiffness (a twist-stiff
    yarn); rigid motions that do not spin any tangent (translations, rotations of a planar loop in its plane) cost
    nothing. At rest u = k, so the rest state is an equilibrium to round-off, and the rest curvature comes from the rest
    state.

    Why not the unsigned curvature (|u| - |k|)^2: it has a cone-shaped cusp where the yarn passes through zero
    curvature (its Hessian grows as 1/offset) and is blind to the curvature plane turning (near-null modes); this form
    has neither. Hessian (hessian: gauss_newton): J^T J with J = d(u - k)/dq (positive semi-definite everywhere,
    exact at rest);
    hessian: exact (the default) adds the residual term sum r_i d^2 r_i (indefinite where the yarn is bent away
    from its rest curvature: Newton converges fast through a deformed fabric, where Gauss-Newton's converges
    linearly, and the solver's fallback 2 projects it where it gives no descent direction or no step).
    With the mean-strain stretching (the default) a suddenly pulled fabric needs it (measured on a 10x10 swatch
    pulled from t = 0, 0.5 s: 6 rejected steps and 220 factorizations with gauss_newton, 0 and 19 with exact).
    With a straight rest shape (k = 0) this is the classic isotropic 0.5 EI |u|^2, exact for finite rotations.

    set (0..1, default 1): how much of the as-knitted curvature the yarn keeps as its own rest curvature, k_ref =
    set * u(rest). 1 is a yarn set in its knitted shape (the rest state is an equilibrium); 0 is a yarn whose natural
    shape is straight, held in its loops by the bindings (the rest state is then stressed: `knit_sim.relax` finds
    the fabric's relaxed shape)."""

    name = "bending"
    dissipative = False
    stateful = True            # carries (t_ref, k_ref) per Gauss point in State.aux

    def __init__(self, model, scale: float = 1.0, twist_relaxation: float | None = None, set: float = 1.0,
                 hessian: str = "exact"):
        super().__init__(model)
        scale = nonneg(self.name, "scale", scale)
        if hessian not in ("gauss_newton", "exact"):
            raise ModelError(f"bending: hessian must be 'gauss_newton' or 'exact', got {hessian!r}")
        self.exact = hessian == "exact"
        set_ = nonneg(self.name, "set", set)
        if set_ > 1.0:
            raise ModelError(f"bending: set must be in [0, 1] (the fraction of the knitted curvature kept), "
                             f"got {set!r}")
        # s; None: the frame only turns with the yarn (the rest curvature is carried rigidly: a yarn that resists
        # the curvature plane turning, as a twist-stiff yarn does); tau: it also relaxes towards the current one
        self.tau = None if twist_relaxation is None else nonneg(self.name, "twist_relaxation", twist_relaxation)
        self.aux_changes_energy = self.tau is not None   # transport alone leaves the step's last energy as it is
        d = self.disc
        self.quad = SegmentQuadrature.of(d, d.n_gauss)
        self.kB = (scale * model.EI)[:, None] * self.quad.dl                # (S,G) EI dl, N m^3
        a0, b0 = self._ab(d.rest_q)
        A0 = _dot(a0, a0)
        self.t0 = a0 / np.sqrt(A0)[..., None]
        self.u0 = set_ * _cross(a0, b0) / (A0 * np.sqrt(A0))[..., None]
        self.k0n = np.linalg.norm(self.u0, axis=-1)                            # |rest curvature| (1/m)
        for a in (self.t0, self.u0, self.k0n):
            a.setflags(write=False)

    # ----- frame state ------------------------------------------------------------------------------------------
    def rest_aux(self):
        return (self.t0, self.u0)

    def init_aux(self, q):
        """Frame for a state q that was not reached by stepping (a loaded or carried state): the rest curvature
        transported from the rest tangent to the current one."""
        a, _ = self._ab(q)
        t = a / np.linalg.norm(a, axis=-1)[..., None]
        return (t, self._orthonormal(transport(self.t0, t, self.u0), t))

    def _orthonormal(self, k, t):
        k = k - _dot(k, t)[..., None] * t
        n = np.linalg.norm(k, axis=-1)
        return k * np.where(n > 0, self.k0n / np.maximum(n, 1e-300), 0.0)[..., None]

    def update_aux(self, aux, q_old, q, dt):
        """After an accepted step to q: parallel-transport the frame to the new tangent (time-parallel transport, as
        discrete elastic rods carry their reference frame), then, with a twist relaxation time tau, turn it about
        the tangent towards the current curvature by the fraction (1 - exp(-dt/tau)), weighted down where the
        current curvature is too small to define a direction (inflection points).
        Measured: a segment's best-fit (Kabsch) rotation instead would follow rigid spins exactly, but it also
        reads part of every deformation as rotation, so the frame drifted with the number of steps (the default
        scene's solution at dt 0.005 s and 0.01 s differed by 80 % of its displacement); transport converges."""
        a, b = self._ab(q)
        A = _dot(a, a)
        t = a / np.sqrt(A)[..., None]
        k = self._orthonormal(transport(aux[0], t, aux[1]), t)
        if self.tau is None:
            return (t, k)
        u = _cross(a, b) / (A * np.sqrt(A))[..., None]
        un2 = _dot(u, u)
        phi = np.arctan2(_dot(_cross(k, u), t), _dot(k, u))
        frac = 1.0 if self.tau == 0 else 1.0 - np.exp(-dt / self.tau)
        w = frac * un2 / (un2 + (0.25 * self.k0n) ** 2 + 1e-300)
        ang = w * phi
        k = np.cos(ang)[..., None] * k + np.sin(ang)[..., None] * _cross(t, k)
        return (t, self._orthonormal(k, t))

    # ----- energy, force, Hessian -------------------------------------------------------------------------------
    def _ab(self, q):
        return self.quad.tangent(q), self.quad.second(q)

    def _residual(self, q, aux, ab=None):
        a, b = self._ab(q) if ab is None else ab
        A = _dot(a, a)
        sA = np.sqrt(A)
        t = a / sA[..., None]
        t0, v = aux
        c = _dot(t0, t)
        bb = _cross(t0, t)
        s = _dot(bb, v) / (1.0 + c)
        k = c[..., None] * v + _cross(bb, v) + s[..., None] * bb
        cab = _cross(a, b)
        iA15 = 1.0 / (A * sA)
        u = cab * iA15[..., None]
        return a, b, A, sA, t, t0, v, c, bb, s, cab, iA15, u - k

    def energy(self, q, t=0.0, aux=None):
        r = self._residual(q, aux or self.rest_aux())[-1]
        return 0.5 * float(np.sum(self.kB * _dot(r, r)))

    def evaluate(self, q, ctx, F):
        a, b, A, sA, t, t0, v, c, bb, s, cab, iA15, r = self._residual(q, self._aux(ctx))
        # d/da of u: (b x r)/|a|^3 - 3 a (cab.r)/|a|^5 ; of k through t: Jt^T D^T r ; d/db of u: (r x a)/|a|^3
        DTr = (t0 * _dot(v, r)[..., None] - _cross(t0, _cross(v, r))
               + self._ds(t0, v, c, bb) * _dot(bb, r)[..., None] - s[..., None] * _cross(t0, r))
        JtDTr = (DTr - t * _dot(t, DTr)[..., None]) / sA[..., None]
        ga = _cross(b, r) * iA15[..., None] - 3.0 * a * (_dot(cab, r) * iA15 / A)[..., None] - JtDTr
        gb = _cross(r, a) * iA15[..., None]
        kB = self.kB[..., None]
        F -= self.quad.scatter(self.quad.W12, np.concatenate([kB * ga, kB * gb], axis=1), self.model.n_points)
        return 0.5 * float(np.sum(self.kB * _dot(r, r)))

    @staticmethod
    def _ds(t0, v, c, bb):
        """d s / d t for s = (b.v)/(1+c), b = t0 x t, c = t0.t."""
        ic = 1.0 / (1.0 + c)
        return _cross(v, t0) * ic[..., None] - t0 * (_dot(bb, v) * ic * ic)[..., None]

    def jacobians(self, q, aux, ab=None):
        """J_a, J_b (S,G,3,3): d(u - k)/da and d(u - k)/db (at the tangents ab = (a, b) when given)."""
        a, b, A, sA, t, t0, v, c, bb, s, cab, iA15, r = self._residual(q, aux, ab)
        Ju_a = -_skew(b) * iA15[..., None, None] - 3.0 * np.einsum("sgi,sgj->sgij", cab, a) * (iA15 / A)[..., None, None]
        Ju_b = _skew(a) * iA15[..., None, None]
        S0 = _skew(t0)
        D = (np.einsum("sgi,sgj->sgij", v, t0) - np.matmul(_skew(v), S0)
             + np.einsum("sgi,sgj->sgij", bb, self._ds(t0, v, c, bb)) + s[..., None, None] * S0)
        Jt = (np.eye(3) - np.einsum("sgi,sgj->sgij", t, t)) / sA[..., None, None]
        return Ju_a - np.matmul(D, Jt), Ju_b

    def _residual_term(self, q, aux):
        """sum_i r_i d^2 r_i / dz dz (S,G,6,6), z = (a, b): the part of the exact Hessian Gauss-Newton leaves out
        (zero at rest). Complex-step derivatives of the analytic Jacobian (every operation in it is analytic: no
        abs, no norm), exact to round-off with 6 evaluations."""
        a, b = self._ab(q)
        r = self._residual(q, aux)[-1]
        h = 1e-30 * (np.sqrt(_dot(a, a)) + np.sqrt(_dot(b, b)))[..., None]     # per Gauss point, in their units
        T = np.empty(a.shape[:-1] + (6, 6))
        for col in range(6):
            da = np.zeros(a.shape, complex)
            db = np.zeros(b.shape, complex)
            (da if col < 3 else db)[..., col % 3] = 1j * h[..., 0]
            Ja, Jb = self.jacobians(q, aux, (a + da, b + db))
            d = np.concatenate([Ja, Jb], axis=-1).imag / h[..., None]           # d J / d z_col (S,G,3,6)
            T[..., :, col] = np.einsum("sgik,sgi->sgk", d, r)
        return 0.5 * (T + np.swapaxes(T, -1, -2))

    def hessian(self, q, ctx, psd=False):
        aux = self._aux(ctx)
        Ja, Jb = self.jacobians(q, aux)
        kB = self.kB[..., None, None]
        JaT = np.swapaxes(Ja, -1, -2)
        Haa, Hab, Hbb = kB * (JaT @ Ja), kB * (JaT @ Jb), kB * (np.swapaxes(Jb, -1, -2) @ Jb)
        if self.exact and psd != "strict":
            T = kB * self._residual_term(q, aux)
            Haa, Hab, Hbb = Haa + T[..., :3, :3], Hab + T[..., :3, 3:], Hbb + T[..., 3:, 3:]
        W1, W2 = self.quad.W1, self.quad.W2
        blocks = (np.einsum("sgk,sgl,sgij->sklij", W1, W1, Haa, optimize=True)
                  + np.einsum("sgk,sgl,sgij->sklij", W1, W2, Hab, optimize=True)
                  + np.einsum("sgk,sgl,sgji->sklij", W2, W1, Hab, optimize=True)
                  + np.einsum("sgk,sgl,sgij->sklij", W2, W2, Hbb, optimize=True))
        return self._assemble(blocks)

    def _aux(self, ctx):
        aux = getattr(ctx, "aux", None)
        return aux.get(self.name) if aux and self.name in aux else self.rest_aux()

    def curvature(self, q):
        a, b = self._ab(q)
        return np.linalg.norm(_cross(a, b), axis=-1) / np.linalg.norm(a, axis=-1) ** 3
