"""knit bench fabric: uniaxial tensile tests of plain jersey (scene tensile_jersey_wale, and the same sample clamped
at its edge wales for the course direction),
force per unit width against strain, with sliding bindings off and on, overlaid on measured jersey curves; prints
the ratio ours / measured at 10, 20 and 50 % strain and the wale / course stiffness ratio.

Strain is the clamp separation over its rest value minus 1 (the measured data's definition); the force is the
quasi-static pull the moving clamp applies to the fabric along the pull; the width is the sample's rest extent
across the pull. The clamp moves out at the scene's speed (here without the scene's way back).

Measured data (MEASURED): Singal et al., "Programming mechanics in knitted materials, stitch by stitch",
Nat. Commun. 15:2622 (2024), public data sabetta/stitch-by-stitch, reduced as median force per width of five
videos; X = course direction, Y = wale direction. The load-cell unit is taken to be N.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Optional

import numpy as np

from . import common
from .common import fmt

# N/mm at 10, 20, 50 % strain (None: not reached in the test)
MEASURED = {
    "acrylic": {"course": (0.0203, 0.043, 0.206), "wale": (0.0685, 0.165, None)},
    "pearl cotton 3/2": {"course": (0.0115, 0.0274, 0.126), "wale": (0.0744, 0.270, None)},
}
STRAINS = (0.10, 0.20, 0.50)
MAX_STRAIN = {"course": 0.55, "wale": 0.25}     # the measured tests went to 0.62 (course) and 0.22-0.28 (wale)


def tensile(direction: str, sliding: bool, friction: float, max_strain: float, size, every: float, budget_s,
            progress, contact: float = 0.0, smoothing: float = 0.0, bending: Optional[float] = None) -> dict:
    """One tensile run: {'strain': [...], 'fw': [...] N/mm, 'note', 'wall', 'rejections', 'rebinds', 'EI'}.
    contact > 0 adds yarn-yarn contact of that stiffness (N/m); bending replaces the scene's EI (N m^2)."""
    from knit_sim.scene import EffectSpec, load_scene
    scene = load_scene("tensile_jersey_wale")
    if bending is not None:
        scene = dataclasses.replace(scene, material={**scene.material, "EI": float(bending)})
    effects = []
    for e in scene.effects:
        p = dict(e.params)
        if e.name == "bindings":
            p.update(sliding=sliding, friction=friction)
        if e.name == "prescribed_motion":
            p.update(mode="linear")
            p.pop("period", None)
            if direction == "course":        # the same sample clamped at its edge wales, pulled along x
                p.update(select="right_column", velocity=[float(np.linalg.norm(p["velocity"])), 0.0, 0.0])
        if e.name == "pins" and direction == "course":
            p.update(select="left_column")
        effects.append(dataclasses.replace(e, params=p))
    integrator = dict(scene.integrator)
    if contact > 0:
        effects.append(EffectSpec("contact", {"stiffness": float(contact), "smoothing": float(smoothing)}))
        integrator["max_newton"] = 16     # contact pairs come and go: Newton converges linearly, give it iterations
    scene = dataclasses.replace(scene, effects=tuple(effects), integrator=integrator)
    fields = common.pattern_fields(scene, size)
    out = {"strain": [0.0], "fw": [0.0], "note": "", "rejections": 0, "rebinds": 0}
    t0 = time.perf_counter()
    r = common.runner(scene, fields)
    pull = next(c for c in r.model.constraints if c.name == "prescribed_motion")
    speed = float(np.linalg.norm(pull.vel))
    axis = int(np.argmax(np.abs(pull.vel)))
    rest = r.model.disc.rest_q
    fixed = next(c for c in r.model.constraints if c.name == "pins")
    length = float(rest[pull.points, axis].mean() - rest[fixed.G.indices, axis].mean())
    width = float(np.ptp(rest[:, 1 - axis]))                       # m, across the pull, in the fabric plane
    T = max_strain * abs(length) / speed
    try:
        with common.budget(budget_s):
            while r.sim.state.t < T - 1e-9:
                r.advance(min(every, T - r.sim.state.t))
                t = r.sim.state.t
                f = float(r.reaction_forces()["prescribed_motion"] @ (pull.vel / speed))
                out["strain"].append(pull.s(t) * speed / abs(length))
                out["fw"].append(f / (width * 1e3))
                if len(out["strain"]) % 10 == 0:
                    progress(f"    strain {100 * out['strain'][-1]:5.1f} %  {out['fw'][-1]:.4f} N/mm  "
                             f"wall {time.perf_counter() - t0:6.1f} s")
    except common.BudgetExceeded as exc:
        out["note"] = f"{exc} at {100 * out['strain'][-1]:.0f} % strain"
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, reported
        out["note"] = f"{type(exc).__name__}: {str(exc)[:120]}"
    out.update(wall=time.perf_counter() - t0, rejections=r.sim.rejections, EI=scene.material.get("EI"),
               rebinds=common.counters(r.sim).get("rebinds", 0), length=abs(length), width=width,
               points=r.model.n_points)
    return out


def at(run: dict, strain: float):
    s, f = np.asarray(run["strain"]), np.asarray(run["fw"])
    return float(np.interp(strain, s, f)) if s[-1] >= strain - 1e-9 else None


def add_arguments(p):
    p.add_argument("--friction", type=float, default=0.3, help="yarn-yarn Coulomb friction of sliding bindings "
                   "(default 0.3, within the measured 0.23-0.48)")
    p.add_argument("--size", type=int, default=None, help="n x n jersey sample in place of the scenes' 12 x 12 "
                   "(--quick: 4)")
    p.add_argument("--budget", type=float, default=None, help="wall-time budget per run, s (default 900; "
                   "--quick 20)")
    p.add_argument("--contact", type=float, default=0.0, help="yarn-yarn contact stiffness, N/m (default 0: "
                   "no contact, as the scene)")
    p.add_argument("--smoothing", type=float, default=3e-4, help="contact smoothing, m (with --contact)")
    p.add_argument("--bending", type=float, default=None, help="yarn bending stiffness EI, N m^2, in place of "
                   "the scene's (the data set does not give it: a fit parameter)")
    p.add_argument("--directions", default="course,wale", help="comma-separated: course, wale (a fit runs one)")
    p.add_argument("--data", default="pearl cotton 3/2", choices=sorted(MEASURED),
                   help="measured curves to compare with (the scenes' yarn is a pearl cotton 3/2)")


def run(args, argv) -> int:
    quick = args.quick
    size = args.size or (4 if quick else None)
    budget_s = args.budget or (20.0 if quick else 900.0)
    rep = common.Report("fabric", args.out, argv)
    runs = {}
    directions = [d.strip() for d in args.directions.split(",") if d.strip()]
    if not directions or set(directions) - {"course", "wale"}:
        raise SystemExit(f"knit bench fabric: --directions takes course and/or wale, got {args.directions!r}")
    for direction in directions:
        for sliding in (False, True):
            label = f"{direction}, sliding {'on' if sliding else 'off'}"
            rep.progress(label)
            max_strain = 0.05 if quick else MAX_STRAIN[direction]
            runs[(direction, sliding)] = res = tensile(direction, sliding, args.friction, max_strain, size,
                                                       0.1 if quick else 0.5, budget_s, rep.progress, args.contact,
                                                       args.smoothing, args.bending)
            rep.progress(f"  {label}: to {100 * res['strain'][-1]:.0f} % strain in {res['wall']:.0f} s, "
                         f"{res['rejections']} rejected steps, {res['rebinds']} re-bindings {res['note']}")

    data = MEASURED[args.data]
    fig, axes = common.new_figure(2, 1, width=5.0)
    for ax, direction in zip(axes[0], ("course", "wale")):
        if direction not in directions:
            ax.set_visible(False)
            continue
        for sliding, style in ((False, "--"), (True, "-")):
            res = runs[(direction, sliding)]
            ax.plot(100 * np.asarray(res["strain"]), res["fw"], style,
                    label=f"ours, sliding {'on' if sliding else 'off'}")
        for name, curves in MEASURED.items():
            pts = [(100 * s, v) for s, v in zip(STRAINS, curves[direction]) if v is not None]
            ax.plot(*zip(*pts), "o:", label=f"measured, {name}")
        ax.set_xlabel("strain (%)", fontsize=8)
        ax.set_ylabel("force per width (N/mm)", fontsize=8)
        ax.set_title(f"jersey, {direction} direction", fontsize=9)
        ax.legend(fontsize=6)
        ax.tick_params(labelsize=7)
    rep.add_figure(fig, "tensile", "Force per width against strain: ours (sliding off dashed, on solid) and "
                   "measured plain jersey (Singal et al. 2024).")

    rows = []
    for (direction, sliding), res in runs.items():
        ours = [at(res, s) for s in STRAINS]
        meas = data[direction]
        ratio = [fmt(o / m) if o is not None and m else "—" for o, m in zip(ours, meas)]
        rows.append([direction, "on" if sliding else "off", *[fmt(o) for o in ours], *ratio,
                     res["rejections"], res["rebinds"], f"{res['wall']:.0f}", res["note"] or "—"])
    rep.section("## Force per width (N/mm) and the ratio ours / measured (" + args.data + ")\n\n" + rep.table(
        ["direction", "sliding", "10 %", "20 %", "50 %", "÷ meas. 10 %", "÷ meas. 20 %", "÷ meas. 50 %",
         "rejected steps", "re-bindings", "wall (s)", "note"], rows))
    ratios = []
    for sliding in (False, True) if len(directions) == 2 else ():
        c, w = runs[("course", sliding)], runs[("wale", sliding)]
        for s in STRAINS[:2]:
            vc, vw = at(c, s), at(w, s)
            ratios.append(["on" if sliding else "off", f"{100 * s:.0f} %", fmt(vw / vc) if vc and vw else "—"])
    meas = [f"{name}: " + ", ".join(fmt(c["wale"][i] / c["course"][i]) for i in range(2))
            for name, c in MEASURED.items()]
    rep.section("## Wale / course force ratio\n\n" + rep.table(["sliding", "strain", "ours"], ratios)
                + "\nMeasured (10 %, 20 %): " + "; ".join(meas) + ".\n")
    c = runs[(directions[0], True)]
    contact = f"yarn-yarn contact {args.contact:g} N/m" if args.contact > 0 else "no yarn-yarn contact"
    rep.section(f"Sample: {c['points']} control points, {1e3 * c['length']:.1f} mm between the {directions[0]} "
                f"clamps, {1e3 * c['width']:.1f} mm wide; friction {args.friction}; {contact}; EI {c['EI']} N m^2.\n")
    rep.finish()
    return 0
