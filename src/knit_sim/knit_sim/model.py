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

from knit_spline import SplineBasis, catmull_rom, uniform_bspline

from .errors import ModelError
from .material import Material, Yarn


def gauss_legendre01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


def yarn_basis(yarn: Yarn) -> SplineBasis:
    return catmull_rom(yarn.tension) if yarn.basis == "catmull_rom" else uniform_bspline()


class SegmentQuadrature:
    """Basis tables of every segment at n Gauss points (all arrays read-only): W0/W1/W2 (S, G, 4) weights and their
    u-derivatives, a0n (S, G) rest |p'| and dl (S, G) rest arc length of each Gauss point (m). Effects pick the number
    of points their integrand needs (stretching uses fewer than the mass matrix: no locking)."""

    def __init__(self, disc: "Discretization", n: int):
        self.n = int(n)
        if self.n < 1:
            raise ModelError(f"a quadrature needs >= 1 Gauss point, got {n}")
        self._n_points = disc.n_points
        self._ops: dict[int, tuple] = {}
        u, w = gauss_legendre01(self.n)
        self.gauss_u, self.gauss_w = u, w
        self.seg_idx = disc.seg_idx
        W0, W1, W2 = [], [], []
        for k, y in enumerate(disc.yarns):
            b = yarn_basis(y)
            ns = y.points.shape[0] - 3
            for dst, d in ((W0, 0), (W1, 1), (W2, 2)):
                dst.append(np.broadcast_to(b.weights(u, d), (ns, self.n, 4)))
        self.W0, self.W1, self.W2 = (np.ascontiguousarray(np.concatenate(a)) for a in (W0, W1, W2))
        self.W12 = np.ascontiguousarray(np.concatenate([self.W1, self.W2], axis=1))
        a0 = self.tangent(disc.rest_q)
        self.a0 = a0
        self.a0n = np.linalg.norm(a0, axis=-1)
        scale = 1e-12 * max(1.0, float(np.abs(disc.rest_q).max()))
        if np.any(self.a0n <= scale):
            s, g = np.argwhere(self.a0n <= scale)[0]
            raise ModelError(f"degenerate rest tangent (zero length) in segment {s} (yarn {disc.seg_yarn[s]}),"
                             f" Gauss point {g}")
        self.dl = self.a0n * w
        for name in ("W0", "W1", "W2", "W12", "a0", "a0n", "dl"):
            getattr(self, name).setflags(write=False)

    @staticmethod
    def of(disc: "Discretization", n: int) -> "SegmentQuadrature":
        n = int(n)
        if n not in disc._quads:
            disc._quads[n] = SegmentQuadrature(disc, n)
        return disc._quads[n]

    def _operator(self, W):
        """(B, B^T) for one of this quadrature's weight tables W (S, G', 4): B (S G', N) sparse maps positions to
        the per-Gauss-point vectors, built once (a batched (S,G,4)@(S,4,3) matmul plus the fancy-index copy cost
        ~10x more per call than one sparse product with three columns)."""
        op = self._ops.get(id(W))
        if op is None:
            S, G, _ = W.shape
            rows = np.broadcast_to(np.arange(S * G).reshape(S, G, 1), W.shape)
            cols = np.broadcast_to(self.seg_idx[:, None, :], W.shape)
            B = sp.csr_matrix((W.ravel(), (rows.ravel(), cols.ravel())), shape=(S * G, self._n_points))
            op = self._ops[id(W)] = (B, B.T.tocsr(), W)      # W kept: its id stays valid
        return op

    def _own(self, W) -> bool:
        return any(W is t for t in (self.W0, self.W1, self.W2, self.W12))

    def _gather(self, q, W):
        if not self._own(W):
            return np.matmul(W, q[self.seg_idx])
        B = self._operator(W)[0]
        return (B @ q).reshape(W.shape[0], W.shape[1], q.shape[-1])

    def position(self, q):
        return self._gather(q, self.W0)

    def tangent(self, q):
        return self._gather(q, self.W1)

    def second(self, q):
        return self._gather(q, self.W2)

    def scatter(self, Wt: np.ndarray, g: np.ndarray, n_points: int) -> np.ndarray:
        """Generalized force from per-Gauss-point vectors: sum_g W[s,g,k] g[s,g,:] scattered to (N, 3)."""
        if self._own(Wt) and n_points == self._n_points:
            return self._operator(Wt)[1] @ g.reshape(-1, 3)
        from .assembly import scatter_points
        return scatter_points(self.seg_idx, np.matmul(np.swapaxes(Wt, 1, 2), g), n_points)


class Discretization:
    """Segment tables of all yarns, from the rest state (all arrays read-only after build).

    seg_idx (S, 4) global control points of each segment, seg_yarn (S,) its yarn; the default quadrature (n_gauss
    points, the mass matrix's) is exposed as W0/W1/W2, a0, a0n, dl (see SegmentQuadrature)."""

    def __init__(self, yarns: Sequence[Yarn], n_gauss: int = 4):
        if len(yarns) == 0:
            raise ModelError("a model needs at least one yarn")
        self.yarns = tuple(yarns)
        self.n_gauss = int(n_gauss)
        sizes = np.array([y.points.shape[0] for y in yarns])
        self.yarn_offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.n_points = int(self.yarn_offsets[-1])
        self.rest_q = np.vstack([y.points for y in yarns])
        ns = sizes - 3
        starts = np.repeat(self.yarn_offsets[:-1], ns) + (np.arange(ns.sum()) - np.repeat(np.cumsum(ns) - ns, ns))
        self.seg_idx = starts[:, None] + np.arange(4)
        self.seg_yarn = np.repeat(np.arange(len(yarns)), ns)
        self.n_segments = self.seg_idx.shape[0]
        for name in ("rest_q", "seg_idx", "seg_yarn", "yarn_offsets"):
            getattr(self, name).setflags(write=False)
        self._quads: dict[int, SegmentQuadrature] = {}
        self.quad = SegmentQuadrature.of(self, self.n_gauss)
        qd = self.quad
        self.gauss_u, self.gauss_w = qd.gauss_u, qd.gauss_w
        self.W0, self.W1, self.W2, self.W12 = qd.W0, qd.W1, qd.W2, qd.W12
        self.a0, self.a0n, self.dl = qd.a0, qd.a0n, qd.dl

    def position(self, q):
        return self.quad.position(q)

    def tangent(self, q):
        return self.quad.tangent(q)

    def second(self, q):
        return self.quad.second(q)

    def _gather(self, q, W):
        return self.quad._gather(q, W)

    def scatter(self, Wt: np.ndarray, g: np.ndarray) -> np.ndarray:
        return self.quad.scatter(Wt, g, self.n_points)

    def yarn_of_point(self) -> np.ndarray:
        return np.repeat(np.arange(len(self.yarns)), np.diff(self.yarn_offsets))

    def segment_assembler(self):
        """The sparse pattern of 4-point segment Hessian blocks (3N x 3N), analysed once and shared by every
        segment energy (stretching, bending, damping)."""
        if getattr(self, "_seg_asm", None) is None:
            from .assembly import SparseAssembler, block_pattern
            r, c = block_pattern(self.seg_idx)
            n3 = 3 * self.n_points
            self._seg_asm = SparseAssembler(r, c, (n3, n3))
        return self._seg_asm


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
    BDF2 (optional, ignored by one-step methods); aux holds the per-effect state of stateful effects (the bending
    frame), {effect name: tuple of arrays}; None = their rest values."""

    q: np.ndarray
    v: np.ndarray
    t: float = 0.0
    prev_q: Optional[np.ndarray] = None
    prev_v: Optional[np.ndarray] = None
    prev_dt: Optional[float] = None
    aux: Optional[dict] = None


@dataclass
class IntegratorOptions:
    """Newton and step-size control (lengths in m, times in s). Newton here is `knit_sim.newton`:
    - direction: Newton on the PSD (Gauss-Newton) Hessian, factored in the KKT matrix and REUSED across iterations and
      steps until the iteration contracts slower than `slow_ratio` or fails (then refreshed at the current iterate);
      `refresh: always` refactors every iteration (full Newton; the reference runs);
    - stopping test (scale-aware, Hairer-Wanner's for simplified Newton): the error estimate eta |dx| with
      eta = theta / (1 - theta) from the measured contraction theta is below rtol * |x - q0| + atol, both
      mass-weighted RMS over the yarn: relative to how far the step moves, so a 10 um sag and a 10 cm sag are judged
      alike;
    - line search: backtracking Armijo on the step's incremental potential (round-off-safe differences);
    - fallback order: refresh the Jacobian at the current iterate; then reject the step (Simulator halves dt)."""

    rtol: float = 1e-3               # relative Newton tolerance (of the step's displacement)
    atol: float = 1e-12              # m, absolute floor of the Newton test (round-off level of the positions)
    max_newton: int = 8              # Newton iterations per attempt
    refresh: str = "slow"            # "slow": refactor when theta > slow_ratio or on failure; "always"; "never"
    slow_ratio: float = 0.5          # contraction above which the reused Jacobian is refreshed
    max_line_search: int = 8
    energy_jump_rtol: float = 0.5    # reject a step whose total energy rises more than this (relative)
    dt_min: float = 1e-7             # step floor (s): below it the step fails with SimulationError
    max_rejections: int = 12         # consecutive rejected steps before SimulationError


INTEGRATORS = ("symplectic_euler", "implicit_euler", "bdf2", "implicit_midpoint")
REFRESH = ("slow", "always", "never")
_UNBUILT = object()


class Model:
    """Everything that does not change during a simulation: discretization, mass matrix, material, effects,
    the global linear constraint set and the integrator choice. Immutable after construction: solver data
    (factorizations, timers, counters) lives in `knit_sim.integrators.SolverData`, held by the Simulator.

    yarns: sequence of Yarn; material: Material or one per yarn; effects: sequence of specs, each a dict
    {"name": <registered name>, **params} or a (name, params) pair. Effects not named allocate nothing."""

    def __init__(self, yarns: Sequence[Yarn], material: Material | Sequence[Material], effects: Sequence = (),
                 integrator: str = "implicit_euler", options: Optional[IntegratorOptions] = None,
                 n_gauss: int = 4):
        from .effects import build_effect, ConstraintEffect

        if integrator not in INTEGRATORS:
            raise ModelError(f"unknown integrator {integrator!r}; choose one of {INTEGRATORS}")
        options = options or IntegratorOptions()
        if options.refresh not in REFRESH:
            raise ModelError(f"unknown refresh policy {options.refresh!r}; choose one of {REFRESH}")
        for k in ("rtol", "atol", "slow_ratio", "dt_min"):
            v = getattr(options, k)
            if not (np.isfinite(v) and v >= 0):
                raise ModelError(f"integrator option {k} must be finite and >= 0, got {v!r}")
        for k in ("max_newton", "max_line_search", "max_rejections"):
            if int(getattr(options, k)) < 1:
                raise ModelError(f"integrator option {k} must be >= 1, got {getattr(options, k)!r}")
        self.integrator = integrator
        self.options = options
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
        self.stateful = [e for e in self.effects if getattr(e, "stateful", False)]
        self._drop_implied_bindings()
        self.sliding = next((c for c in self.constraints if getattr(c, "slider", None) is not None), None)
        self._build_constraints()
        # a length scale for round-off allowances: positions far from the origin carry absolute round-off
        self.position_scale = max(1.0, float(np.abs(self.disc.rest_q).max()))

    # ----- constraints ---------------------------------------------------------------------------------
    def _build_constraints(self):
        blocks = [c.G for c in self.constraints]
        self.n_constraints = int(sum(b.shape[0] for b in blocks))
        if blocks:
            self.G = sp.vstack(blocks, format="csr")
        else:
            self.G = sp.csr_matrix((0, self.n_points))
        self.G3 = sp.kron(self.G, sp.identity(3), format="csr") if self.n_constraints else None
        self._elimination = _UNBUILT

    def elimination(self):
        """The constraints' elimination (knit_sim.elimination.Elimination), derived from G on first use (the
        step's solver needs it, a model that is only inspected does not); None where G allows none."""
        if self._elimination is _UNBUILT:
            from .elimination import build
            self._elimination = build(self.G)
        return self._elimination

    def _drop_implied_bindings(self):
        held = np.zeros(self.n_points, bool)
        for c in self.constraints:
            if c.name == "prescribed_motion":
                held[c.points] = True
            elif c.name == "pins":
                single = np.diff(c.G.indptr) == 1          # a pinned point (not a clamp's tangent row)
                held[c.G.indices[c.G.indptr[:-1][single]]] = True
        self.held = held                                  # points a pin or a prescribed motion moves
        if not held.any():
            return
        for i, c in enumerate(self.constraints):
            if c.name == "bindings" and c.G.shape[0]:
                G = c.G.tocsr()
                free = np.add.reduceat((~held[G.indices]).astype(np.int64), G.indptr[:-1])
                drop = (free == 0) & (np.diff(G.indptr) > 0)
                if drop.any():
                    self.constraints[i] = c.without_rows(drop)

    def rebound(self, old, new) -> "Model":
        """This model with constraint effect `old` replaced by `new` (sliding bindings): a shallow copy sharing
        discretization, mass matrix and effects; only the constraint matrix is rebuilt."""
        import copy
        m = copy.copy(self)
        m.constraints = [new if c is old else c for c in self.constraints]
        m.sliding = new if self.sliding is old else self.sliding
        m._build_constraints()
        return m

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

    # ----- state ---------------------------------------------------------------------------------------------
    def initial_state(self) -> State:
        return State(self.disc.rest_q.copy(), np.zeros_like(self.disc.rest_q), 0.0)

    def aux_of(self, state: State) -> dict:
        """Per-effect state of `state`, filled in (from its positions) where it is missing."""
        aux = dict(state.aux or {})
        for e in self.stateful:
            if e.name not in aux:
                aux[e.name] = e.rest_aux() if state.q is self.disc.rest_q else e.init_aux(state.q)
        return aux

    def advance_aux(self, aux: dict, q_old: np.ndarray, q: np.ndarray, dt: float) -> dict:
        return {e.name: e.update_aux(aux[e.name], q_old, q, dt) for e in self.stateful} if self.stateful else aux

    # ----- energies and forces ---------------------------------------------------------------------------
    def kinetic_energy(self, v: np.ndarray) -> float:
        """0.5 v^T M v summed over x, y, z (J)."""
        return 0.5 * float(np.sum(v * self.mass.dot(v)))

    def potential_energies(self, q: np.ndarray, t: float = 0.0, aux: Optional[dict] = None) -> dict[str, float]:
        """Stored potential energy per effect (J); dissipative effects report 0. Gravity and loads are measured from
        the rest positions (translation invariant)."""
        out = {}
        for e in self.effects:
            out[e.name] = float(e.energy(q, t, aux.get(e.name)) if getattr(e, "stateful", False) and aux
                                else e.energy(q, t))
        return out

    def total_energy(self, state: State) -> float:
        return self.kinetic_energy(state.v) + sum(self.potential_energies(state.q, state.t, state.aux).values())

    def evaluate(self, q: np.ndarray, ctx, timers: Optional[dict] = None) -> tuple[float, np.ndarray, dict]:
        """Sum of effect contributions at q: (Phi-part, generalized force F (N,3) in N, per-effect Phi-part).
        Wall time per effect is accumulated into `timers` when given."""
        F = np.zeros_like(q)
        total, parts = 0.0, {}
        for e in self.effects:
            t0 = time.perf_counter()
            val = e.evaluate(q, ctx, F)
            if timers is not None:
                timers[e.name] = timers.get(e.name, 0.0) + time.perf_counter() - t0
            parts[e.name] = val
            total += val
        return total, F, parts

    def hessian(self, q: np.ndarray, ctx, psd: bool = False, timers: Optional[dict] = None) -> sp.csr_matrix:
        """Hessian (3N x 3N, interleaved DoFs) of the summed Phi-parts, i.e. -dF/dq (+ dissipation terms)."""
        n3 = 3 * self.n_points
        H = sp.csr_matrix((n3, n3))
        for e in self.effects:
            t0 = time.perf_counter()
            h = e.hessian(q, ctx, psd)
            if timers is not None:
                timers[e.name] = timers.get(e.name, 0.0) + time.perf_counter() - t0
            if h is not None:
                H = H + h
        return H.tocsr()

    def force(self, q: np.ndarray, v: np.ndarray, t: float = 0.0, aux: Optional[dict] = None) -> np.ndarray:
        """Generalized force Q(q, v, t) (N, 3) with explicit velocities."""
        from .effects import StepContext
        return self.evaluate(q, StepContext.explicit(t, v, aux))[1]

