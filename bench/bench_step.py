"""Real-time factor of the 20x20 jersey-like swatch (synthetic bindings until knit_geometry delivers real ones)
hanging from its top row: gravity + stretching + bending + bindings at wool-like stiffness (E = 1 GPa).

Prints, per integrator/dt: wall time per step, real-time factor (sim s / wall s), Newton iterations, RMS position
error against a reference run (bdf2 at the smallest dt / 8; its own convergence is printed too), and the ratio of its real-time factor to
the baseline measured in the same run: symplectic Euler at its stable dt (2/omega_max of M^-1 K, power iteration).

    .venv/bin/python bench/bench_step.py [--duration 0.5] [--rows 20] [--stitches 20] [--real]
--real also runs the sim node's default scene on the real knit_geometry jersey20 rest state (see real_jersey).
Speed goals live here, never in tests.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", "knit_sim"))

from knit_sim import WOOL, Model, StepContext, step  # noqa: E402
from knit_sim.synthetic import binding_spec, jersey_like  # noqa: E402


RAMP = 0.1   # s: gravity switched on smoothly (a step load rings at ~1e5-1e7 rad/s with an amplitude equal to
             # the static sag; no practical dt resolves that, so accuracy is measured on the smooth response)


def scene(rows, stitches, integrator, extra=()):
    yarns, b = jersey_like(rows, stitches)
    n = yarns[0].points.shape[0]
    effects = [{"name": "gravity", "ramp": RAMP}, "stretching", "bending", binding_spec(b), {"name": "pins", "points": list(range(n))},
               *extra]
    return Model(yarns, WOOL, effects, integrator)


def run(model, dt, duration, sample_every):
    s = model.initial_state()
    nsteps = int(round(duration / dt))
    traj, iters = [], 0
    t0 = time.perf_counter()
    for k in range(nsteps):
        s, info = step(model, s, dt)
        if not info.ok:
            raise RuntimeError(f"step {k} failed: {info.reason}")
        iters += info.newton_iterations
        if (k + 1) % sample_every == 0:
            traj.append(s.q.copy())
    wall = time.perf_counter() - t0
    return np.array(traj), wall, iters / nsteps, info


def omega_max(model):
    q = model.disc.rest_q
    K = model.hessian(q, StepContext.explicit(0.0, np.zeros_like(q)), psd=True)
    x = np.random.default_rng(0).standard_normal(q.shape)
    lam = 0.0
    for _ in range(60):
        y = model.mass.solve((K @ x.ravel()).reshape(q.shape))
        lam = float(np.linalg.norm(y) / np.linalg.norm(x))
        x = y / np.linalg.norm(y)
    return np.sqrt(lam)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--rows", type=int, default=20)
    ap.add_argument("--stitches", type=int, default=20)
    ap.add_argument("--dts", type=str, default="0.05,0.025,0.0125")
    ap.add_argument("--real", action="store_true")
    ap.add_argument("--quick", action="store_true", help="skip the reference self-convergence check")
    ap.add_argument("--damping-time", type=float, default=1e-5)
    args = ap.parse_args()
    rows, st = args.rows, args.stitches

    base = scene(rows, st, "symplectic_euler")
    w = omega_max(base)
    dt_se = 2.0 / w
    s = base.initial_state()
    step(base, s, dt_se)                       # factor the constant KKT outside the timing
    t0 = time.perf_counter()
    for _ in range(50):
        s, _ = step(base, s, dt_se, check_energy=False)
    se_wall = (time.perf_counter() - t0) / 50
    rtf_base = dt_se / se_wall
    print(f"# {rows}x{st} swatch: {base.n_points} control points, {3 * base.n_points} DoFs, "
          f"{base.n_constraints} constraint rows, EA={base.EA[0]:.3g} N, EI={base.EI[0]:.3g} N m^2")
    print(f"baseline symplectic_euler: omega_max={w:.3g} rad/s, stable dt={dt_se:.3g} s, "
          f"{se_wall * 1e3:.2f} ms/step, real-time factor {rtf_base:.3g}")

    dts = [float(x) for x in args.dts.split(",")]
    damped = ({"name": "damping", "relaxation_time": args.damping_time},)
    cases = [("bdf2", ()), ("implicit_euler", ()), ("bdf2", damped), ("implicit_euler", damped)]
    for method, extra in cases:
        if extra and method == "bdf2":
            print(f"# with internal (Kelvin-Voigt) damping, relaxation time {args.damping_time:g} s: damps the "
                  f"~1e7 rad/s stretch ringing, leaves modes below ~1e4 rad/s nearly undamped")
        ref_dt = min(dts) / 8
        mref = scene(rows, st, "bdf2", extra)
        ref, _, _, _ = run(mref, ref_dt, args.duration, int(round(max(dts) / ref_dt)))
        rest = mref.disc.rest_q
        disp = np.sqrt(np.mean(np.sum((ref - rest) ** 2, axis=-1)))
        if method == "bdf2" and not args.quick:
            # how converged is the reference itself? (undamped wool rings at ~1e7 rad/s, which no practical
            # implicit dt resolves: this sets the error floor of every run below)
            ref2, _, _, _ = run(scene(rows, st, "bdf2", extra), ref_dt / 2, args.duration, int(round(max(dts) / ref_dt * 2)))
            e2 = np.sqrt(np.mean(np.sum((ref2 - ref) ** 2, axis=-1)))
            print(f"reference bdf2 dt={ref_dt:.3g} s vs dt/2: RMS {e2:.2e} m = {100 * e2 / disp:.2f} % of RMS "
                  f"displacement {disp:.2e} m; swatch height {np.ptp(rest[:, 2]):.3f} m")
        for dt in dts:
            m = scene(rows, st, method, extra)
            s1, _ = step(m, m.initial_state(), dt)   # one-time factorizations (IE start-up, BDF2), reported
            step(m, s1, dt)                          # separately
            fac = m.timers["factorization"]
            traj, wall, it, info = run(m, dt, args.duration, int(round(max(dts) / dt)))
            err = np.sqrt(np.mean(np.sum((traj - ref) ** 2, axis=-1)))
            rtf = args.duration / wall
            print(f"{method:15s} dt={dt:.4g} s: {wall / (args.duration / dt) * 1e3:6.1f} ms/step, "
                  f"real-time factor {rtf:5.2f} (x{rtf / rtf_base:.3g} vs baseline), {it:.2f} Newton it/step, "
                  f"RMS error {err:.2e} m = {100 * err / disp:.2f} % of RMS displacement ({disp:.2e} m), "
                  f"factorization {fac:.2f} s once, residual {info.constraint_residual:.1e} m")
        print(f"  timers (last run, s): " + ", ".join(f"{k}={v:.3f}" for k, v in m.timers.items()))
    if args.real:
        real_jersey()


def real_jersey(duration=0.5):
    """The sim node's default scene (scenes/hanging_swatch.yaml settings): knit_geometry's jersey20 rest state,
    one continuous yarn, its bindings and orientation springs, effective EA = 20 N, EI = 5e-8 N m^2, Kelvin-Voigt
    damping 1 ms, air drag 5/s, top course pinned, implicit Euler dt = 0.01 s, newton_tol 1e-6 m, adaptive."""
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    sys.path[:0] = [os.path.join(root, "knit_geometry"), os.path.join(root, "knit_topology")]
    import knit_geometry
    import knit_topology
    from knit_sim import IntegratorOptions, Material, Simulator, binding_specs, yarns_from_rest_state
    rs = knit_geometry.build_rest_state(knit_topology.load_named("jersey20"))
    q = rs.points
    top = np.nonzero(q[:, 1] > q[:, 1].max() - 1e-3)[0]
    effects = [{"name": "gravity", "g": [0.0, -9.81, 0.0]}, "stretching", "bending",
               {"name": "damping", "relaxation_time": 1e-3}, {"name": "air_drag", "rate": 5.0},
               *binding_specs(rs.bindings), {"name": "pins", "points": top}]
    m = Model(yarns_from_rest_state(rs), Material(EA=20.0, EI=5e-8), effects, "implicit_euler",
              IntegratorOptions(newton_tol=1e-6, max_newton=8))
    sim = Simulator(m, dt=0.01)
    t0 = time.perf_counter()
    sim.advance(duration)
    wall = time.perf_counter() - t0
    print(f"real jersey20 (continuous yarn, {3 * m.n_points} DoFs, {m.n_constraints} constraint rows): "
          f"{duration} s simulated in {wall:.1f} s wall (real-time factor {duration / wall:.2f}), {sim.steps} steps, "
          f"{sim.rejections} rejected ({sim.last_rejection or '-'}), {m.counters['factorizations']} factorizations, "
          f"max displacement {np.abs(sim.state.q - m.disc.rest_q).max() * 1e3:.2f} mm, "
          f"residual {m.constraint_residual(sim.state.q, sim.state.t):.1e} m")


if __name__ == "__main__":
    main()
