"""Time integrators behind one pure interface: step(model, state, dt, data) -> (new_state, StepInfo).

`data` (knit_sim.newton.SolverData) is the mutable solver side: factorizations and timers; the Model is never
written to. Methods:
- symplectic_euler: v1 = v0 + h M^-1 (Q(q0, v0) + G^T mu), q1 = q0 + h v1 with G q1 = c(t1) exactly (per-axis mass
  KKT, constant, factored once).
- implicit_euler, bdf2, implicit_midpoint: each step minimizes one incremental potential
      Phi(x) = 0.5 (x - xhat)^T M (x - xhat) + h_e^2 P(x)  subject to G x = c
  with knit_sim.newton (IE: h_e = h, xhat = q0 + h v0; midpoint: x = q_1/2, h_e = h/2, xhat = q0 + h_e v0;
  BDF2: the variable-step formula, omega = h / h_prev, alpha = ((1+omega)^2 q0 - omega^2 q_-1) / (1 + 2 omega),
  h_e = h (1+omega) / (1+2 omega), xhat = alpha + h_e (same combination of v0, v_-1): a step-size change needs
  no restart). BDF2's first step (and the first after an edit without history) starts from the exact history
  (q0, v = 0) when the state is at rest and unloaded (a fresh start), so it uses the factor it keeps using; else it
  is implicit Euler (through the Simulator's start ladder, see Simulator): a history extrapolated with the
  acceleration a0 is exact to O(h^3) but a0 of a pinned, stiff yarn in a state that was not reached by stepping (an
  edit, a reset) is dominated by its stiffest, lightest modes and ruins the predictor. A step over 1 + sqrt(2)
  times its predecessor (variable-step BDF2's zero-stability bound) is an implicit Euler step too.
Constraints are enforced at the position level in every step (linear: exact), so there is no drift to control.
After each accepted step the stateful effects (the bending frame) advance their State.aux.
"""
from __future__ import annotations

import dataclasses
import time
import weakref
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .effects import StepContext
from .errors import ModelError, SimulationError
from .model import Model, State
from .newton import NewtonReport, SolverData, minimize


@dataclass
class StepInfo:
    ok: bool
    dt: float
    reason: str = ""
    newton_iterations: int = 0
    line_search_cuts: int = 0
    jacobian_refreshes: int = 0
    constraint_residual: float = 0.0
    kinetic_energy: float = float("nan")
    potential_energy: dict = field(default_factory=dict)
    method: str = ""
    increments: list = field(default_factory=list)   # mass-weighted RMS Newton increments (m)
    wall: float = 0.0                                 # s
    interrupted: bool = False                         # given up on request (SolverData.interrupt), not failed

    @property
    def total_energy(self) -> float:
        return self.kinetic_energy + sum(self.potential_energy.values())


def project(model: Model, q: np.ndarray, c: np.ndarray, data: Optional[SolverData] = None) -> np.ndarray:
    """Mass-metric projection of q onto G q = c (exact for linear constraints)."""
    if not model.n_constraints:
        return q
    r = c - model.G @ q
    if np.abs(r).max() == 0.0:
        return q
    data = data or SolverData(model)
    lu, s = data.mass_kkt()
    n = model.n_points
    return q + data.solve(lu, np.vstack([np.zeros((n, 3)), s * r]))[:n]


def constrained_acceleration(model: Model, data: SolverData, F: np.ndarray) -> np.ndarray:
    """a = M^-1 (F + G^T lambda) with G a = 0: the acceleration the constraints allow (m/s^2)."""
    if not model.n_constraints:
        return model.mass.solve(F)
    lu, s = data.mass_kkt()
    n = model.n_points
    return data.solve(lu, np.vstack([F, np.zeros((model.n_constraints, 3))]))[:n]


def stable_dt(model: Model, data: SolverData) -> float:
    """Explicit stability limit 2 / omega_max (s), omega_max^2 the largest eigenvalue of M^-1 K at the rest state
    (power iteration on the constrained operator, 60 mass-KKT solves; K includes every effect's stiffness). Cached in the solver data."""
    if data.stable_dt is None:
        q = model.disc.rest_q
        K = model.hessian(q, StepContext.explicit(0.0, np.zeros_like(q), model.aux_of(model.initial_state())))
        x = np.random.default_rng(0).standard_normal(q.shape)
        lam = 0.0
        for _ in range(60):
            y = constrained_acceleration(model, data, (K @ x.ravel()).reshape(q.shape))
            lam = float(np.sqrt(np.sum(y * y) / max(np.sum(x * x), 1e-300)))
            x = y / max(np.sqrt(np.sum(y * y)), 1e-300)
        data.stable_dt = 2.0 / np.sqrt(1.1 * lam) if lam > 0 else np.inf   # 1.1: power iteration undershoots
    return data.stable_dt


def at_rest_unloaded(model: Model, state: State, aux: Optional[dict] = None) -> bool:
    """True when nothing moves and the net force is round-off, not a load (one force evaluation): a fresh start,
    e.g. the gravity ramp beginning at 0."""
    if np.any(state.v):
        return False
    F0 = model.evaluate(state.q, StepContext.explicit(state.t, state.v, model.aux_of(state) if aux is None else aux))[1]
    return bool(np.abs(F0).max() <= 1e-9 * 9.81 * model.mass.total)


def _symplectic_euler(model: Model, data: SolverData, state: State, h: float, aux: dict):
    limit = stable_dt(model, data)
    if h > limit:
        raise ModelError(f"dt {h:.3g} s exceeds the explicit stability limit {limit:.3g} s of symplectic_euler "
                         f"(2/omega_max of this model); use an implicit integrator or a smaller dt "
                         f"(Simulator sub-steps automatically)")
    q0, v0, t0 = state.q, state.v, state.t
    _, F, _ = model.evaluate(q0, StepContext.explicit(t0, v0, aux), data.timers)
    n = model.n_points
    if model.n_constraints:
        lu, s = data.mass_kkt()
        c1 = model.constraint_target(t0 + h)
        rhs = np.vstack([model.mass.dot(v0) + h * F, s * (c1 - model.G @ q0) / h])
        v1 = data.solve(lu, rhs)[:n]
    else:
        v1 = v0 + h * model.mass.solve(F)
    q1 = q0 + h * v1
    return State(q1, v1, t0 + h, aux=model.advance_aux(aux, q0, q1, h)), StepInfo(True, h, method="symplectic_euler")


def _implicit(model: Model, data: SolverData, state: State, h: float, method: str, aux: dict):
    q0, v0, t0 = state.q, state.v, state.t
    info = StepInfo(False, h, method=method)
    c = model.constraint_target(t0 + h)
    qm = vm = hm = None
    if method == "bdf2" and (state.prev_q is None or state.prev_dt is None):
        if at_rest_unloaded(model, state, aux):
            # at rest and unloaded (a fresh start: the gravity ramp begins at 0): the history (q0, 0) is exact, and
            # BDF2 starts at once with the factor it keeps using
            qm, vm, hm = q0, state.v, h
            info.method = "bdf2(start: at rest)"
        else:
            method = info.method = "bdf2(start: implicit_euler)"
    elif method == "bdf2" and h > BDF2_MAX_RATIO * state.prev_dt:
        # variable-step BDF2 is zero-stable only for step ratios below 1 + sqrt(2) (Grigorieff): a step that long
        # after a short one (a frame boundary cut the last step short) is an implicit Euler step
        method = info.method = "bdf2(step ratio: implicit_euler)"
    elif method == "bdf2":
        qm, vm, hm = state.prev_q, state.prev_v, state.prev_dt
    if method == "bdf2":
        w = h / hm
        a1, a2, den = (1 + w) ** 2, w * w, 1 + 2 * w
        h_e = h * (1 + w) / den
        alpha = (a1 * q0 - a2 * qm) / den
        xhat = alpha + h_e * (a1 * v0 - a2 * vm) / den
        t_eval = t0 + h
    elif method == "implicit_midpoint":
        h_e, alpha = 0.5 * h, q0
        xhat, t_eval = q0 + h_e * v0, t0 + 0.5 * h
        if model.n_constraints:
            c = 0.5 * (c + model.G @ q0)
    else:   # implicit Euler
        h_e, alpha = h, q0
        xhat, t_eval = q0 + h * v0, t0 + h
    ctx = StepContext.implicit_step(t_eval, alpha, h_e, aux)
    rep = NewtonReport()
    # implicit midpoint conserves energy along its own solution branch only: a restart from q0 can land Newton on
    # another stationary point of its Phi (measured: a stiff yarn swinging at dt 0.05 s gained 1.6x its weight
    # scale of energy in 1 s, where without it the step fails and is halved)
    x, parts = minimize(model, data, ctx, xhat, q0, c, rep, restart=method != "implicit_midpoint")
    info.newton_iterations, info.line_search_cuts = rep.iterations, rep.line_search_cuts
    info.jacobian_refreshes, info.increments = rep.refreshes, rep.increments
    info.interrupted = rep.interrupted
    if x is None:
        info.reason = rep.reason
        return state, info
    if method == "implicit_midpoint":
        q1 = 2.0 * x - q0
        v1 = 2.0 * (x - q0) / h_e - v0
    else:
        q1, v1 = x, (x - alpha) / h_e
    new_aux = model.advance_aux(aux, q0, q1, h)
    new = (State(q1, v1, t0 + h, prev_q=q0, prev_v=v0, prev_dt=h, aux=new_aux) if method.startswith("bdf2")
           else State(q1, v1, t0 + h, aux=new_aux))
    info.ok = True
    if method != "implicit_midpoint" and not any(getattr(e, "aux_changes_energy", False) for e in model.stateful):
        # the last Newton evaluation was at q1 (with the frame transported there, as advance_aux does)
        info.potential_energy = {e.name: (0.0 if e.dissipative else parts[e.name]) for e in model.effects}
    return new, info


BDF2_MAX_RATIO = 1.0 + np.sqrt(2.0)


_DEFAULT_DATA: "weakref.WeakKeyDictionary[Model, SolverData]" = weakref.WeakKeyDictionary()


def step(model: Model, state: State, dt: float, data: Optional[SolverData] = None, check_energy: bool = True):
    """One step of model.integrator. Returns (new_state, info); on failure info.ok is False, info.reason says
    why and the returned state is the input state (never a NaN state). Consecutive steps with the same `data`
    reuse its factorizations; data=None uses a default SolverData per model (held in a weak cache, not in the
    model)."""
    t_start = time.perf_counter()
    h = float(dt)
    if not (np.isfinite(h) and h > 0):
        raise ModelError(f"dt must be finite and > 0, got {dt!r}")
    if state.q.shape != (model.n_points, 3) or state.v.shape != (model.n_points, 3):
        raise ModelError(f"state shapes q{state.q.shape} v{state.v.shape} != ({model.n_points}, 3)")
    if not (np.all(np.isfinite(state.q)) and np.all(np.isfinite(state.v))):
        raise ModelError("state contains non-finite values")
    if data is None:
        data = _DEFAULT_DATA.get(model)
        if data is None:
            data = _DEFAULT_DATA[model] = SolverData(model)
    if data.model is not model:
        raise ModelError("solver data belongs to another model")
    aux = model.aux_of(state)
    if model.integrator == "symplectic_euler":
        new, info = _symplectic_euler(model, data, state, h, aux)
    else:
        new, info = _implicit(model, data, state, h, model.integrator, aux)
    if info.ok and not (np.all(np.isfinite(new.q)) and np.all(np.isfinite(new.v))):
        info.ok, info.reason, new = False, "non-finite state", state
    if info.ok:
        info.constraint_residual = model.constraint_residual(new.q, new.t)
        if check_energy:
            info.kinetic_energy = model.kinetic_energy(new.v)
            if not info.potential_energy:
                info.potential_energy = model.potential_energies(new.q, new.t, new.aux)
    info.wall = time.perf_counter() - t_start
    return new, info


MAX_SUBSTEPS = 10_000   # explicit sub-steps per nominal step before the explicit integrator is refused
START_FRACTION = 8      # an implicit start that meets a load takes dt / this, then grows 2x per step


class Simulator:
    """Adaptive wrapper: advance(duration) sub-steps at the nominal dt; a failed step (Newton failure, non-finite
    state, or an energy jump above options.energy_jump_rtol) is retried with dt/2; after options.max_rejections
    consecutive rejections, or below options.dt_min, SimulationError is raised carrying the last good state (a
    step that cannot succeed ends in seconds, not in a minute-long halving). After a success the step grows back
    by 2x up to the nominal dt. A start that is not at rest and unloaded (a load switched on at t = 0) takes
    dt / START_FRACTION and grows back 2x per step, with BDF2 as implicit Euler until it is back at dt: the first
    step meets the jump (measured on a 10x10 swatch pulled at t = 0, BDF2 at dt 0.05 s: the largest RMS error over
    the frames fell from 9.3e-3 to 3.9e-4 of the displacement, at the reference's own uncertainty); ladder=False
    starts at dt. `advance(..., budget=s)` returns after about s wall seconds even if the duration is not reached
    (bounded work per call: the sim node's tick); it also returns, leaving the state as it is, as soon as
    `data.interrupt()` is true (checked before each step and between Newton iterations)."""

    def __init__(self, model: Model, state: Optional[State] = None, dt: float = 1e-3,
                 check_energy: bool = True, data: Optional[SolverData] = None, ladder: bool = True):
        self.model = model
        self.state = state if state is not None else model.initial_state()
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ModelError(f"dt must be finite and > 0, got {dt!r}")
        self.h = self.dt
        self.check_energy = check_energy
        self.data = data or SolverData(model)
        self.rejections = 0               # all rejected steps so far
        self.steps = 0
        self.max_step_wall = 0.0          # s, slowest accepted step (after the first)
        bbox = np.ptp(model.disc.rest_q, axis=0)
        self.energy_floor = model.mass.total * 9.81 * float(np.linalg.norm(bbox)) + 1e-300
        self._energies = None             # (state, model, potential energy per effect (J)) last computed
        self._energy = None               # J, total energy of the state stepped from (at the first advance: a
                                          # new model's first state goes out without waiting for it)
        # prescribed motion and loads do work on the fabric: a rise of its energy is then no sign of failure
        self.driven = any(c.name == "prescribed_motion" for c in model.constraints) or \
            any(e.name == "load" for e in model.effects)
        self.last_info: Optional[StepInfo] = None
        self.last_rejection = ""          # why the last rejected step failed (diagnostics)
        self._streak = 0                  # consecutive rejections
        self._slide_cache: dict = {}      # G G^T factor of the current binding set (sliding)
        # in the start ladder (dt / START_FRACTION growing back to dt); None: decided at the first advance
        self._ladder = None if ladder else False
        self.start_steps = 0              # accepted steps the start ladder took below dt (in self.steps)

    def potential_energies(self, state: State, model: Model) -> dict:
        """Potential energy per effect (J) of `state` under `model`: the step's own figures when these are the state
        and model it made (outputs at 30 Hz need not re-evaluate every energy), else evaluated."""
        cached = self._energies
        if cached is not None and cached[0] is state and cached[1] is model:
            return dict(cached[2])
        pe = model.potential_energies(state.q, state.t, state.aux)
        self._energies = (state, model, pe)
        return dict(pe)

    def _total_energy(self) -> float:
        return self.model.kinetic_energy(self.state.v) + sum(self.potential_energies(self.state, self.model).values())

    def _slide(self, h):
        from .sliding import slide
        t0 = time.perf_counter()
        model = slide(self.model, self.state, h, self._slide_cache, self.data.kkt)
        if model is not self.model:
            self.model = model
            self.data.rebind(model)
        self.data.timers["sliding"] = self.data.timers.get("sliding", 0.0) + time.perf_counter() - t0

    @property
    def timers(self):
        return self.data.timers

    @property
    def counters(self):
        return self.data.counters

    def advance(self, duration: float, budget: Optional[float] = None) -> State:
        t_end = self.state.t + float(duration)
        deadline = None if budget is None else time.perf_counter() + float(budget)
        opt = self.model.options
        if self.check_energy and self._energy is None:
            self._energy = self._total_energy()
        if self._ladder is None:
            self._ladder = (self.model.integrator != "symplectic_euler" and self.state.prev_q is None
                            and not at_rest_unloaded(self.model, self.state))
            if self._ladder:
                self.h = min(self.h, self.dt / START_FRACTION)
        while self.state.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            if deadline is not None and time.perf_counter() > deadline:
                break
            if self.data.interrupted():
                break
            h = min(self.h, t_end - self.state.t)
            if self.model.integrator == "symplectic_euler":         # explicit: sub-step, never blow up
                h_stable = 0.9 * stable_dt(self.model, self.data)
                if self.dt > MAX_SUBSTEPS * h_stable:
                    raise ModelError(f"symplectic_euler would need {self.dt / h_stable:.3g} sub-steps of "
                                     f"{h_stable:.3g} s for each step of {self.dt:g} s (limit {MAX_SUBSTEPS}): "
                                     f"use an implicit integrator")
                h = min(h, h_stable)
            if t_end - self.state.t - h < 1e-9 * h:
                h = t_end - self.state.t
            new, info = step(self.model, self.state, h, self.data, check_energy=self.check_energy)
            if info.ok and self.check_energy and not self.driven:
                e1 = info.total_energy
                # an undriven system cannot gain energy: a jump in one step is a failure
                if e1 - self._energy > opt.energy_jump_rtol * (abs(self._energy) + self.energy_floor):
                    info.ok, info.reason = False, f"energy jump {self._energy:.3g} -> {e1:.3g} J"
            if info.interrupted:                  # asked to stop: the state stays, no rejection is counted
                break
            self.last_info = info
            if not info.ok:
                self.rejections += 1
                self._streak += 1
                self.last_rejection = f"t={self.state.t:.6g} s dt={h:.3g} s: {info.reason}"
                self.h = 0.5 * h
                if self.h < opt.dt_min or self._streak >= opt.max_rejections:
                    raise SimulationError(f"step failed at t={self.state.t:.6g} s after {self._streak} rejections, "
                                          f"down to dt={h:.3g} s: {info.reason}", state=self.state, info=info)
                continue
            if self._ladder:
                if self.h < self.dt:
                    # BDF2 goes on with implicit Euler through the ladder: extrapolating the velocities of the
                    # transient that made the ladder necessary ruins its predictor
                    new = dataclasses.replace(new, prev_q=None, prev_v=None, prev_dt=None)
                    self.start_steps += 1
                else:
                    self._ladder = False
            self.state = new
            if info.potential_energy:
                self._energies = (new, self.model, info.potential_energy)
            self.steps += 1
            self._streak = 0
            if self.model.sliding is not None:
                self._slide(h)
            if self.steps > 1:
                self.max_step_wall = max(self.max_step_wall, info.wall)
            if self.check_energy:
                self._energy = info.total_energy
            self.h = min(self.dt, 2.0 * self.h)
        return self.state
