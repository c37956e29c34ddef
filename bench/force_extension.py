"""Force-extension of a scene with prescribed motion (default: rib_stretch), in-process, with progress.

Usage: tools/run.sh python bench/force_extension.py [--scene rib_stretch] [--every 0.1] [--to 10]
                                                    [--speed 1e-3]
                                                    [--bindings '{"sliding": true, "friction": 0.3}']
Prints extension (m) against the pull the moving clamp applies to the fabric (N) and writes a CSV next to it; at the
end, where the elastic energy is (per effect) and how much longer the yarns' control polygons are than at rest (yarn
that has run out of slack is stretched).
--to pulls the clamp out in a straight line to that extension (mm) instead of the scene's own motion; --speed sets
the clamp's speed (m/s; the scene's own back-and-forth motion keeps its period, so its amplitude scales with it);
--bindings overrides the scene's binding parameters (sliding on or off, friction).
"""
import argparse
import dataclasses
import json
import time

import numpy as np

import knit_geometry as kg
import knit_topology as kt
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene


def scene_for(name, to_mm, bindings, exact=False, integrator=None, pointwise=None, speed=None):
    scene = load_scene(name)
    effects = []
    for e in scene.effects:
        p = dict(e.params)
        if e.name == "bindings" and bindings is not None:
            p.update(bindings)
        if e.name == "stretching" and exact:
            p.update(hessian="exact")
        if e.name == "stretching" and pointwise is not None:
            p.update(pointwise=pointwise)
        if e.name == "prescribed_motion" and speed is not None:
            v = np.asarray(p["velocity"], dtype=float)
            p.update(velocity=(v / np.linalg.norm(v) * speed).tolist())
        if e.name == "prescribed_motion" and to_mm:
            p.update(mode="linear")
            p.pop("period", None)
        effects.append(dataclasses.replace(e, params=p))
    scene = dataclasses.replace(scene, effects=tuple(effects))
    if integrator:
        scene = dataclasses.replace(scene, integrator={**scene.integrator, **integrator})
    if to_mm:
        speed = float(np.linalg.norm(next(e for e in effects if e.name == "prescribed_motion").params["velocity"]))
        scene = dataclasses.replace(scene, duration=to_mm * 1e-3 / speed)
    return scene


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="rib_stretch")
    ap.add_argument("--every", type=float, default=0.1, help="s of sim time between samples")
    ap.add_argument("--to", type=float, default=None, help="mm: pull out in a straight line to this extension")
    ap.add_argument("--bindings", type=json.loads, default=None, help="JSON: binding parameters to override")
    ap.add_argument("--exact", action="store_true", help="stretching keeps its exact Hessian (Newton through buckling)")
    ap.add_argument("--pointwise", type=float, default=None, help="stretching's pointwise share (0.003: mean-strain "
                    "stretching, no locking)")
    ap.add_argument("--integrator", type=json.loads, default=None, help="JSON: integrator settings to override")
    ap.add_argument("--speed", type=float, default=None, help="m/s: the clamp's speed (default the scene's)")
    ap.add_argument("--csv", default="force_extension.csv")
    args = ap.parse_args()
    if args.speed is not None and not args.speed > 0:
        ap.error(f"--speed must be > 0 m/s, got {args.speed}")
    scene = scene_for(args.scene, args.to, args.bindings, args.exact, args.integrator, args.pointwise, args.speed)
    topo = kt.load_named(scene.pattern["tying"])
    rest = kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry))
    runner = SimRunner(scene)
    runner.load_rest(kg.to_fields(rest))
    pull = next(c for c in runner.model.constraints if c.name == "prescribed_motion")
    direction = pull.vel / np.linalg.norm(pull.vel)
    rows, t0 = [], time.perf_counter()
    print(f"{scene.name}: {runner.model.n_points} control points, bindings {args.bindings or 'as the scene'}; "
          f"t (s), extension (mm), pull (N), wall (s)")
    while not runner.done:
        runner.advance(args.every)
        t = runner.sim.state.t
        ext = float(pull.s(t) * np.linalg.norm(pull.vel))
        force = float(runner.reaction_forces()["prescribed_motion"] @ direction)
        rows.append((t, ext, force))
        print(f"  {t:5.2f}  {ext * 1e3:6.2f}  {force:9.4f}  {time.perf_counter() - t0:6.1f}", flush=True)
    print(f"rejected steps: {runner.sim.rejections}")
    q, t = runner.sim.state.q, runner.sim.state.t
    energy = runner.model.potential_energies(q, t, runner.sim.state.aux)   # bending against its carried frame
    total = sum(v for v in energy.values() if v > 0) or 1.0
    print("elastic energy at the end: " + ", ".join(f"{k} {v:.3g} J ({100 * v / total:.0f} %)"
                                                   for k, v in energy.items() if v > 0))
    rest_q, offs = runner.model.disc.rest_q, runner.model.disc.yarn_offsets

    def polygon(x):   # summed over yarns: a control polygon never jumps from one yarn to the next
        seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
        seg[offs[1:-1] - 1] = 0.0
        return float(seg.sum())
    print(f"yarn control polygons: {100 * (polygon(q) / polygon(rest_q) - 1):+.2f} % against the rest state")
    np.savetxt(args.csv, np.array(rows), delimiter=",", header="t_s,extension_m,pull_N", comments="")
    print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
