"""Force-extension of a scene with prescribed motion (default: rib_stretch), in-process, with progress.

Usage: tools/run.sh python bench/force_extension.py [--scene rib_stretch] [--every 0.1]
Prints extension (m) against the pull the moving clamp applies to the fabric (N) and writes a CSV next to it.
"""
import argparse
import time

import numpy as np

import knit_geometry as kg
import knit_topology as kt
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="rib_stretch")
    ap.add_argument("--every", type=float, default=0.1, help="s of sim time between samples")
    ap.add_argument("--csv", default="force_extension.csv")
    args = ap.parse_args()
    scene = load_scene(args.scene)
    topo = kt.load_named(scene.pattern["tying"])
    rest = kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry))
    runner = SimRunner(scene)
    runner.load_rest(kg.to_fields(rest))
    pull = next(c for c in runner.model.constraints if c.name == "prescribed_motion")
    direction = pull.vel / np.linalg.norm(pull.vel)
    rows, t0 = [], time.perf_counter()
    print(f"{scene.name}: {runner.model.n_points} control points; t (s), extension (mm), pull (N), wall (s)")
    while not runner.done:
        runner.advance(args.every)
        t = runner.sim.state.t
        ext = float(pull.s(t) * np.linalg.norm(pull.vel))
        force = float(runner.reaction_forces()["prescribed_motion"] @ direction)
        rows.append((t, ext, force))
        print(f"  {t:5.2f}  {ext * 1e3:6.2f}  {force:9.4f}  {time.perf_counter() - t0:6.1f}", flush=True)
    np.savetxt(args.csv, np.array(rows), delimiter=",", header="t_s,extension_m,pull_N", comments="")
    print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
