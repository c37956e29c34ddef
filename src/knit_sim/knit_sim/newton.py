"""Newton's method for one implicit step, in separate parts (polysolve's shape): a direction from a factored,
reused KKT matrix; a backtracking line search; a scale-aware stopping test; a stated fallback order.

The step minimizes the incremental potential
    Phi(x) = 0.5 (x - xhat)^T M (x - xhat) + h_e^2 P(x)    subject to  G x = c,
(P: the effects' Phi parts, see knit_sim.effects). Its gradient is r(x) = M (x - xhat) - h_e^2 F(x).

- Direction: dx from [[J, G^T], [G, 0]] [dx; mu] = [-r; c - G x], J = M + h_e^2 H with H the PSD (Gauss-Newton)
  Hessian at the point where the factor was built. The factor is kept in SolverData and reused across iterations
  and steps (simplified Newton, the Jacobian-reuse policy of stiff ODE codes such as RADAU5 and CVODE).
- Stopping test (Hairer & Wanner, Solving ODEs II, IV.8): with the contraction theta_k = |dx_k| / |dx_k-1| the
  distance to the solution is about eta |dx_k|, eta = theta / (1 - theta); converged when
  eta |dx_k| <= rtol |x - q0| + atol (mass-weighted RMS, m). Relative to what the step moves, so a scene that sags
  10 um and one that sags 10 cm are judged alike; atol is the round-off floor of the positions.
- Restart (fallback 0): when the first step's Phi rises where the factor's quadratic model predicted a fall (the
  reused factor was built where the fabric was elsewhere, or the predictor extrapolates a transient that has
  stopped), Newton starts again from the better of the feasible predictor and the step's start, with a factor
  built there. Measured on a 10x10 swatch under a sudden pull: BDF2's second step rejected 3 times (88 factorizations)
  without it, none with it.
- Refresh (fallback 1): when theta > slow_ratio, theta >= 1, the predicted error after the remaining iterations
  (eta |dx| theta^k) misses the tolerance, or the line search fails, the Hessian is reassembled at the current
  iterate and refactored (a struggling step turns into full Newton; a line search that fails right after a refresh
  ends the attempt); refresh="always" does it every iteration, "never" keeps the first factor. At most
  2 max_newton iterations per attempt.
- Projection (fallback 2): where an effect keeps its exact, indefinite Hessian (bending by default, stretching with
  hessian: exact) and the direction from a fresh factor is no descent direction or its line search fails (a
  descent direction with negative curvature along it: Phi does not fall where the quadratic model says), the
  Hessian is rebuilt at that iterate with every part projected PSD (psd="strict"), which always gives a descent
  direction; the next refresh is exact again (quadratic convergence where the exact Hessian is definite). Measured:
  a frictionless two-sided sliding jersey rejected 2 steps in 1 s when only a non-descent direction projected,
  none now (test_sliding.py::test_held_slides_...).
- Failure (fallback 3): the attempt returns a reason; the caller (Simulator) halves dt.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ModelError, SimulationError


class SolverData:
    """Mutable solver side of a simulation (MuJoCo's mjData to the Model's mjModel): factorizations, the Hessian
    they were built from, timers (s) and counters."""

    PHASES = ("assembly", "factorization", "solve", "line_search")

    def __init__(self, model):
        self.model = model
        self.timers: dict[str, float] = {p: 0.0 for p in self.PHASES}
        self.timers.update({e.name: 0.0 for e in model.effects})
        if model.sliding is not None:
            self.timers["sliding"] = 0.0
        self.counters = {"factorizations": 0, "solves": 0, "force_evaluations": 0, "newton_iterations": 0,
                         "refreshes": 0, "line_search_cuts": 0, "rebinds": 0}
        self.kkt = None              # KKTFactor of the current iteration matrix
        self.H = None                # the PSD Hessian it was built from (refactor on an h_e change, no reassembly)
        self._mass_kkt = None
        self.stable_dt = None        # explicit stability limit (s), estimated on first use
        self.interrupt = None        # callable: True asks the step in progress to give up between iterations

    def interrupted(self) -> bool:
        return self.interrupt is not None and bool(self.interrupt())

    def rebind(self, model) -> None:
        """Go on with `model`, a re-bound copy of this one (new constraint matrix): the stored Hessian stays valid,
        the factorizations do not."""
        self.model, self.kkt, self._mass_kkt = model, None, None
        self.counters["rebinds"] += 1

    # -- linear algebra --------------------------------------------------------------------------------------------
    def factor(self, A: sp.spmatrix, what: str, spd: bool = False):
        t0 = time.perf_counter()
        try:
            if spd:
                # symmetric positive definite (constraints eliminated): a symmetric fill-reducing order on
                # A + A^T, diagonal pivots (measured: 4.6 M factor entries against COLAMD's 7.1 M)
                lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                               options={"SymmetricMode": True})
            else:
                # SuperLU, COLAMD, threshold pivoting 0.1: our KKT matrices are ill-conditioned (mass ~1e-7 kg
                # against h^2 stiffness ~10 N/m per DoF). LDL^T without pivoting (qdldl, SuperLU symmetric mode)
                # loses all accuracy on them; full partial pivoting (threshold 1) fills in without bound when a
                # stiffness is missing (minutes); a symmetric order fills in 10x (the zero block forces pivots
                # off the diagonal). Measured by `knit bench linalg`.
                lu = spla.splu(A.tocsc(), permc_spec="COLAMD", diag_pivot_thresh=0.1)
        except RuntimeError as exc:
            raise ModelError(f"{what} is singular (redundant or conflicting constraints?): {exc}") from None
        except (SystemError, MemoryError) as exc:
            # Past what SuperLU (32-bit indices) or this machine's memory can factor: measured on a 100x100 jersey
            # (240,900 DoFs), "gstrf was called with invalid arguments" after 150 s. A typed error ends the run.
            raise SimulationError(f"{what} ({A.shape[0]:,} rows, {A.nnz:,} entries) is too large to factor here "
                                  f"({type(exc).__name__}: {exc}); simulate a smaller fabric") from None
        self.timers["factorization"] += time.perf_counter() - t0
        self.counters["factorizations"] += 1
        return lu

    def solve(self, lu, rhs):
        t0 = time.perf_counter()
        x = lu.solve(rhs)
        self.timers["solve"] += time.perf_counter() - t0
        self.counters["solves"] += 1
        return x

    def mass_kkt(self):
        """Per-axis factor of [[M, s G^T], [s G, 0]] (constant): projections, constrained accelerations."""
        if self._mass_kkt is None:
            m = self.model
            s = float(np.median(np.abs(m.mass.csr.diagonal())))
            A = sp.bmat([[m.mass.csr, s * m.G.T], [s * m.G, None]], format="csc")
            self._mass_kkt = (self.factor(A, "mass/constraint KKT matrix"), s)
        return self._mass_kkt

    def kkt_for(self, h_e: float, x, ctx) -> "KKTFactor":
        """The iteration matrix for this h_e: the current one, or the stored Hessian refactored for a new h_e, or a
        fresh one assembled at x."""
        if self.kkt is not None and _same(self.kkt.h_e, h_e):
            return self.kkt
        if self.H is None:
            return self.refresh(h_e, x, ctx)
        self.kkt = KKTFactor(self, h_e, self.H)
        return self.kkt

    def refresh(self, h_e: float, x, ctx, strict: bool = False) -> "KKTFactor":
        t0 = time.perf_counter()
        timers = {}
        self.H = self.model.hessian(x, ctx, psd="strict" if strict else True, timers=timers)
        self.timers["assembly"] += time.perf_counter() - t0
        self.kkt = KKTFactor(self, h_e, self.H)
        self.counters["refreshes"] += 1
        return self.kkt


def _same(a: float, b: float) -> bool:
    """Equal step sizes up to accumulated round-off (t_end - t)."""
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b))


class KKTFactor:
    """A factored [[M3 + h_e^2 H, s G3^T], [s G3, 0]] (s balances the constraint rows against J)."""

    def __init__(self, data: SolverData, h_e: float, H):
        m = data.model
        t0 = time.perf_counter()
        if getattr(m, "_M3", None) is None:
            m.__dict__["_M3"] = m.mass.kron3()          # constant, derived from the model (not solver state)
        J = (m._M3 + (h_e * h_e) * H).tocsr()
        self.elim = m.elimination() if m.n_constraints else None
        self.J = J
        if self.elim is not None:
            self.s, A = 1.0, self.elim.reduce(J)
        elif m.n_constraints:
            self.s = float(np.median(np.abs(J.diagonal())))
            A = sp.bmat([[J, self.s * m.G3.T], [self.s * m.G3, None]], format="csc")
        else:
            self.s, A = 1.0, J
        data.timers["assembly"] += time.perf_counter() - t0
        spd = self.elim is not None or not m.n_constraints
        self.lu = data.factor(A, "implicit step matrix" if spd else "implicit step KKT matrix", spd=spd)
        self.h_e = float(h_e)
        self.data = data
        self.n = m.n_points
        self.m = m.n_constraints

    def solve(self, r, viol=None):
        """dx (N,3) of [[J, G^T], [G, 0]] [dx; mu] = [-r; viol] (viol: c - G x, (m,3), or None for 0)."""
        return self.solve_batch(np.asarray(r)[..., None], None if viol is None else np.asarray(viol)[..., None])[..., 0]

    def solve_batch(self, r, viol=None):
        """solve() for c right-hand sides at once: r (N,3,c), viol (m,3,c) or None; dx (N,3,c)."""
        c = r.shape[-1]
        if self.elim is not None:
            rhs = r.reshape(3 * self.n, c)
            d0 = None
            if viol is not None and np.any(viol):
                d0 = self.elim.particular(viol.reshape(self.m, 3 * c), self.n).reshape(3 * self.n, c)
                rhs = rhs + self.J @ d0
            dx = self.elim.T3 @ self.data.solve(self.lu, -(self.elim.T3t @ rhs))
            return (dx if d0 is None else dx + d0).reshape(self.n, 3, c)
        rhs = -r.reshape(3 * self.n, c)
        if self.m:
            v = np.zeros((3 * self.m, c)) if viol is None else self.s * viol.reshape(3 * self.m, c)
            rhs = np.concatenate([rhs, v])
        return self.data.solve(self.lu, rhs)[: 3 * self.n].reshape(self.n, 3, c)


@dataclass
class NewtonReport:
    ok: bool = False
    reason: str = ""
    iterations: int = 0
    line_search_cuts: int = 0
    refreshes: int = 0
    increments: list = field(default_factory=list)    # mass-weighted RMS increments (m)
    theta: float = float("nan")                        # last contraction estimate
    interrupted: bool = False                          # given up on data.interrupt(): no verdict on the step


def minimize(model, data: SolverData, ctx, xhat, q0, c, report: NewtonReport, restart: bool = True):
    """Minimize Phi over G x = c from the predictor xhat (q0: the step's start, for the displacement scale;
    restart: fallback 0 may start again from q0 when the first step mispredicts).
    Returns (x, parts) on success, (None, None) with report.reason on failure."""
    opt = model.options
    M = model.mass
    h2 = ctx.h_e * ctx.h_e
    mtot = M.total
    atol = max(opt.atol, 1e-15 * model.position_scale)

    def norm(v):
        return np.sqrt(max(float(np.sum(v * M.dot(v))), 0.0) / mtot)

    def merit(x):
        P, F, parts = model.evaluate(x, ctx, data.timers)
        data.counters["force_evaluations"] += 1
        d = x - xhat
        Md = M.dot(d)
        kin = 0.5 * float(np.sum(d * Md))
        noise = 256 * np.finfo(float).eps * (kin + h2 * sum(abs(v) for v in parts.values()))
        return kin + h2 * P, Md - h2 * F, parts, noise

    kkt = data.kkt_for(ctx.h_e, q0, ctx)
    refreshed = False            # the factor was rebuilt at the current iterate (no new information until it moves)
    strict = False               # the current factor is fallback 2's (projected at this iterate)
    budget_total = 2 * opt.max_newton
    always = opt.refresh == "always"

    # iteration 1: the SQP step from the (infeasible) predictor, constraint correction included (one solve)
    phi, r, parts, noise = merit(xhat)
    if not np.isfinite(phi):
        report.reason = "non-finite energy at the predictor"
        return None, None
    viol = c - model.G @ xhat if model.n_constraints else None
    dx = kkt.solve(r, viol)
    # what the factor's quadratic model predicts for Phi along dx: a reused factor built where the fabric was
    # elsewhere can predict a descent where Phi rises steeply (a swatch that has just stopped, and BDF2
    # extrapolating its last velocity past where it stopped)
    predicted = float(np.sum(r * dx)) + 0.5 * float(dx.ravel() @ (kkt.J @ dx.ravel()))
    phi_p, noise_p = phi, noise
    x = xhat + dx
    phi, r, parts, noise = merit(x)
    mispredicted = norm(dx) > atol and phi - phi_p > predicted + abs(predicted) + 16 * max(noise, noise_p)
    if not np.isfinite(phi) or (restart and mispredicted):
        # fallback 0: start again from the better of the feasible predictor and the step's start, with a factor
        # built there (the old one has just mispredicted)
        best = None
        for x0 in ((xhat, q0) if restart else (xhat,)):
            xs = x0 + kkt.solve(np.zeros_like(x0), c - model.G @ x0) if model.n_constraints else x0.copy()
            cand = merit(xs)
            if np.isfinite(cand[0]) and (best is None or cand[0] < best[1][0]):
                best = (xs, cand)
        if best is None:
            report.reason = "non-finite energy at the projected predictor"
            return None, None
        x, (phi, r, parts, noise) = best
        kkt, refreshed = data.refresh(ctx.h_e, x, ctx), True
        report.refreshes += 1
        dx = None
    report.iterations = 1
    prev = norm(dx) if dx is not None else None
    if prev is not None:
        report.increments.append(prev)
        # one iteration is enough only when its whole correction is within the tolerance (theta unknown yet)
        if prev <= opt.rtol * norm(x - q0) + atol:
            return x, parts
    while report.iterations < budget_total:
        if data.interrupted():
            report.reason, report.interrupted = "interrupted", True
            return None, None
        if always and report.iterations > 0:
            kkt = data.refresh(ctx.h_e, x, ctx)
        dx = kkt.solve(r)
        slope = float(np.sum(r * dx))
        if not np.isfinite(slope):
            report.reason = "non-finite Newton direction"
            return None, None
        inc = norm(dx)
        if inc <= atol:                          # at round-off: nothing left to gain
            report.increments.append(inc)
            return x, parts
        step, t_ls = 1.0, time.perf_counter()
        ok = slope < 0
        while ok:
            xn = x + step * dx
            phin, rn, partsn, noisen = merit(xn)
            if np.isfinite(phin) and phin <= phi + 1e-4 * step * slope + 16 * max(noise, noisen):
                break
            step *= 0.5
            report.line_search_cuts += 1
            data.counters["line_search_cuts"] += 1
            if step < 0.5 ** opt.max_line_search:
                ok = False
        if step < 1.0:
            data.timers["line_search"] += time.perf_counter() - t_ls
        if not ok:                               # not a descent direction, or the line search failed
            if refreshed and not strict and model.exact_hessian:
                kkt, strict = data.refresh(ctx.h_e, x, ctx, strict=True), True
                report.refreshes += 1
                prev = None
                continue
            if refreshed or opt.refresh == "never":
                report.reason = ("Newton's line search failed" if slope < 0
                                 else "Newton direction is not a descent direction")
                return None, None
            kkt, refreshed = data.refresh(ctx.h_e, x, ctx), True
            report.refreshes += 1
            prev = None
            continue
        refreshed = strict = False
        x, phi, r, parts, noise = xn, phin, rn, partsn, noisen
        report.iterations += 1
        data.counters["newton_iterations"] += 1
        moved = step * inc
        report.increments.append(moved)
        if prev is None or prev == 0:
            theta = 0.5                          # first iteration after a refresh: no contraction measured yet
        else:
            theta = moved / prev
        report.theta = theta
        prev = moved
        eta = theta / (1 - theta) if theta < 1 else np.inf
        if theta < 1:
            if eta * moved <= opt.rtol * norm(x - q0) + atol:
                return x, parts
        hopeless = theta < 1 and eta * moved * theta ** max(opt.max_newton - report.iterations, 0) > \
            opt.rtol * norm(x - q0) + atol
        if (theta >= 1 or theta > opt.slow_ratio or hopeless) and opt.refresh == "slow":
            kkt, refreshed = data.refresh(ctx.h_e, x, ctx), True
            report.refreshes += 1
            prev = None
    last = report.increments[-1] if report.increments else float("nan")
    report.reason = f"Newton did not converge in {report.iterations} iterations (last increment {last:.2e} m)"
    return None, None
