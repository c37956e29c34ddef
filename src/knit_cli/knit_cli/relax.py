"""``knit relax [SCENE]``: the fabric's relaxed shape (knit_sim.relax) against its as-knitted rest state: courses
and wales per cm, loop width and height, the residual force and what the relaxation cost. The scene's pattern and
geometry, its effects without the surroundings (gravity, loads, air drag); `--set` overrides how much of its
knitted curvature the yarn keeps (bending `set`). Exit status 0 when the relaxation reached its force tolerance,
1 when it did not (the table still shows where it got), 2 for a bad scene."""
from __future__ import annotations

import argparse
import dataclasses
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default=None, help="built-in scene name or YAML path (default: the embedded "
                   "default, hanging_swatch)")
    p.add_argument("--set", type=float, default=None, dest="set_",
                   help="bending set: fraction of the knitted curvature the yarn keeps, 0..1 (default: the scene's)")
    p.add_argument("--force-tol", type=float, default=None, help="N, largest residual force per control point "
                   "(default: the scene's relax.force_tol, else 1e-6)")
    p.add_argument("--max-steps", type=int, default=None)
    p.add_argument("--budget", type=float, default=None, help="wall seconds (default: the scene's, else 10)")


def _scene(args):
    from knit_sim.scene import RELAX_DEFAULTS, EffectSpec, load_scene
    scene = load_scene(args.scene)
    if args.set_ is not None:
        effects = tuple(EffectSpec(e.name, {**e.params, "set": args.set_}) if e.name == "bending" else e
                        for e in scene.effects)
        scene = dataclasses.replace(scene, effects=effects)
    opts = {**RELAX_DEFAULTS, **scene.relax}
    for k, v in (("force_tol", args.force_tol), ("max_steps", args.max_steps), ("budget", args.budget)):
        if v is not None:
            opts[k] = v
    return scene, opts


def run(args) -> int:
    import knit_geometry as kg
    import knit_topology as kt
    from knit_sim.errors import KnitSimError
    from knit_sim.relax import fabric_shape, relax
    from knit_sim.rest_input import RestInput, build_model
    from knit_sim.scene import SceneError, integrator_settings
    try:
        scene, opts = _scene(args)
        profile = {"machine": scene.pattern["machine"]} if "machine" in scene.pattern else {}
        topo = (kt.load_file(scene.pattern["file"], **profile) if "file" in scene.pattern
                else kt.load_named(scene.pattern["tying"], **profile))
        rest = RestInput.from_fields(kg.to_fields(kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry))))
        model, _ = build_model(rest, scene)
        dt = integrator_settings(scene.integrator, scene.source)[1]
    except (KnitSimError, SceneError, ValueError, OSError) as exc:
        print(f"knit relax: {exc}", file=sys.stderr)
        return 2
    print(f"relaxing {scene.name}: {model.n_points} control points, {model.n_constraints} constraint rows, "
          f"force tolerance {opts['force_tol']:g} N", file=sys.stderr, flush=True)

    def progress(k, r, h, why):
        if h > 0 and (k <= 3 or k % 10 == 0):
            print(f"  step {k}: residual {r:.3g} N (h {h:.3g} s)", file=sys.stderr, flush=True)

    state, rep = relax(model, dt=dt, progress=progress, **opts)
    before, after = fabric_shape(rest, rest.points), fabric_shape(rest, state.q)
    print(f"\n{'':18}{'as knitted':>12}{'relaxed':>12}")
    for key, label, scale, fmt in (("courses_per_cm", "courses / cm", 1, ".3f"), ("wales_per_cm", "wales / cm", 1, ".3f"),
                                   ("loop_width", "loop width mm", 1e3, ".3f"),
                                   ("loop_height", "loop height mm", 1e3, ".3f")):
        if key in before:
            print(f"{label:18}{before[key] * scale:>12{fmt}}{after[key] * scale:>12{fmt}}")
    print(f"\nresidual force {rep.initial_residual:.3g} -> {rep.residual:.3g} N "
          f"({'converged' if rep.converged else 'NOT converged: ' + rep.reason}); {rep.steps} steps, "
          f"{rep.rejections} rejected, {rep.wall:.2f} s; RMS displacement {rep.moved * 1e3:.4g} mm")
    return 0 if rep.converged else 1
