"""Time integrators behind one interface: step(model, state, dt) -> (new_state, StepInfo).

- symplectic_euler: v1 = v0 + h M^-1 (Q(q0, v0) + G^T mu), q1 = q0 + h v1, with G q1 = c(t1) solved exactly
  (KKT [[M, G^T], [G, 0]] per axis: constant, factored once, one factor for x, y, z).
- implicit_euler, bdf2, implicit_midpoint: each step is the minimization of one incremental potential
      Phi(x) = 0.5 (x - xhat)^T M (x - xhat) + h_e^2 P(x),  subject to G x = c,
  (IE: h_e = h, xhat = q0 + h v0; BDF2: h_e = 2h/3, xhat = (4q0 - q_-1)/3 + h_e (4v0 - v_-1)/3;
  midpoint: unknown x = q_1/2, h_e = h/2, xhat = q0 + h_e v0), solved by Newton with Armijo line search on Phi.
  Newton uses a CONSTANT Jacobian J = M + h_e^2 K_rest (rest-state stiffness) in a KKT matrix factored once
  per h_e (SuperLU): the dominant cost of a 9,780-DoF KKT is its factorization (~0.4 s) against ~10 ms a
  solve. When the iteration contracts slowly (|dq_k|/|dq_k-1| > slow_ratio) or fails, the Jacobian is
  refreshed at the current iterate (PSD-projected exact Hessian), refactored, and kept for later steps --
  the Jacobian-reuse policy of stiff ODE codes (CVODE/DASSL).
Constraints are enforced at the position level in every step, so there is no drift to control.
BDF2 is the constant-step formula: its first step, and any step whose dt differs from the previous one (adaptive
halving), is an implicit Euler step.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .effects import StepContext
from .errors import ModelError, SimulationError
from .model import Model, State


@dataclass
class StepInfo:
    ok: bool
    dt: float
    reason: str = ""
    newton_iterations: int = 0
    line_search_cuts: int = 0
    jacobian_refreshes: int = 0
    anderson_steps: int = 0
    constraint_residual: float = 0.0
    kinetic_energy: float = float("nan")
    potential_energy: dict = field(default_factory=dict)
    method: str = ""
    increments: list = field(default_factory=list)   # mass-weighted RMS Newton increments (m)

    @property
    def total_energy(self) -> float:
        return self.kinetic_energy + sum(self.potential_energy.values())


def _factor(model: Model, A: sp.spmatrix, what: str):
    t0 = time.perf_counter()
    try:
        # COLAMD with partial pivoting: measured 0.32 s / 8.5 ms solve on the 20x20 KKT, where the
        # symmetric orderings (MMD_AT_PLUS_A) fill in 10x more and take minutes
        lu = spla.splu(A.tocsc(), permc_spec="COLAMD")
    except RuntimeError as exc:
        raise ModelError(f"{what} is singular (redundant or conflicting constraints?): {exc}") from None
    model.timers["factorization"] += time.perf_counter() - t0
    model.counters["factorizations"] += 1
    return lu


def _mass_kkt(model: Model):
    """Per-axis KKT [[M, G^T], [G, 0]] factor (constant)."""
    key = ("mass_kkt",)
    if key not in model.cache:
        # constraint rows scaled to the size of the mass entries (kg vs dimensionless weights): keeps the
        # pivoting and the round-off of the KKT solve well balanced
        s = float(np.median(np.abs(model.mass.csr.diagonal())))
        A = sp.bmat([[model.mass.csr, s * model.G.T], [s * model.G, None]], format="csc")
        model.cache[key] = (_factor(model, A, "mass/constraint KKT matrix"), s)
    return model.cache[key]


def _solve(model, lu, rhs):
    t0 = time.perf_counter()
    x = lu.solve(rhs)
    model.timers["linear_solve"] += time.perf_counter() - t0
    model.counters["solves"] += 1
    return x


def project(model: Model, q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Mass-metric projection of q onto G q = c (exact for linear constraints)."""
    if not model.n_constraints:
        return q
    r = c - model.G @ q
    if np.abs(r).max() == 0.0:
        return q
    lu, s = _mass_kkt(model)
    n = model.n_points
    rhs = np.vstack([np.zeros((n, 3)), s * r])
    return q + _solve(model, lu, rhs)[:n]


def _symplectic_euler(model: Model, state: State, h: float):
    q0, v0, t0 = state.q, state.v, state.t
    _, F, _ = model.evaluate(q0, StepContext.explicit(t0, v0))
    n = model.n_points
    if model.n_constraints:
        lu, s = _mass_kkt(model)
        c1 = model.constraint_target(t0 + h)
        rhs = np.vstack([model.mass.dot(v0) + h * F, s * (c1 - model.G @ q0) / h])
        v1 = _solve(model, lu, rhs)[:n]
    else:
        t = time.perf_counter()
        v1 = v0 + h * model.mass.solve(F)
        model.timers["linear_solve"] += time.perf_counter() - t
    q1 = q0 + h * v1
    return State(q1, v1, t0 + h), StepInfo(True, h, method="symplectic_euler")


class _Jacobian:
    """A factored KKT matrix [[M3 + h_e^2 H, G3^T], [G3, 0]] and where it was built."""

    def __init__(self, model, h_e, H, fresh_at):
        M3 = model.cache.get(("M3",))
        if M3 is None:
            M3 = model.cache[("M3",)] = model.mass.kron3()
        J = (M3 + (h_e * h_e) * H).tocsc()
        if model.n_constraints:
            s = float(np.median(np.abs(J.diagonal())))   # balance constraint rows against J (see _mass_kkt)
            A = sp.bmat([[J, s * model.G3.T], [s * model.G3, None]], format="csc")
        else:
            A = J
        self.lu = _factor(model, A, "implicit step KKT matrix")
        self.fresh_at = fresh_at
        self.s = s if model.n_constraints else 1.0

    def project(self, model, x, c):
        """Projection of x onto G x = c in the metric of J (one solve with this factor, no mass KKT)."""
        r = c - model.G @ x
        if not model.n_constraints or np.abs(r).max() == 0.0:
            return x
        n = model.n_points
        rhs = np.concatenate([np.zeros(3 * n), self.s * r.ravel()])
        return x + _solve(model, self.lu, rhs)[: 3 * n].reshape(n, 3)


def _h_key(h_e: float) -> float:
    """Cache key of a step size: equal to 10 significant digits (t_end - t accumulates round-off)."""
    return float(f"{h_e:.10g}")


def _rest_hessian(model: Model, h_e: float):
    key = ("rest_hessian", _h_key(h_e))
    if key not in model.cache:
        q = model.disc.rest_q
        # robust (stiffer) iteration matrix: on the real, tightly curved rest geometry the projected bending
        # Hessian is nearly null where the curvature plane turns, the first line search fails and the
        # Jacobian had to be rebuilt robustly in the first step anyway (a second factorization)
        ctx = StepContext(0.0, True, None, q, float(h_e), robust=model.options.robust_rest_jacobian)
        model.cache[key] = model.hessian(q, ctx, psd=True)
    return model.cache[key]


def _jacobian(model: Model, h_e: float) -> _Jacobian:
    key = ("jacobian", _h_key(h_e))
    jac = model.cache.get(key)
    if jac is None:
        jac = _Jacobian(model, h_e, _rest_hessian(model, h_e), None)
        # bound the cache: drop Jacobians of other step sizes beyond 4
        keys = [k for k in model.cache if k[0] == "jacobian"]
        for k in keys[:-3]:
            model.cache.pop(k, None)
        model.cache[key] = jac
    return jac


def _implicit_solve(model: Model, xhat, alpha, h_e, t_eval, c_target, info: StepInfo):
    """Minimize Phi subject to G x = c_target. Returns (x, parts) or (None, reason)."""
    opt = model.options
    n = model.n_points
    M = model.mass
    ctx = StepContext.implicit_step(t_eval, alpha, h_e)
    jac = _jacobian(model, h_e)
    h2 = h_e * h_e

    def merit(xx):
        P, F, parts = model.evaluate(xx, ctx)
        d = xx - xhat
        Md = M.dot(d)
        kin = 0.5 * float(np.sum(d * Md))
        # round-off level of Phi (large potentials such as gravity cancel in differences)
        noise = opt.merit_noise * (kin + h2 * sum(abs(v) for v in parts.values()))
        return kin + h2 * P, Md - h2 * F, (parts, noise)

    mtot = M.total
    phi = np.nan
    x = None
    if opt.fused_first_step and opt.jacobian == "rest":
        # first Newton step taken from the (infeasible) predictor, projection included: one KKT solve
        # [[J, G^T], [G, 0]] [dq; mu] = [-r(xhat); c - G xhat] instead of a projection solve plus a Newton solve.
        # Full step (the predictor is within the quadratic model's reach in a smooth step); the line-searched
        # iteration below continues from the feasible x if it has not converged.
        phi0, r0, (parts0, noise0) = merit(xhat)
        viol = c_target - model.G @ xhat if model.n_constraints else np.zeros((0, 3))
        feasible = not viol.size or np.abs(viol).max() <= 1e-13 * max(1.0, float(np.abs(xhat).max()))
        if np.isfinite(phi0):
            rhs = -r0.ravel()
            if model.n_constraints:
                rhs = np.concatenate([rhs, (jac.s * viol).ravel()])
            dq = _solve(model, jac.lu, rhs)[: 3 * n].reshape(n, 3)
            if np.all(np.isfinite(dq)):
                xf = xhat + dq
                phif, rf, (partsf, noisef) = merit(xf)
                rms = np.sqrt(max(float(np.sum(dq * M.dot(dq))), 0.0) / mtot)
                if np.isfinite(phif) and rms < opt.newton_tol:
                    info.increments.append(rms)
                    info.newton_iterations += 1
                    return xf, partsf
                # a full step is kept only where Phi can be compared (feasible predictor) and it passes Armijo
                if feasible and np.isfinite(phif) and \
                        phif <= phi0 + 1e-4 * float(np.sum(r0 * dq)) + 10 * max(noise0, noisef):
                    info.increments.append(rms)
                    info.newton_iterations += 1
                    x, phi, r, parts, noise = xf, phif, rf, partsf, noisef
                elif feasible:
                    x, phi, r, parts, noise = xhat.copy(), phi0, r0, parts0, noise0
    if x is None:
        x = jac.project(model, xhat, c_target) if model.n_constraints else xhat.copy()
        phi, r, (parts, noise) = merit(x)
    if not np.isfinite(phi):
        return None, "non-finite energy at the predictor"
    if opt.jacobian == "newton":
        jac = _Jacobian(model, h_e, model.hessian(x, ctx, psd=True), x)
    zeros_c = np.zeros((model.n_constraints, 3))
    prev = None
    refreshed = False
    hist_x, hist_f = [], []          # Anderson acceleration memory: iterates and their Newton increments
    for _ in range(2 * opt.max_newton + 2):
        rhs = np.vstack([-r, zeros_c]).ravel() if model.n_constraints else -r.ravel()
        dq = _solve(model, jac.lu, rhs)[: 3 * n].reshape(n, 3)
        slope = float(np.sum(r * dq))
        if not np.isfinite(slope):
            return None, "non-finite Newton direction"
        # convergence measure: mass-weighted RMS increment (m). A max-norm test would chase nearly massless,
        # nearly stiffness-free directions (end control points, curvature-plane turns) that carry no energy.
        rms = np.sqrt(max(float(np.sum(dq * M.dot(dq))), 0.0) / mtot)
        info.increments.append(rms)
        if rms < opt.newton_tol:
            if info.newton_iterations > 0:
                return x, parts
            # already converged at the predictor: take the (sub-tolerance) step without a line search,
            # whose Phi test would only see round-off
            x = x + dq
            _, _, (parts, _) = merit(x)
            info.newton_iterations += 1
            return x, parts
        d = dq
        if opt.anderson and hist_x:
            d_aa = _anderson_direction(M, x, dq, hist_x, hist_f)
            if d_aa is not None:
                s_aa = float(np.sum(r * d_aa))
                if np.isfinite(s_aa) and s_aa < 0:
                    d, slope = d_aa, s_aa
                    info.anderson_steps += 1
        if opt.anderson:
            hist_x.append(x)
            hist_f.append(dq)
            del hist_x[:-(opt.anderson + 1)], hist_f[:-(opt.anderson + 1)]
        if slope >= 0:
            # not a descent direction for this Jacobian: refresh it at x once, else give up
            if refreshed or opt.jacobian == "newton" or not opt.refresh:
                return None, "Newton direction is not a descent direction"
            jac, refreshed = _refresh(model, h_e, x, ctx), True
            info.jacobian_refreshes += 1
            prev = None
            hist_x.clear(); hist_f.clear()
            continue
        step = 1.0
        for ls in range(opt.max_line_search + 1):
            xn = x + step * d
            phin, rn, (partsn, noisen) = merit(xn)
            if np.isfinite(phin) and phin <= phi + 1e-4 * step * slope + 10 * max(noise, noisen):
                break
            step *= 0.5
            info.line_search_cuts += 1
        else:
            if info.jacobian_refreshes < 2 and opt.jacobian != "newton" and opt.refresh:
                # the quadratic model is far off (soft, nearly massless modes): a stiffer, robust Jacobian
                rctx = StepContext(ctx.t, True, None, ctx.alpha, ctx.h_e, robust=True)
                jac, refreshed = _refresh(model, h_e, x, rctx), True
                info.jacobian_refreshes += 1
                prev = None
                hist_x.clear(); hist_f.clear()
                continue
            return None, "line search failed"
        x, phi, r, parts, noise = xn, phin, rn, partsn, noisen
        info.newton_iterations += 1
        moved = step * (rms if d is dq else np.sqrt(max(float(np.sum(d * M.dot(d))), 0.0) / mtot))
        if moved < opt.newton_tol:
            return x, parts
        if opt.jacobian == "newton":
            jac = _Jacobian(model, h_e, model.hessian(x, ctx, psd=True), x)
        elif not refreshed and opt.refresh and (info.newton_iterations >= opt.max_newton
                                or (prev is not None and info.newton_iterations >= 3
                                    and moved > opt.slow_ratio * prev)):
            # slow contraction: the constant Jacobian is too far from the current one; refresh once per step
            jac, refreshed = _refresh(model, h_e, x, ctx), True
            info.jacobian_refreshes += 1
            prev = None
            hist_x.clear(); hist_f.clear()
            continue
        prev = moved
    if info.increments and info.increments[-1] < opt.newton_accept:
        info.reason = f"accepted at RMS increment {info.increments[-1]:.2e} m (> newton_tol)"
        return x, parts
    return None, "Newton did not converge"


def _anderson_direction(M, x, f, hist_x, hist_f):
    """Anderson (type II) acceleration of the modified-Newton fixed point x -> x + f(x), f = -J^-1 r in the
    constraint null space: with dX, dF the differences of the stored iterates and increments, minimize
    |f - dF g|_M and step d = f - (dX + dF) g. A combination of null-space vectors, so G d = 0 exactly.
    The constant Jacobian is too stiff in the soft (curvature-plane, end-point) modes, where plain modified
    Newton contracts at ~0.9 per iteration; the acceleration recovers those modes in a few iterations."""
    xs = hist_x + [x]
    fs = hist_f + [f]
    dX = [xs[i + 1] - xs[i] for i in range(len(xs) - 1)]
    dF = [fs[i + 1] - fs[i] for i in range(len(fs) - 1)]
    MdF = [M.dot(v) for v in dF]
    k = len(dF)
    A = np.array([[float(np.sum(dF[i] * MdF[j])) for j in range(k)] for i in range(k)])
    b = np.array([float(np.sum(MdF[i] * f)) for i in range(k)])
    if not np.all(np.isfinite(A)) or np.trace(A) <= 0:
        return None
    A = A + 1e-10 * np.trace(A) / k * np.eye(k)
    try:
        g = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return None
    d = f.copy()
    for i in range(k):
        d -= g[i] * (dX[i] + dF[i])
    return d if np.all(np.isfinite(d)) else None


def _refresh(model, h_e, x, ctx):
    if model.options.robust_refresh and not ctx.robust:
        ctx = StepContext(ctx.t, True, None, ctx.alpha, ctx.h_e, robust=True)
    jac = _Jacobian(model, h_e, model.hessian(x, ctx, psd=True), x.copy())
    if model.options.jacobian == "rest":
        model.cache[("jacobian", _h_key(h_e))] = jac      # reuse in later steps until it is slow again
    return jac


def _bdf2_history(model: Model, state: State, h: float) -> State:
    """A second-order accurate fictitious previous step (q, v at t - h) from a Taylor expansion with the
    unconstrained acceleration a0 = M^-1 Q(q0, v0), projected onto the constraints at t - h (position) and onto
    the current constraint velocities (velocity). Lets BDF2 start, or change its step, with the BDF2 formula
    itself (one Jacobian, h_e = 2h/3) instead of an implicit Euler step that needs a second factorization
    (h_e = h). Local error O(h^3) in the history, so the method stays second order."""
    q0, v0, t0 = state.q, state.v, state.t
    _, F, _ = model.evaluate(q0, StepContext.explicit(t0, v0))
    a0 = model.mass.solve(F)
    qm = q0 - h * v0 + 0.5 * h * h * a0
    vm = v0 - h * a0
    if model.n_constraints:
        jac = _jacobian(model, 2.0 * h / 3.0)
        qm = jac.project(model, qm, model.constraint_target(t0 - h))
        vm = jac.project(model, vm, model.G @ v0)
    return State(q0, v0, t0, prev_q=qm, prev_v=vm, prev_dt=h)


def _implicit(model: Model, state: State, h: float, method: str):
    q0, v0, t0 = state.q, state.v, state.t
    info = StepInfo(False, h, method=method)
    if method == "bdf2" and model.options.bdf2_start == "extrapolate" and (
            state.prev_q is None or state.prev_dt is None or abs(state.prev_dt - h) > 1e-12 * h):
        state = _bdf2_history(model, state, h)
        info.method = "bdf2(start: extrapolated history)"
    if method == "bdf2" and state.prev_q is not None and state.prev_dt is not None \
            and abs(state.prev_dt - h) <= 1e-12 * h:
        h_e = 2.0 * h / 3.0
        alpha = (4.0 * q0 - state.prev_q) / 3.0
        beta = (4.0 * v0 - state.prev_v) / 3.0
        xhat, t_eval = alpha + h_e * beta, t0 + h
        c = model.constraint_target(t0 + h)
    elif method == "implicit_midpoint":
        h_e, alpha = 0.5 * h, q0
        xhat, t_eval = q0 + h_e * v0, t0 + 0.5 * h
        c = 0.5 * (model.constraint_target(t0 + h) + model.G @ q0) if model.n_constraints else None
    else:   # implicit Euler (and the BDF2 start-up / step-change step)
        h_e, alpha = h, q0
        xhat, t_eval = q0 + h * v0, t0 + h
        c = model.constraint_target(t0 + h)
        if method == "bdf2":
            info.method = "bdf2(startup: implicit_euler)"
    x, parts = _implicit_solve(model, xhat, alpha, h_e, t_eval, c, info)
    if x is None:
        info.reason = parts
        return state, info
    if method == "implicit_midpoint":
        q1 = 2.0 * x - q0
        v1 = 2.0 * (x - q0) / h_e - v0
    else:
        q1 = x
        v1 = (x - alpha) / h_e
    new = State(q1, v1, t0 + h, prev_q=q0, prev_v=v0, prev_dt=h) if method == "bdf2" else State(q1, v1, t0 + h)
    info.ok = True
    if method != "implicit_midpoint":   # the last Newton evaluation was at q1: reuse its potential energies
        info.potential_energy = {e.name: (0.0 if e.dissipative else parts[e.name]) for e in model.effects}
    return new, info


def step(model: Model, state: State, dt: float, check_energy: bool = True):
    """One step of model.integrator. Returns (new_state, info); on failure info.ok is False, info.reason says
    why and the returned state is the input state (never a NaN state)."""
    h = float(dt)
    if not (np.isfinite(h) and h > 0):
        raise ModelError(f"dt must be finite and > 0, got {dt!r}")
    if state.q.shape != (model.n_points, 3) or state.v.shape != (model.n_points, 3):
        raise ModelError(f"state shapes q{state.q.shape} v{state.v.shape} != ({model.n_points}, 3)")
    if not (np.all(np.isfinite(state.q)) and np.all(np.isfinite(state.v))):
        raise ModelError("state contains non-finite values")
    if model.integrator == "symplectic_euler":
        new, info = _symplectic_euler(model, state, h)
    else:
        new, info = _implicit(model, state, h, model.integrator)
    if info.ok and not (np.all(np.isfinite(new.q)) and np.all(np.isfinite(new.v))):
        info.ok, info.reason, new = False, "non-finite state", state
    if info.ok:
        info.constraint_residual = model.constraint_residual(new.q, new.t)
        if check_energy:
            info.kinetic_energy = model.kinetic_energy(new.v)
            if not info.potential_energy:
                info.potential_energy = model.potential_energies(new.q, new.t)
    return new, info


class Simulator:
    """Adaptive wrapper: advance(duration) sub-steps at the nominal dt; a failed step (Newton failure,
    non-finite state, or an energy jump above options.energy_jump_rtol) is retried with dt/2 down to
    options.dt_min, then SimulationError is raised carrying the last good state. After a success the step
    grows back by 2x up to the nominal dt."""

    def __init__(self, model: Model, state: Optional[State] = None, dt: float = 1e-3,
                 check_energy: bool = True):
        self.model = model
        self.state = state if state is not None else model.initial_state()
        self.dt = float(dt)
        self.h = self.dt
        self.check_energy = check_energy
        self.rejections = 0
        self.steps = 0
        m = model
        bbox = np.ptp(m.disc.rest_q, axis=0)
        self.energy_floor = m.mass.total * 9.81 * float(np.linalg.norm(bbox)) + 1e-300
        self._energy = model.total_energy(self.state) if check_energy else None
        self.last_info: Optional[StepInfo] = None
        self.last_rejection = ""          # why the last rejected step failed (diagnostics)

    def advance(self, duration: float) -> State:
        t_end = self.state.t + float(duration)
        while self.state.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            h = min(self.h, t_end - self.state.t)
            new, info = step(self.model, self.state, h, check_energy=self.check_energy)
            if info.ok and self.check_energy:
                e1 = info.total_energy
                # work by prescribed motion / loads may raise the energy; a jump in one step is a failure
                if e1 - self._energy > self.model.options.energy_jump_rtol * (abs(self._energy) + self.energy_floor):
                    info.ok, info.reason = False, f"energy jump {self._energy:.3g} -> {e1:.3g} J"
            if not info.ok:
                self.rejections += 1
                self.last_rejection = f"t={self.state.t:.6g} s dt={h:.3g} s: {info.reason}"
                self.h = 0.5 * h
                if self.h < self.model.options.dt_min:
                    raise SimulationError(f"step failed at t={self.state.t:.6g} s down to dt={h:.3g} s: "
                                          f"{info.reason}", state=self.state, info=info)
                continue
            self.state, self.last_info = new, info
            self.steps += 1
            if self.check_energy:
                self._energy = info.total_energy
            self.h = min(self.dt, 2.0 * self.h)
        return self.state
