"""Default scene (20x20 jersey, continuous yarn) on the real rest state: real-time factor and RMS position error.

Usage: tools/run.sh python bench/bench_default_scene.py [--T 1.0] [--ref-dt 0.01] [--scene hanging_swatch]
Against another engine (e.g. a checkout of an older commit at DIR): prefix the command with
PYTHONPATH=DIR/src/knit_sim:DIR/src/knit_spline:DIR/src/knit_geometry:DIR/src/knit_topology:$PYTHONPATH inside tools/run.sh bash -c.
The error is measured against a run of the same scene with a small step and Newton converged to 1e-9 m\n(the baseline, in the same run):
RMS over control points of |q - q_ref| at time T, as a percentage of the RMS displacement |q_ref - q_rest|.
"""
import argparse
import time

import numpy as np
import yaml

import knit_geometry as kg
import knit_topology as kt
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene, parse_scene


def run(scene_doc, dt, T, fields, converged=False):
    doc = yaml.safe_load(yaml.safe_dump(scene_doc))
    if dt:
        doc["integrator"]["dt"] = dt
    if converged:  # the reference: Newton converged far below the scene's tolerance, so the error is the scene's
        from knit_sim.model import IntegratorOptions
        names = IntegratorOptions.__dataclass_fields__
        doc["integrator"] = {k: v for k, v in doc["integrator"].items() if k in ("name", "dt")}
        doc["integrator"].update({"rtol": 1e-9, "max_newton": 30} if "rtol" in names
                                 else {"newton_tol": 1e-9, "max_newton": 100})
    runner = SimRunner(parse_scene(yaml.safe_dump(doc)))
    t0 = time.perf_counter()
    runner.load_rest(fields)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    done = 0.0
    while done < T - 1e-12:  # chunks as the sim node does, with progress
        # chunks as the sim node paces: whole multiples of dt (a short step would refactorize)
        dt_ = runner.sim.dt
        chunk = min(dt_ * max(1, round(0.25 / dt_)), T - done)
        runner.advance(chunk)
        done += chunk
        print(f"  dt={runner.sim.dt:g}: t={done:.2f} s ({time.perf_counter() - t0:.1f} s wall)", flush=True)
    wall = time.perf_counter() - t0
    m = runner.model
    timers = getattr(runner.sim, "timers", None) or m.timers          # the new engine keeps them in the solver data
    counters = getattr(runner.sim, "counters", None) or m.counters
    return runner.sim.state.q.copy(), m.disc.rest_q, build, wall, counters["factorizations"], timers


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="hanging_swatch")
    ap.add_argument("--T", type=float, default=1.0, help="simulated seconds")
    ap.add_argument("--ref-dt", type=float, default=0.01)
    args = ap.parse_args()
    scene = load_scene(args.scene)
    doc = yaml.safe_load(open(scene.source))
    fields = kg.to_fields(kg.build_rest_state(kt.load_named(scene.pattern["tying"]),
                                              kg.GeometryParams(**scene.geometry)))
    print(f"scene {scene.name}: dt {scene.integrator.get('dt')} s, {args.T} s simulated")
    q, rest, build, wall, nfact, timers = run(doc, None, args.T, fields)
    print(f"reference dt {args.ref_dt} s, Newton to 1e-9 m:")
    q_ref, _, _, wall_ref, _, _ = run(doc, args.ref_dt, args.T, fields, converged=True)
    disp = np.sqrt(np.mean(np.sum((q_ref - rest) ** 2, axis=1)))
    err = np.sqrt(np.mean(np.sum((q - q_ref) ** 2, axis=1)))
    fact = timers.get("factorization", 0.0)
    print(f"\n{scene.name}: {q.shape[0]} control points, model build {build:.2f} s")
    print(f"  scene dt {scene.integrator.get('dt')} s: {wall:.2f} s wall for {args.T} s -> real-time factor "
          f"{args.T / wall:.2f} (steady state, without {nfact} factorizations = {fact:.2f} s: "
          f"{args.T / max(wall - fact, 1e-9):.2f})")
    print(f"  reference dt {args.ref_dt} s: {wall_ref:.2f} s wall -> scene is {wall_ref / wall:.1f} x faster")
    print(f"  RMS position error {err * 1e6:.2f} um = {100 * err / disp:.2f} % of the RMS displacement "
          f"({disp * 1e3:.3f} mm)")


if __name__ == "__main__":
    main()
