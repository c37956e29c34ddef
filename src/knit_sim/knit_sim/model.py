"""Model (immutable, built once) and State (q, v, t) of the DMS engine -- the mjModel / mjData split.

The discretization (segments, quadrature, mass) is knit_sim.discretization; the effects are knit_sim.effects.
Positions q are (N, 3) arrays in m, velocities (N, 3) in m/s.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import scipy.sparse as sp

from .discretization import Discretization, MassMatrix
from .effects import ConstraintEffect, StepContext, build_effect
from .effects.constraints import drop_implied_bindings
from .errors import ModelError
from .material import Material, Yarn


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
    - fallback order: restart from the better of the predictor and the step's start when the first iteration
      mispredicts; refresh the Jacobian at the current iterate; then reject the step (Simulator halves dt)."""

    rtol: float = 1e-3               # relative Newton tolerance (of the step's displacement), at most RTOL_MAX
    atol: float = 1e-12              # m, absolute floor of the Newton test (round-off level of the positions)
    max_newton: int = 8              # Newton iterations per attempt
    refresh: str = "slow"            # "slow": refactor when theta > slow_ratio or on failure; "always"; "never"
    slow_ratio: float = 0.5          # contraction above which the reused Jacobian is refreshed
    max_line_search: int = 8
    energy_jump_rtol: float = 0.5    # reject a step whose total energy rises more than this (relative)
    dt_min: float = 1e-7             # step floor (s): below it the step fails with SimulationError
    max_rejections: int = 12         # consecutive rejected steps before SimulationError


# The loosest relative Newton tolerance accepted. At rtol 0.1 a pulled 10x10 jersey diverged under BDF2 and
# implicit Euler at every dt (RMS error 2e4 ... 1e51 x its displacement) without one rejected step: the test is
# relative to what the step moves, so an error that grows the displacement loosens its own tolerance. 1e-2 held
# in every case of `knit bench accuracy`.
RTOL_MAX = 1e-2

INTEGRATORS = ("symplectic_euler", "implicit_euler", "bdf2", "implicit_midpoint")
REFRESH = ("slow", "always", "never")
_UNBUILT = object()


def check_integrator(name: str) -> None:
    """The one check of an integrator name (the Model's, and a scene's at load time)."""
    if name not in INTEGRATORS:
        raise ModelError(f"unknown integrator {name!r}; choose one of {INTEGRATORS}")


def check_options(options: IntegratorOptions) -> None:
    """The one check of integrator options (the Model's, and a scene's at load time): ModelError naming the option."""
    if options.refresh not in REFRESH:
        raise ModelError(f"unknown refresh policy {options.refresh!r}; choose one of {REFRESH}")
    for k in ("rtol", "atol", "slow_ratio", "dt_min"):
        v = getattr(options, k)
        if not (np.isfinite(v) and v >= 0):
            raise ModelError(f"integrator option {k} must be finite and >= 0, got {v!r}")
    if options.rtol > RTOL_MAX:
        raise ModelError(f"integrator option rtol must be <= {RTOL_MAX:g}, got {options.rtol!r}: a looser relative "
                         "Newton tolerance lets a diverging step loosen its own test (see knit bench accuracy)")
    for k in ("max_newton", "max_line_search", "max_rejections"):
        if int(getattr(options, k)) < 1:
            raise ModelError(f"integrator option {k} must be >= 1, got {getattr(options, k)!r}")


class Model:
    """Everything that does not change during a simulation: discretization, mass matrix, material, effects,
    the global linear constraint set and the integrator choice. Immutable after construction: solver data
    (factorizations, timers, counters) lives in `knit_sim.integrators.SolverData`, held by the Simulator.

    yarns: sequence of Yarn; material: Material or one per yarn; effects: sequence of specs, each a dict
    {"name": <registered name>, **params} or a (name, params) pair. Effects not named allocate nothing."""

    def __init__(self, yarns: Sequence[Yarn], material: Material | Sequence[Material], effects: Sequence = (),
                 integrator: str = "implicit_euler", options: Optional[IntegratorOptions] = None,
                 n_gauss: int = 4):
        options = options or IntegratorOptions()
        check_integrator(integrator)
        check_options(options)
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
        self.held, self.constraints = drop_implied_bindings(self.constraints, self.n_points)
        for e in self.effects:              # effects whose energy depends on which points are held (stretching)
            if hasattr(e, "set_held"):
                e.set_held(self.held)
        self.sliding = next((c for c in self.constraints if getattr(c, "slider", None) is not None), None)
        # an effect keeps an indefinite Hessian (Newton's projection fallback applies)
        self.exact_hessian = any(getattr(e, "exact", False) for e in self.effects)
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
        return self.evaluate(q, StepContext.explicit(t, v, aux))[1]
