"""knit bench accuracy: work-precision diagrams (error against wall time).

(a) Cases with an analytic answer, small yarn models through knit_sim's public API:
    taut     -- a pre-strained yarn pinned at both ends, plucked in its fundamental mode; error = |f / f_exact - 1|
                of the frequency measured from the mid-point's zero crossings, f_exact = (1/2L) sqrt(T / lambda)
                with the Green-Lagrange tension of the pre-strain;
    catenary -- a yarn hanging between two pins settles under gravity and air drag; error = max deviation from
                the catenary of its settled arc length, over the sag;
    stretch  -- a straight yarn, one end pinned, a ramped axial end load; error = |u / u_exact - 1| of the end
                displacement, u_exact from F = EA eps (1 + e), eps = ((1 + e)^2 - 1) / 2.
    Each for every integrator over a sweep of dt and Newton tolerance (the explicit method over fractions of
    its stability limit 2 / omega_max), and for the spatial choices: Gauss points per segment, segments,
    Catmull-Rom tension.
(b) Jersey swatches (hanging_swatch settings on an n x n plain jersey, plus a sudden pull: a load on the bottom
    course switched on at t = 0, since the swatch at rest barely moves): RMS position error against a reference run
    at a fine dt with a tight Newton tolerance, as a fraction of the RMS displacement at T, at T and the largest over
    frames every scene dt of sim time. The reference's own convergence is measured: the same run at dt/2.
    Spatial choices on the jersey (Gauss points, contact on/off) are compared at the same dt and tolerance
    against the finest choice, so the difference is the spatial one.
    With --skip-analytic the analytic sections of an existing accuracy.md in the output directory are kept.
Wall times are ratios against the scene's own settings measured in the same run.
"""
from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import common
from .common import fmt



def analytic_tols(quick):
    """(sweep, tight) of the engine's Newton tolerance for the small analytic models."""
    name, sweep, tight, _ = common.tolerance()
    if name == "newton_tol":
        return ((1e-6,) if quick else (1e-5, 1e-7, 1e-9, 1e-11)), 1e-10
    return ((sweep[0],) if quick else sweep), tight


def tol_label(tol):
    unit = common.tolerance()[3]
    return f"{tol:g} {'m' if unit == 'm' else '(relative)'}"


@dataclass
class Run:
    case: str
    integrator: str
    dt: float
    tol: float
    variant: str = ""
    error: float = float("nan")
    wall: float = float("nan")
    steps: int = 0
    rejections: int = 0
    note: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return np.isfinite(self.error) and not self.note


# ------------------------------------------------------------------------------------------ analytic cases ---
def _straight(n, L0):
    dx = L0 / (n - 3)
    x = (np.arange(n) - 1) * dx
    return np.stack([x, np.zeros(n), np.zeros(n)], 1)


def _omega_max(model, q):
    """Largest natural frequency (rad/s) of the small model at q, dense generalized eigenproblem."""
    import scipy.linalg as sla
    from knit_sim import StepContext
    K = model.hessian(q, StepContext.explicit(0.0, np.zeros_like(q)), psd=True).toarray()
    M3 = np.kron(model.mass.csr.toarray(), np.eye(3))
    if model.n_constraints:         # restrict to the constraint null space
        import scipy.linalg as sl
        Z = sl.null_space(np.asarray(model.G3.todense()))
        K, M3 = Z.T @ K @ Z, Z.T @ M3 @ Z
    return float(np.sqrt(np.abs(sla.eigh(K, M3, eigvals_only=True)).max()))


class Case:
    name = ""
    T = 1.0
    dts = ()

    def __init__(self, quick: bool):
        self.quick = quick

    def model(self, integrator, tol, gauss=4, n=None, tension=0.5):
        raise NotImplementedError

    def initial(self, model):
        return model.initial_state()

    def sample(self, model, state):
        return None

    def error(self, model, state, samples) -> float:
        raise NotImplementedError


class Taut(Case):
    name = "taut"
    L0, lam, EA, strain, amp = 1.0, 0.01, 100.0, 0.01, 1e-3
    n = 18

    def __init__(self, quick):
        super().__init__(quick)
        e = self.strain
        tension = self.EA * ((1 + e) ** 2 - 1) / 2 * (1 + e)             # Green-Lagrange axial force (N)
        self.f_exact = 1 / (2 * self.L0 * (1 + e)) * np.sqrt(tension / (self.lam / (1 + e)))
        period = 1 / self.f_exact
        self.T = (1.6 if quick else 2.6) * period
        self.dts = tuple(period * np.array([0.05, 0.025] if quick else [0.1, 0.05, 0.025, 0.0125]))

    def model(self, integrator, tol, gauss=4, n=None, tension=0.5):
        from knit_sim import Material, Model, Yarn
        n = n or self.n
        pts = _straight(n, self.L0)
        self.targets = pts * (1 + self.strain)
        ends = [0, 1, n - 2, n - 1]
        return Model([Yarn(pts, tension, 1e-3, self.lam)], Material(EA=self.EA, EI=1e-12),
                     ["stretching", {"name": "pins", "points": ends, "targets": self.targets[ends]}],
                     integrator, common.make_options(tol=tol), n_gauss=gauss)

    def initial(self, model):
        from knit_sim import State
        q = self.targets.copy()
        n = q.shape[0]
        w = 2 * np.pi * self.f_exact
        v = np.zeros_like(q)
        v[:, 1] = self.amp * w * np.sin(np.pi * q[:, 0] / (self.L0 * (1 + self.strain)))
        v[[0, 1, n - 2, n - 1]] = 0.0
        return State(q, v, 0.0)

    def sample(self, model, state):
        mid = state.q.shape[0] // 2
        return state.t, float(np.mean(state.v[mid - 1:mid + 1, 1]))

    def error(self, model, state, samples):
        t, y = np.array([s[0] for s in samples]), np.array([s[1] for s in samples])
        s = np.sign(y)
        k = np.flatnonzero(s[:-1] * s[1:] < 0)
        if k.size < 3:
            return float("nan")
        tc = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
        f = 1.0 / (2.0 * np.mean(np.diff(tc)))
        return abs(f / self.f_exact - 1)


class Catenary(Case):
    name = "catenary"
    D, lam, EA, n = 1.0, 0.01, 50.0, 24

    def __init__(self, quick):
        super().__init__(quick)
        self.T = 3.0 if quick else 8.0
        self.dts = (0.08, 0.04) if quick else (0.08, 0.04, 0.02, 0.01)

    def model(self, integrator, tol, gauss=4, n=None, tension=0.5):
        from knit_sim import Material, Model, Yarn
        n = n or self.n
        x = np.linspace(0, self.D, n - 2)
        z = -0.3 * np.sin(np.pi * x / self.D)
        pts = np.stack([x, np.zeros_like(x), z], 1)
        pts = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
        return Model([Yarn(pts, tension, 1e-3, self.lam)], Material(EA=self.EA, EI=0.0),
                     ["gravity", "stretching", {"name": "air_drag", "rate": 4.0},
                      {"name": "pins", "points": [0, 1, n - 2, n - 1]}], integrator,
                     common.make_options(tol=tol), n_gauss=gauss)

    def error(self, model, state, samples):
        from scipy.optimize import brentq
        q = state.q
        L = float(np.sum(np.linalg.norm(model.disc.tangent(q), axis=-1) * model.disc.gauss_w))
        D = self.D
        a = brentq(lambda a: 2 * a * np.sinh(D / (2 * a)) - L, 0.02, 100.0)
        xs = q[1:-1, 0]
        zc = a * np.cosh((xs - D / 2) / a) - a * np.cosh(D / (2 * a))
        return float(np.abs(q[1:-1, 2] - zc).max() / -zc.min())


class Stretch(Case):
    name = "stretch"
    L0, lam, EA, F, n = 0.2, 1e-3, 10.0, 0.1, 12

    def __init__(self, quick):
        super().__init__(quick)
        from scipy.optimize import brentq
        self.e = brentq(lambda e: self.EA * ((1 + e) ** 2 - 1) / 2 * (1 + e) - self.F, 0.0, 1.0)
        self.T = 0.3 if quick else 0.6
        self.dts = (0.02, 0.01) if quick else (0.02, 0.01, 0.005, 0.0025)

    def model(self, integrator, tol, gauss=4, n=None, tension=0.5):
        from knit_sim import Material, Model, Yarn
        n = n or self.n
        pts = _straight(n, self.L0)
        return Model([Yarn(pts, tension, 1e-3, self.lam)], Material(EA=self.EA, EI=1e-8),
                     ["stretching", "bending", {"name": "air_drag", "rate": 60.0},
                      {"name": "pins", "points": [0, 1]},
                      {"name": "load", "points": [n - 2], "force": [self.F, 0, 0], "ramp": 0.05}],
                     integrator, common.make_options(tol=tol), n_gauss=gauss)

    def error(self, model, state, samples):
        n = state.q.shape[0]
        u = state.q[n - 2, 0] - model.disc.rest_q[n - 2, 0]
        return abs(u / (self.e * self.L0) - 1)


CASES = {"taut": Taut, "catenary": Catenary, "stretch": Stretch}


def simulate_case(case: Case, integrator, dt, tol, budget_s, variant="", **spatial) -> Run:
    """One run through the adaptive Simulator (what a user runs: a failed step is retried at dt/2), sampled
    after every nominal step, bounded by a wall-time budget."""
    from knit_sim import Simulator
    run = Run(case.name, integrator, dt, tol, variant)
    sim = None
    t0 = time.perf_counter()
    try:
        model = case.model(integrator, tol, **spatial)
        sim = Simulator(model, case.initial(model), dt=dt, check_energy=False)
        samples = []
        nsteps = int(round(case.T / dt))
        t0 = time.perf_counter()
        with common.budget(budget_s):
            for k in range(nsteps):
                s = sim.advance(dt)
                if not np.all(np.isfinite(s.q)) or np.abs(s.q).max() > 1e3:
                    run.note = f"diverged at step {k}"
                    break
                samples.append(case.sample(model, s))
        run.wall = time.perf_counter() - t0
        if not run.note:
            run.error = case.error(model, s, samples)
    except common.BudgetExceeded as exc:
        run.wall, run.note = budget_s, str(exc)
    except Exception as exc:        # a typed engine error is a result here, not a crash of the bench
        run.wall = time.perf_counter() - t0
        run.note = f"{type(exc).__name__}: {str(exc)[:100]}"
    if sim is not None:
        run.steps, run.rejections = sim.steps, sim.rejections
    return run


def explicit_dts(case: Case, quick: bool):
    m = case.model("symplectic_euler", 1e-9)
    s = case.initial(m)
    crit = 2.0 / _omega_max(m, s.q)
    return crit, tuple(crit * np.array([0.9] if quick else [0.9, 0.45, 0.225]))


def analytic_sweep(rep, quick, budget_s):
    from knit_sim import INTEGRATORS
    runs, notes = [], []
    tols, _ = analytic_tols(quick)
    for name, cls in CASES.items():
        case = cls(quick)
        for integ in INTEGRATORS:
            if integ == "symplectic_euler":
                crit, dts = explicit_dts(case, quick)
                notes.append(f"{name}: symplectic Euler stability limit 2/omega_max = {crit:.3g} s")
                grid = [(dt, float("nan")) for dt in dts]
            else:
                grid = [(dt, tol) for tol in tols for dt in case.dts]
            for dt, tol in grid:
                r = simulate_case(case, integ, dt, tol if np.isfinite(tol) else None, budget_s)
                r.tol = tol
                runs.append(r)
                rep.progress(f"{name:8s} {integ:17s} dt={dt:.3g} tol={fmt(tol)}: error {fmt(r.error)} "
                             f"in {r.wall:.2f} s {r.note}")
    return runs, notes


def analytic_spatial(rep, quick, budget_s):
    """Spatial choices at a fine dt and tight tolerance (time error below the spatial one)."""
    runs = []
    choices = [("gauss", g) for g in ((3, 4) if quick else (2, 3, 4, 6))]
    choices += [("segments", n) for n in ((12,) if quick else (9, 15, 27, 51))]
    choices += [("tension", t) for t in ((1.0,) if quick else (0.1, 0.5, 1.0, 2.0))]
    for name in (("catenary",) if quick else ("taut", "catenary", "stretch")):
        case = CASES[name](quick)
        dt = min(case.dts)
        for kind, val in choices:
            kw = {"gauss": {"gauss": val}, "segments": {"n": val + 3}, "tension": {"tension": val}}[kind]
            r = simulate_case(case, "bdf2", dt, analytic_tols(quick)[1], budget_s, variant=f"{kind}={val}", **kw)
            runs.append(r)
            rep.progress(f"{name:8s} spatial {kind}={val}: error {fmt(r.error)} in {r.wall:.2f} s {r.note}")
    return runs


# -------------------------------------------------------------------------------------------------- jersey ---
def jersey_run(scene, fields, T, budget_s, progress, integrator=None, gauss=None, add=(), drop=(), frame=None):
    """(q at every frame up to T, rest q, wall s, steps, rejections, build s, note) of one run of the scene on these
    fields; a frame every `frame` s of sim time (default T / 10), the last at T."""
    sc = common.scene_with(scene, integrator=integrator, add=add, drop=drop)
    note = ""
    t0 = time.perf_counter()
    try:
        r = common.runner(sc, fields, gauss)
    except Exception as exc:       # e.g. a discretization the engine refuses: a result, not a crash
        return None, None, float("nan"), 0, 0, 0.0, f"{type(exc).__name__}: {str(exc)[-100:]}"
    build = time.perf_counter() - t0
    frame = frame or T / 10
    frames = []
    t0 = time.perf_counter()
    last = t0
    try:
        with common.budget(budget_s):
            while r.sim.state.t < T - 1e-9:
                r.advance(min(frame, T - r.sim.state.t))
                frames.append(r.sim.state.q.copy())
                if time.perf_counter() - last > 5:
                    last = time.perf_counter()
                    progress(f"    t={r.sim.state.t:.3f}/{T:g} s, {last - t0:.0f} s wall")
    except common.BudgetExceeded as exc:
        note = f"{exc} at t={r.sim.state.t:.3g} s"
    except Exception as exc:
        note = f"{type(exc).__name__}: {str(exc)[:120]}"
    wall = time.perf_counter() - t0
    frames = np.array(frames) if frames and not note else None
    return frames, r.model.disc.rest_q, wall, r.sim.steps, r.sim.rejections, build, note


def frame_errors(frames, ref, rest):
    """(RMS position error at the last frame, largest RMS error over the frames), both as a fraction of the
    reference's RMS displacement at the last frame (the measure of bench/bench_default_scene.py, per frame); NaN
    when either run did not finish."""
    if frames is None or ref is None:
        return float("nan"), float("nan")
    disp = max(float(np.sqrt(np.mean(np.sum((ref[-1] - rest) ** 2, axis=1)))), 1e-300)
    each = np.sqrt(np.mean(np.sum((frames - ref) ** 2, axis=2), axis=1)) / disp
    return float(each[-1]), float(each.max())


# A sudden pull: this load (N) on every control point of the bottom course, switched on at t = 0 (no ramp). At rest
# the hanging swatch moves about 1 um in 0.5 s, which no setting gets measurably wrong; the pull stretches it by
# tenths of a mm within the first frame, so the step that meets the jump and the equilibrium it reaches are measured.
PULL_N = (0.0, -0.01, 0.0)


def pulled_swatch():
    """hanging_swatch with the sudden pull on its bottom course."""
    from knit_sim.scene import load_scene
    return common.scene_with(load_scene("hanging_swatch"),
                             add=[("load", {"select": "bottom_row", "force": list(PULL_N)})])


def jersey_sweep(rep, n, quick, budget_s):
    from knit_sim.rest_input import RestInput
    scene = pulled_swatch()
    fields = common.jersey_fields(n, scene.geometry)
    T = 0.2 if quick else 0.5
    sdt = float(scene.integrator.get("dt", 0.05))
    from knit_sim.model import IntegratorOptions
    tname, tsweep, _, _ = common.tolerance()
    stol = float(scene.integrator.get(tname, IntegratorOptions.__dataclass_fields__[tname].default)) if tname else None
    ref_dt = sdt / (2 if quick else 8)
    tight = common.tight_options()
    # a frame every scene dt: every dt of the sweep and of the references divides it
    go = functools.partial(jersey_run, scene, fields, T, progress=rep.progress, frame=sdt)
    rep.progress(f"jersey {n}x{n}: reference {scene.integrator.get('name')} dt={ref_dt:g} s, {tight}, T={T:g} s")
    ref, rest, wall_ref, _, rej_ref, _, note_ref = go(4 * budget_s, integrator={"dt": ref_dt, **tight})
    if rest is None:                    # the reference could not even start: nothing to measure against
        rep.progress(f"jersey {n}x{n}: reference failed: {note_ref}")
        return None
    rep.progress(f"jersey {n}x{n}: reference check at dt={ref_dt / 2:g} s")
    ref2, _, wall_ref2, _, rej_ref2, _, note_ref2 = go(8 * budget_s, integrator={"dt": ref_dt / 2, **tight})
    disp = float(np.sqrt(np.mean(np.sum((ref2[-1] - rest) ** 2, axis=1)))) if ref2 is not None else float("nan")
    ref_conv, ref_conv_max = frame_errors(ref, ref2, rest)
    pull = RestInput.from_fields(fields).select("bottom_row").size
    info = {"n": n, "dofs": 3 * rest.shape[0], "T": T, "ref_dt": ref_dt, "ref_wall": wall_ref,
            "ref_conv": ref_conv, "ref_conv_max": ref_conv_max, "ref_rejections": (rej_ref, rej_ref2), "disp": disp,
            "note": note_ref or note_ref2, "scene_dt": sdt, "scene_tol": stol, "pull_points": pull,
            "scene_integrator": scene.integrator.get("name"), "tight": tight}
    rep.progress(f"jersey {n}x{n}: reference moves {fmt(ref_conv)} (at T) / {fmt(ref_conv_max)} (largest over the "
                 f"frames) of the RMS displacement ({disp * 1e3:.3g} mm) when dt halves")
    runs = []
    dts = (sdt, sdt / 2) if quick else (sdt, sdt / 2, sdt / 4)
    tols = (stol,) if quick else tsweep
    integs = ("bdf2", "implicit_euler") if quick else ("bdf2", "implicit_euler", "implicit_midpoint")
    for integ in integs:
        for tol in tols:
            for dt in dts:
                frames, _, wall, steps, rej, _, note = go(budget_s, integrator={"name": integ, "dt": dt,
                                                                                 **({tname: tol} if tname else {})})
                err, err_max = frame_errors(frames, ref, rest)
                if note_ref:                                    # an unfinished reference measures nothing
                    note = note or "reference unfinished: error not measured"
                elif err_max > 1:
                    note = f"diverged: RMS error {err_max:.3g} x the displacement"
                r = Run(f"jersey{n}", integ, dt, tol, error=err, wall=wall, steps=steps, rejections=rej, note=note)
                r.extra["max_error"] = err_max
                r.extra["default"] = (integ == scene.integrator.get("name") and dt == sdt and tol == stol)
                runs.append(r)
                rep.progress(f"jersey {n}x{n} {integ:17s} dt={dt:g} tol={tol:g}: error {fmt(err)} at T, "
                             f"{fmt(err_max)} largest, in {wall:.2f} s, {rej} rejected {note}")
    # explicit: its stability limit on this swatch, and how far it gets within the budget
    from knit_sim import step as _step  # noqa: F401  (public API: the same step the sweep uses)
    try:
        sc = common.scene_with(scene, integrator={"name": "symplectic_euler"})
        rr = common.runner(sc, fields)
        w = _power_omega(rr.model)
        crit = 2.0 / w
        sc = common.scene_with(scene, integrator={"name": "symplectic_euler", "dt": 0.9 * crit})
        rr = common.runner(sc, fields)
        t0 = time.perf_counter()
        sb = min(budget_s, 10.0)
        try:
            with common.budget(sb):
                while True:
                    rr.advance(rr.sim.dt * 100)
        except common.BudgetExceeded:
            pass
        except Exception as exc:
            info["explicit_note"] = f"{type(exc).__name__}: {str(exc)[:100]}"
        info["explicit"] = (crit, rr.sim.state.t, time.perf_counter() - t0, rr.sim.steps)
        rep.progress(f"jersey {n}x{n} symplectic_euler: stable dt {crit:.3g} s, reached t={rr.sim.state.t:.3g} s "
                     f"in {time.perf_counter() - t0:.1f} s wall")
    except Exception as exc:
        info["explicit_note"] = f"{type(exc).__name__}: {str(exc)[:100]}"
    return runs, info, (scene, fields, T)


def _power_omega(model, iters=40):
    from knit_sim import StepContext
    q = model.disc.rest_q
    K = model.hessian(q, StepContext.explicit(0.0, np.zeros_like(q)), psd=True)
    x = np.random.default_rng(0).standard_normal(q.shape)
    lam = 0.0
    for _ in range(iters):
        y = model.mass.solve((K @ x.ravel()).reshape(q.shape))
        lam = float(np.linalg.norm(y) / np.linalg.norm(x))
        x = y / np.linalg.norm(y)
    return np.sqrt(lam)


def jersey_spatial(rep, scene, fields, T, n, quick, budget_s):
    """Gauss points and contact on the jersey at the scene's dt and the tightest tolerance of the sweep:
    difference to the finest choice."""
    tname, tsweep, _, _ = common.tolerance()
    integ = {**({tname: tsweep[-1]} if tname else {}), "max_newton": 50}
    runs = []
    gs = (3, 4) if quick else (2, 3, 4, 6)
    finest = max(gs)
    res = {}
    for g in gs:
        res[g] = jersey_run(scene, fields, T, budget_s, rep.progress, integ, gauss=g)
        rep.progress(f"jersey {n}x{n} gauss={g}: {res[g][2]:.2f} s {res[g][6]}")
    for g in gs:
        q, rest, wall, steps, rej, _, note = res[g]
        qf = res[finest][0]
        err = frame_errors(q, qf, rest)[0]
        wall = wall if np.isfinite(wall) else 0.0
        runs.append(Run(f"jersey{n}", str(scene.integrator.get("name")), float(scene.integrator["dt"]), tsweep[-1],
                        f"gauss={g}", err, wall, steps, rej, note))
    k = 1e4
    on = jersey_run(scene, fields, T, budget_s, rep.progress, integ, add=[("contact", {"stiffness": k})])
    off = res[4] if 4 in res else res[finest]
    err = frame_errors(off[0], on[0], on[1])[0]
    runs.append(Run(f"jersey{n}", str(scene.integrator.get("name")), float(scene.integrator["dt"]), tsweep[-1],
                    "contact off (vs on)", err, off[2], off[3], off[4], off[6]))
    runs.append(Run(f"jersey{n}", str(scene.integrator.get("name")), float(scene.integrator["dt"]), tsweep[-1],
                    f"contact on (k={k:g} N/m)", 0.0, on[2], on[3], on[4], on[6]))
    rep.progress(f"jersey {n}x{n} contact on: {on[2]:.2f} s {on[6]}; off differs by {fmt(err)}")
    return runs


# ---------------------------------------------------------------------------------------------------- plots ---
COLORS = {"symplectic_euler": "tab:gray", "implicit_euler": "tab:blue", "bdf2": "tab:red",
          "implicit_midpoint": "tab:green"}
MARKERS = ["o", "s", "^", "D", "v", "P"]


def _wp_axes(ax, runs, title, xlabel="wall time (s)", ylabel="error"):
    tols = sorted({r.tol for r in runs if np.isfinite(r.tol)})
    for integ in COLORS:
        sel = [r for r in runs if r.integrator == integ]
        groups = {}
        for r in sel:
            groups.setdefault(r.tol if np.isfinite(r.tol) else None, []).append(r)
        for tol, rs in groups.items():
            rs = [r for r in sorted(rs, key=lambda r: -r.dt) if r.ok and r.error > 0]
            if not rs:
                continue
            mk = MARKERS[tols.index(tol) % len(MARKERS)] if tol is not None else "x"
            lab = f"{integ}" + (f", tol {tol_label(tol)}" if tol is not None else " (dt < stability limit)")
            ax.loglog([r.wall for r in rs], [r.error for r in rs], marker=mk, color=COLORS[integ], lw=1,
                      ms=4, label=lab, alpha=0.85)
            for r in rs:
                if r.extra.get("default"):
                    ax.loglog([r.wall], [r.error], marker="*", ms=14, color="gold", mec="k", zorder=5,
                              label="scene default")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.tick_params(labelsize=7)
    h, lab = ax.get_legend_handles_labels()
    seen = {}
    for hh, ll in zip(h, lab):
        seen.setdefault(ll, hh)
    ax.legend(seen.values(), seen.keys(), fontsize=5.5, loc="best")


ERROR_LABEL = {"taut": "|f / f_exact - 1|", "catenary": "max |z - z_catenary| / sag",
               "stretch": "|u_end / u_exact - 1|"}


# ------------------------------------------------------------------------------------------------ command ---
def add_arguments(p):
    p.add_argument("--sizes", default=None, help="jersey sizes n (n x n), comma separated (default 10,20; "
                   "--quick: 3)")
    p.add_argument("--budget", type=float, default=None, help="wall-time budget per run, s (default 120; "
                   "--quick 5)")
    p.add_argument("--skip-analytic", action="store_true")
    p.add_argument("--skip-jersey", action="store_true")


def run(args, argv) -> int:
    quick = args.quick
    rep = common.Report("accuracy", args.out, argv)
    budget_s = args.budget or (5.0 if quick else 120.0)
    sizes = [int(s) for s in (args.sizes or ("3" if quick else "10,20")).split(",")]
    figs_ok = []
    if not args.skip_analytic:
        small = min(budget_s, 0.5 if quick else 10.0)   # small models: a run over 10 s is a failure
        runs, notes = analytic_sweep(rep, quick, small)
        spatial = analytic_spatial(rep, quick, small)
        fig, axes = common.new_figure(3, 1, width=4.6)
        for ax, name in zip(axes[0], CASES):
            _wp_axes(ax, [r for r in runs if r.case == name], f"{name}: every integrator, dt x Newton tol",
                     ylabel=ERROR_LABEL[name])
        rep.add_figure(fig, "analytic", "Error against wall time on the analytic cases; one line per integrator "
                       "and Newton tolerance, the points along it are the dt sweep (largest dt left).")
        fig, axes = common.new_figure(3, 1, width=4.6)
        for ax, name in zip(axes[0], ("taut", "catenary", "stretch")):
            for kind, mk in (("gauss", "o"), ("segments", "s"), ("tension", "^")):
                rs = [r for r in spatial if r.case == name and r.variant.startswith(kind) and r.ok]
                if rs:
                    ax.loglog([r.wall for r in rs], [max(r.error, 1e-16) for r in rs], marker=mk, lw=1,
                              label=kind)
                    for r in rs:
                        ax.annotate(r.variant.split("=")[1], (r.wall, max(r.error, 1e-16)), fontsize=6)
            ax.set_title(f"{name}: spatial choices (bdf2, finest dt, tol {tol_label(analytic_tols(quick)[1])})",
                         fontsize=8)
            ax.set_xlabel("wall time (s)", fontsize=8)
            ax.set_ylabel(ERROR_LABEL[name], fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=6)
            ax.tick_params(labelsize=7)
        rep.add_figure(fig, "spatial", "Spatial choices on the analytic cases: Gauss points per segment, "
                       "segments per yarn, Catmull-Rom tension (value next to each point).")
        rep.section("## Analytic cases\n\n" + "\n".join(f"- {n}" for n in notes) + "\n\n" + rep.table(
            ["case", "integrator", "dt (s)", "Newton tol (m)", "error", "wall (s)", "steps", "rejected", "note"],
            [(r.case, r.integrator, fmt(r.dt), fmt(r.tol), fmt(r.error), f"{r.wall:.3f}", r.steps, r.rejections,
              r.note[:80])
             for r in runs]))
        rep.section(f"## Spatial choices (analytic cases, bdf2 at the finest dt, Newton tolerance "
                    f"{tol_label(analytic_tols(quick)[1])})\n\n" + rep.table(
            ["case", "choice", "error", "wall (s)", "note"],
            [(r.case, r.variant, fmt(r.error), f"{r.wall:.3f}", r.note[:80]) for r in spatial]))
        figs_ok.append("analytic")
    elif (kept := _kept_analytic(rep.out / "accuracy.md")):
        rep.section(kept)
    if not args.skip_jersey:
        fig, axes = common.new_figure(len(sizes), 2, width=5.2)
        for col, n in enumerate(sizes):
            swept = jersey_sweep(rep, n, quick, budget_s)
            if swept is None:
                rep.section(f"## {n}x{n} jersey: the reference run failed (see the progress log); nothing measured")
                continue
            runs, info, ctx = swept
            spatial = jersey_spatial(rep, *ctx, n, quick, budget_s)
            title = f"{n}x{n} jersey ({info['dofs']} DoFs), pull {-PULL_N[1]:g} N x {info['pull_points']} points"
            _wp_axes(axes[0][col], runs, f"{title}\nerror at T = {info['T']:g} s", ylabel="RMS error at T / RMS displ.")
            _wp_axes(axes[1][col], [dataclasses.replace(r, error=r.extra["max_error"]) for r in runs],
                     f"{title}\nlargest error over the {info['scene_dt']:g} s frames",
                     ylabel="largest RMS error / RMS displ.")
            rep.section(_jersey_section(rep, n, runs, spatial, info))
        fig.tight_layout(rect=(0, 0.03, 1, 1))             # room for the stamp at the bottom
        rep.add_figure(fig, "jersey", "Work-precision on the jersey swatches under a sudden pull on the bottom "
                       "course: RMS position error against a converged reference over the wall time of the run, at T "
                       "(top) and the largest over the frames (bottom, every scene dt of sim time); the star is the "
                       "scene's own setting.")
    rep.finish()
    return 0


KEPT = "## Analytic part, kept from an earlier run (this run had --skip-analytic)"
ANALYTIC_HEADINGS = (KEPT, "## Analytic cases", "## Spatial choices (analytic")


def _kept_analytic(md_path):
    """The analytic sections (and their figures) of an earlier accuracy.md, stamped with that run, for a run with
    --skip-analytic that writes the same file: the jersey part is re-measured, the analytic part is kept."""
    try:
        old = md_path.read_text()
    except OSError:
        return ""
    head = old.split("\n## ", 1)[0]
    stamp = [ln.rstrip() for ln in head.splitlines() if ln.startswith(("Command:", "Machine:"))]
    blocks = head.split("\n\n")
    figs = [blk + ("\n\n" + nxt if nxt.startswith("*") else "")          # a figure and its caption
            for blk, nxt in zip(blocks, blocks[1:] + [""]) if blk.startswith(("![analytic]", "![spatial]"))]
    parts = ["## " + p for p in old.split("\n## ")[1:] if ("## " + p).startswith(ANALYTIC_HEADINGS)]
    if not parts or parts[0].startswith(KEPT):        # nothing to keep, or kept once already with its stamp
        return "\n".join(parts)
    return KEPT + "\n\n" + "  \n".join(stamp) + "\n\n" + "\n\n".join(figs) + "\n\n" + "\n".join(parts)


def _jersey_section(rep, n, runs, spatial, info):
    base = next((r for r in runs if r.extra.get("default")), None)
    ratio = lambda r: fmt(r.wall / base.wall) if base and base.wall > 0 else "—"  # noqa: E731
    ex = info.get("explicit")
    exp_line = (f"- symplectic Euler: stability limit 2/omega_max = {ex[0]:.3g} s (power iteration); "
                f"reached t = {ex[1]:.3g} s of {info['T']:g} s in {ex[2]:.1f} s wall ({ex[3]} steps)"
                + (f"; stopped by {info['explicit_note']}" if info.get("explicit_note") else "")
                if ex else f"- symplectic Euler: {info.get('explicit_note', 'not run')}")
    pareto = _pareto([r for r in runs if r.ok])
    rows = [(r.integrator, fmt(r.dt), fmt(r.tol), fmt(r.error), fmt(r.extra["max_error"]), f"{r.wall:.2f}", ratio(r),
             r.steps, r.rejections, ("**default** " if r.extra.get("default") else "")
             + ("pareto " if r in pareto else "") + r.note[:70]) for r in runs]
    return (
        f"## {n}x{n} jersey, hanging_swatch settings and a sudden pull, T = {info['T']:g} s ({info['dofs']} DoFs)\n\n"
        f"- the case: the scene as shipped (gravity ramped over 0.1 s, top course pinned) plus a load of "
        f"{list(PULL_N)} N on each of the {info['pull_points']} control points of the bottom course, switched on at "
        f"t = 0; RMS displacement at T {info['disp'] * 1e3:.3g} mm (the at-rest swatch of earlier runs moved 0.3 um "
        f"(10x10) and 1.2 um (20x20) RMS in 0.5 s, which no implicit setting got measurably wrong)\n"
        f"- reference: {info['scene_integrator']} dt = {info['ref_dt']:g} s, {info['tight']} "
        f"({info['ref_wall']:.1f} s wall, rejected steps {info['ref_rejections'][0]}, at dt/2 "
        f"{info['ref_rejections'][1]}); converged: the same run at dt/2 differs by {fmt(info['ref_conv'])} of the RMS "
        f"displacement at T and by {fmt(info['ref_conv_max'])} at most over the frames"
        f"{' — ' + info['note'] if info['note'] else ''}\n{exp_line}\n"
        f"- error: RMS position error against the reference as a fraction of the RMS displacement at T; `at T` and "
        f"`largest` over the frames (every {info['scene_dt']:g} s of sim time); wall ratio against the scene's own "
        f"settings ({info['scene_integrator']}, dt {info['scene_dt']:g} s, tol {tol_label(info['scene_tol'])}) in "
        f"this run; `pareto` (on the error at T) = no other run is both faster and more accurate\n\n"
        + rep.table(["integrator", "dt (s)", "Newton tol", "error at T", "largest error", "wall (s)",
                     "× default wall", "steps", "rejected", "note"], rows)
        + "\nSpatial choices at the scene's dt, the sweep's tightest tolerance (error at T = difference to the finest "
          "choice; for contact: between off and on):\n\n"
        + rep.table(["choice", "difference", "wall (s)", "× default wall", "rejected", "note"],
                    [(r.variant, fmt(r.error), f"{r.wall:.2f}", ratio(r), r.rejections, r.note[:70])
                     for r in spatial]))


def _pareto(runs):
    out = []
    for r in runs:
        if not any(o is not r and o.wall <= r.wall and o.error <= r.error and (o.wall < r.wall or o.error < r.error)
                   for o in runs):
            out.append(r)
    return out
