"""Model (immutable, built once) and State (q, v, t) of the DMS engine -- the mjModel / mjData split.

Discretization: yarn y has n_y control points and n_y - 3 spline segments; all segments of all yarns are
stacked, and every per-segment quantity is an array over (segment, Gauss point), so energies, forces and
Jacobians are evaluated for all segments at once. Positions q are (N, 3) arrays in m, velocities (N, 3) in m/s.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .errors import ModelError
from .material import Material, Yarn
from .spline import SplineBasis, catmull_rom, uniform_bspline


def gauss_legendre01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


def yarn_basis(yarn: Yarn) -> SplineBasis:
    return catmull_rom(yarn.tension) if yarn.basis == "catmull_rom" else uniform_bspline()


class Discretization:
    """Segment / Gauss-point tables of all yarns, from the rest state (all arrays read-only after build).

    seg_idx (S, 4) global control points of each segment; W0/W1/W2 (S, G, 4) basis weights and their
    u-derivatives at the Gauss points; a0 (S, G, 3) rest tangent dp/du (m); dl (S, G) rest arc length per
    Gauss point = |a0| * w_g (m), so sum(dl) is the total rest length of the splines.
    """

    def __init__(self, yarns: Sequence[Yarn], n_gauss: int = 4):
        if len(yarns) == 0:
            raise ModelError("a model needs at least one yarn")
        self.yarns = tuple(yarns)
        self.n_gauss = int(n_gauss)
        u, w = gauss_legendre01(self.n_gauss)
        self.gauss_u, self.gauss_w = u, w
        sizes = np.array([y.points.shape[0] for y in yarns])
        self.yarn_offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.n_points = int(self.yarn_offsets[-1])
        self.rest_q = np.vstack([y.points for y in yarns])
        seg_idx, seg_yarn, W0, W1, W2 = [], [], [], [], []
        for k, y in enumerate(yarns):
            b = yarn_basis(y)
            ns = y.points.shape[0] - 3
            seg_idx.append(self.yarn_offsets[k] + np.arange(ns)[:, None] + np.arange(4))
            seg_yarn.append(np.full(ns, k))
            for dst, d in ((W0, 0), (W1, 1), (W2, 2)):
                dst.append(np.broadcast_to(b.weights(u, d), (ns, self.n_gauss, 4)))
        self.seg_idx = np.vstack(seg_idx)
        self.seg_yarn = np.concatenate(seg_yarn)
        self.W0, self.W1, self.W2 = (np.ascontiguousarray(np.concatenate(a)) for a in (W0, W1, W2))
        # stacked [W1; W2] (S, 2G, 4) and transposes: one batched matmul gathers p' and p'' / scatters forces
        self.W12 = np.ascontiguousarray(np.concatenate([self.W1, self.W2], axis=1))
        self.W12T = np.ascontiguousarray(self.W12.transpose(0, 2, 1))
        self.W1T = np.ascontiguousarray(self.W1.transpose(0, 2, 1))
        self.n_segments = self.seg_idx.shape[0]
        self.a0 = self.tangent(self.rest_q)
        self.b0 = self.second(self.rest_q)
        a0n = np.linalg.norm(self.a0, axis=-1)
        if np.any(a0n <= 1e-12 * max(1.0, float(np.abs(self.rest_q).max()))):
            s, g = np.argwhere(a0n <= 1e-12 * max(1.0, float(np.abs(self.rest_q).max())))[0]
            raise ModelError(f"degenerate rest tangent (zero length) in segment {s} (yarn {self.seg_yarn[s]}),"
                             f" Gauss point {g}")
        self.a0n = a0n
        self.dl = a0n * w
        for name in ("rest_q", "seg_idx", "seg_yarn", "W0", "W1", "W2", "a0", "b0", "a0n", "dl", "yarn_offsets"):
            getattr(self, name).setflags(write=False)

    def _gather(self, q: np.ndarray, W: np.ndarray) -> np.ndarray:
        return np.matmul(W, q[self.seg_idx])       # (S,G,4) @ (S,4,3), batched BLAS

    def position(self, q):
        return self._gather(q, self.W0)

    def tangent(self, q):
        return self._gather(q, self.W1)

    def second(self, q):
        return self._gather(q, self.W2)

    def scatter(self, Wt: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Generalized force from per-Gauss-point vectors: sum_g W[s,g,k] g[s,g,:] scattered to (N, 3)."""
        from .assembly import scatter_points
        WT = self.W1T if Wt is self.W1 else np.swapaxes(Wt, 1, 2)
        return scatter_points(self.seg_idx, np.matmul(WT, g), self.n_points)

    def yarn_of_point(self) -> np.ndarray:
        return np.repeat(np.arange(len(self.yarns)), np.diff(self.yarn_offsets))


class MassMatrix:
    """Consistent mass matrix M_il = sum_j int rho_j(u) b_l b_i du (kg), rho_j(u) = lambda |p0'(u)| the density per
    unit PARAMETER (constant in time, so M is constant). Gauss quadrature over all segments at once.
    Stored as one symmetric banded matrix (bandwidth 3: yarns are concatenated, segments never cross yarns),
    Cholesky-factored once; the same factor serves x, y and z. Never lumped (the end row sums are negative)."""

    def __init__(self, disc: Discretization, weight_per_segment: np.ndarray):
        N = disc.n_points
        # element matrices (S, 4, 4): sum_g w_s dl_sg W0[k] W0[l]
        Me = np.einsum("sg,sgk,sgl->skl", weight_per_segment[:, None] * disc.dl, disc.W0, disc.W0)
        self.element = Me
        k, l = np.triu_indices(4)
        i = disc.seg_idx[:, k]
        j = disc.seg_idx[:, l]
        ab = np.bincount(((3 + i - j) * N + j).ravel(), weights=Me[:, k, l].ravel(), minlength=4 * N)
        self.banded = ab.reshape(4, N)
        rows = np.broadcast_to(disc.seg_idx[:, :, None], Me.shape).ravel()
        cols = np.broadcast_to(disc.seg_idx[:, None, :], Me.shape).ravel()
        self.csr = sp.csr_matrix((Me.ravel(), (rows, cols)), shape=(N, N))
        self.csr.sum_duplicates()
        try:
            self.chol = sla.cholesky_banded(self.banded, lower=False)
        except np.linalg.LinAlgError as exc:
            raise ModelError(f"mass matrix is not positive definite: {exc}") from None
        self.row_sum = np.asarray(self.csr.sum(axis=1)).ravel()   # kg, exact gravity weights (sum_i b_i = 1)
        self.total = float(self.row_sum.sum())

    def solve(self, b: np.ndarray) -> np.ndarray:
        """M^-1 b for b of shape (N,) or (N, 3): one banded factor, three right-hand sides."""
        return sla.cho_solve_banded((self.chol, False), b, check_finite=False)

    def dot(self, x: np.ndarray) -> np.ndarray:
        return self.csr @ x

    def kron3(self) -> sp.csr_matrix:
        """M (x) I3 in interleaved DoF ordering (3*i + axis)."""
        return sp.kron(self.csr, sp.identity(3), format="csr")


@dataclass(frozen=True)
class State:
    """Mutable-by-replacement simulation state: q (N,3) m, v (N,3) m/s, t s. prev_* hold the previous step for
    multistep methods (BDF2); they are optional and ignored by one-step methods."""

    q: np.ndarray
    v: np.ndarray
    t: float = 0.0
    prev_q: Optional[np.ndarray] = None
    prev_v: Optional[np.ndarray] = None
    prev_dt: Optional[float] = None


@dataclass
class IntegratorOptions:
    """Newton / adaptivity settings (lengths in m, times in s)."""

    newton_tol: float = 1e-9         # converged when the mass-weighted RMS Newton increment is below this (m)
    newton_accept: float = 1e-7      # after the iteration budget, accept a step whose last increment is below
    max_newton: int = 12
    jacobian: str = "rest"          # "rest": constant-stiffness Jacobian, refreshed only on slow convergence;
                                     # "newton": exact (PSD-projected) Jacobian refactorized every iteration
    slow_ratio: float = 0.5          # refresh the Jacobian when |dq_k| / |dq_k-1| exceeds this
    bdf2_start: str = "extrapolate"  # BDF2 start / step change: "extrapolate" (Taylor history, same Jacobian)
                                     # or "implicit_euler" (one IE step: a second factorization, h_e = h)
    fused_first_step: bool = True    # first Newton step from the predictor with the projection in the same solve
    anderson: int = 0                # > 0: Anderson acceleration of the constant-Jacobian iteration, memory size
    merit_noise: float = 1e-12       # relative round-off allowance of the line search's Phi comparison
    refresh: bool = True             # False: never refactor within a run (keep the rest Jacobian)
    robust_refresh: bool = False     # refresh the Jacobian with the robust (isotropic) bending stiffness
    robust_rest_jacobian: bool = False  # build the rest Jacobian with the robust (isotropic) bending stiffness
    max_line_search: int = 8
    energy_jump_rtol: float = 0.5    # reject a step whose total energy rises more than this (relative)
    dt_min: float = 1e-9             # step floor (s)


INTEGRATORS = ("symplectic_euler", "implicit_euler", "bdf2", "implicit_midpoint")


class Model:
    """Everything that does not change during a simulation: discretization, mass matrix, material, effects,
    the global linear constraint set and the integrator choice.

    yarns: sequence of Yarn; material: Material or one per yarn; effects: sequence of specs, each a dict
    {"name": <registered name>, **params} or a (name, params) pair. Effects not named allocate nothing."""

    def __init__(self, yarns: Sequence[Yarn], material: Material | Sequence[Material], effects: Sequence = (),
                 integrator: str = "implicit_euler", options: Optional[IntegratorOptions] = None,
                 n_gauss: int = 4):
        from .effects import build_effect, ConstraintEffect

        self.disc = Discretization(yarns, n_gauss)
        mats = [material] * len(yarns) if isinstance(material, Material) else list(material)
        if len(mats) != len(yarns):
            raise ModelError(f"got {len(mats)} materials for {len(yarns)} yarns")
        for m in mats:
            if not isinstance(m, Material):
                raise ModelError(f"material must be a Material, got {type(m).__name__}")
        self.materials = tuple(mats)
        ea_ei = np.array([m.stiffness(y.radius) for m, y in zip(mats, yarns)])
        sy = self.disc.seg_yarn
        self.EA = ea_ei[sy, 0]                       # (S,) N
        self.EI = ea_ei[sy, 1]                       # (S,) N m^2
        self.radius = np.array([y.radius for y in yarns])[sy]
        self.lam = np.array([y.linear_density for y in yarns])[sy]
        self.mass = MassMatrix(self.disc, self.lam)
        self.gram = None                             # length-weighted Gram matrix, built by air drag on demand
        if integrator not in INTEGRATORS:
            raise ModelError(f"unknown integrator {integrator!r}; choose one of {INTEGRATORS}")
        self.integrator = integrator
        self.options = options or IntegratorOptions()
        if self.options.jacobian not in ("rest", "newton"):
            raise ModelError(f"unknown jacobian mode {self.options.jacobian!r}")
        if self.options.bdf2_start not in ("extrapolate", "implicit_euler"):
            raise ModelError(f"unknown bdf2_start {self.options.bdf2_start!r}")
        self.n_points = self.disc.n_points
        self.effects = []
        self.constraints = []
        for spec in effects:
            eff = build_effect(self, spec)
            (self.constraints if isinstance(eff, ConstraintEffect) else self.effects).append(eff)
        names = [e.name for e in self.effects + self.constraints]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(f"effect(s) listed twice: {sorted(dup)}")
        self._build_constraints()
        # mutable derived data (factorization cache, timers): never part of the physics
        self.cache: dict[Any, Any] = {}
        self.timers: dict[str, float] = {e.name: 0.0 for e in self.effects + self.constraints}
        self.timers.update({"linear_solve": 0.0, "factorization": 0.0})
        self.counters: dict[str, int] = {"factorizations": 0, "solves": 0, "force_evaluations": 0}

    # ----- constraints ---------------------------------------------------------------------------------
    def _build_constraints(self):
        blocks = [c.G for c in self.constraints]
        self.n_constraints = int(sum(b.shape[0] for b in blocks))
        if blocks:
            self.G = sp.vstack(blocks, format="csr")
        else:
            self.G = sp.csr_matrix((0, self.n_points))
        self.G3 = sp.kron(self.G, sp.identity(3), format="csr") if self.n_constraints else None

    def constraint_target(self, t: float) -> np.ndarray:
        """c(t) (m, 3): the right-hand side of G q = c(t)."""
        if not self.constraints:
            return np.zeros((0, 3))
        return np.vstack([c.target(t) for c in self.constraints])

    def constraint_residual(self, q: np.ndarray, t: float) -> float:
        """max |G q - c(t)| (m)."""
        if not self.n_constraints:
            return 0.0
        return float(np.abs(self.G @ q - self.constraint_target(t)).max())

    # ----- energies and forces ---------------------------------------------------------------------------
    def initial_state(self) -> State:
        return State(self.disc.rest_q.copy(), np.zeros_like(self.disc.rest_q), 0.0)

    def kinetic_energy(self, v: np.ndarray) -> float:
        """0.5 v^T M v summed over x, y, z (J)."""
        return 0.5 * float(np.sum(v * self.mass.dot(v)))

    def potential_energies(self, q: np.ndarray, t: float = 0.0) -> dict[str, float]:
        """Stored potential energy per effect (J); dissipative effects report 0."""
        return {e.name: float(e.energy(q, t)) for e in self.effects}

    def total_energy(self, state: State) -> float:
        return self.kinetic_energy(state.v) + sum(self.potential_energies(state.q, state.t).values())

    def evaluate(self, q: np.ndarray, ctx) -> tuple[float, np.ndarray, dict]:
        """Sum of effect contributions at q: (Phi-part, generalized force F (N,3) in N, per-effect Phi-part).
        Wall time per effect is accumulated into self.timers."""
        F = np.zeros_like(q)
        total, parts = 0.0, {}
        for e in self.effects:
            t0 = time.perf_counter()
            val = e.evaluate(q, ctx, F)
            self.timers[e.name] += time.perf_counter() - t0
            parts[e.name] = val
            total += val
        self.counters["force_evaluations"] += 1
        return total, F, parts

    def hessian(self, q: np.ndarray, ctx, psd: bool = False) -> sp.csr_matrix:
        """Hessian (3N x 3N, interleaved DoFs) of the summed Phi-parts, i.e. -dF/dq (+ dissipation terms)."""
        n3 = 3 * self.n_points
        H = sp.csr_matrix((n3, n3))
        for e in self.effects:
            t0 = time.perf_counter()
            h = e.hessian(q, ctx, psd)
            self.timers[e.name] += time.perf_counter() - t0
            if h is not None:
                H = H + h
        return H.tocsr()

    def force(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Generalized force Q(q, v, t) (N, 3) with explicit velocities."""
        from .effects import StepContext
        return self.evaluate(q, StepContext.explicit(t, v))[1]


def build_model(yarns, material, effects=(), integrator="implicit_euler", **kw) -> Model:
    return Model(yarns, material, effects, integrator, **kw)
