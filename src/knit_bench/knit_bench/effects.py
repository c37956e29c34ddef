"""knit bench effects: on each shipped scene, each effect's share of step time (and the solver phases'), and
the speed-up from leaving each optional effect out -- what each effect costs, so a user can choose.

Required effects are those that make the scene what it is (the yarn's stretching, the stitch bindings, the
load: gravity, and the boundary conditions: pins, prescribed motion); every other effect of the scene is
optional and is left out once; contact, which no shipped scene uses, is added once. The speed-up is the
ratio of the full scene's step time to the variant's, both measured in the same run.
"""
from __future__ import annotations

import time

import numpy as np

from . import common
from .common import fmt

REQUIRED = {"stretching", "bindings", "gravity", "pins", "prescribed_motion"}
CONTACT = ("contact", {"stiffness": 1e4})       # N/m


def measure(scene, fields, steps, budget_s, progress, label, **kw):
    out = {"label": label, "note": "", "walls": []}
    t0 = time.perf_counter()
    try:
        sc = common.scene_with(scene, **kw)
        r = common.runner(sc, fields)
        out["build"] = time.perf_counter() - t0
        with common.budget(budget_s):
            for k in range(steps):
                t1 = time.perf_counter()
                r.advance(r.sim.dt)
                out["walls"].append(time.perf_counter() - t1)
                if k == 0:
                    tim0 = common.timers(r.sim)
    except common.BudgetExceeded as exc:
        out["note"] = f"{exc} after {len(out['walls'])} steps"
    except Exception as exc:
        out["note"] = f"{type(exc).__name__}: {str(exc)[:100]}"
    if len(out["walls"]) >= 2:
        tim1 = common.timers(r.sim)
        n = len(out["walls"]) - 1
        out["step"] = float(np.mean(out["walls"][1:]))
        out["per_step"] = {k: (tim1.get(k, 0.0) - tim0.get(k, 0.0)) / n for k in tim1}
        out["rejections"] = r.sim.rejections
        out["effects"] = common.effect_names(r.sim)
    progress(f"  {label:24s} step {fmt(out.get('step'))} s over {len(out['walls'])} steps {out['note']}")
    return out


def add_arguments(p):
    p.add_argument("--scenes", default=None, help="comma-separated scene names (default: every shipped "
                   "scene; --quick: hanging_swatch,drape_rib1x1)")
    p.add_argument("--size", type=int, default=None, help="replace each scene's pattern by an n x n plain "
                   "jersey (default: the scene's own pattern; --quick: 4)")
    p.add_argument("--steps", type=int, default=None, help="steps per variant (default 21 = 1 s at dt 0.05 "
                   "after the first; --quick 3)")
    p.add_argument("--budget", type=float, default=None, help="wall-time budget per variant, s (default 120; "
                   "--quick 5)")


def run(args, argv) -> int:
    from knit_sim.scene import builtin_scenes, load_scene
    quick = args.quick
    names = (args.scenes or ("hanging_swatch,drape_rib1x1" if quick else ",".join(builtin_scenes()))).split(",")
    size = args.size or (4 if quick else None)
    steps = args.steps or (3 if quick else 21)
    budget_s = args.budget or (5.0 if quick else 120.0)
    rep = common.Report("effects", args.out, argv)
    results = {}
    for name in names:
        scene = load_scene(name)
        fields = common.pattern_fields(scene, size)
        rep.progress(f"{name}:"
                     + (f" ({size}x{size} jersey in place of its pattern)" if size else ""))
        full = measure(scene, fields, steps, budget_s, rep.progress, "all effects")
        variants = [measure(scene, fields, steps, budget_s, rep.progress, f"without {e.name}", drop=[e.name])
                    for e in scene.effects if e.name not in REQUIRED]
        variants.append(measure(scene, fields, steps, budget_s, rep.progress, "with contact", add=[CONTACT]))
        results[name] = (full, variants)

    fig, axes = common.new_figure(2, 1, width=5.6)
    ax = axes[0][0]
    keys = []
    for full, _ in results.values():
        for k in full.get("per_step", {}):
            if k not in keys:
                keys.append(k)
    keys.append("other")
    y = np.arange(len(results))
    left = np.zeros(len(results))
    colors = dict(zip(keys, plt_colors(len(keys))))   # one colour each: more keys than the default cycle holds
    for k in keys:
        vals = []
        for full, _ in results.values():
            if "step" not in full:
                vals.append(0.0)
                continue
            v = full["per_step"].get(k, 0.0) if k != "other" else \
                max(0.0, full["step"] - sum(full["per_step"].values()))
            vals.append(100 * v / full["step"])
        vals = np.array(vals)
        if vals.any():
            ax.barh(y, vals, left=left, label=k, color=colors[k])
            left += vals
    ax.set_yticks(y, list(results), fontsize=7)
    ax.set_xlabel("share of step wall time (%)", fontsize=8)
    ax.set_title("each effect's and solver phase's share of a step", fontsize=9)
    ax.legend(fontsize=6, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    ax.tick_params(labelsize=7)
    ax = axes[0][1]
    labels = sorted({v["label"] for _, vs in results.values() for v in vs})
    width = 0.8 / max(1, len(results))
    for i, (name, (full, vs)) in enumerate(results.items()):
        sp = [next((full["step"] / v["step"] for v in vs if v["label"] == lab and "step" in v and "step" in full),
                   np.nan) for lab in labels]
        ax.bar(np.arange(len(labels)) + i * width, sp, width, label=name)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("speed-up against all effects (×)", fontsize=8)
    ax.set_title("leaving an optional effect out (contact: adding it)", fontsize=9)
    ax.legend(fontsize=6)
    ax.tick_params(labelsize=7)
    fig.subplots_adjust(top=0.78, bottom=0.3, wspace=0.35)
    rep.add_figure(fig, "share", "Left: share of the full scene's step time per effect and solver phase. Right: "
                   "speed-up of a step from leaving each optional effect out (below 1: adding contact slows it).")

    for name, (full, vs) in results.items():
        shares = [(k, fmt(1e3 * v), fmt(100 * v / full["step"], 2)) for k, v in full.get("per_step", {}).items()]
        if "step" in full:
            shares.append(("other (not timed)", fmt(1e3 * (full["step"] - sum(full["per_step"].values()))),
                           fmt(100 * (1 - sum(full["per_step"].values()) / full["step"]), 2)))
        rows = [(v["label"], fmt(v.get("step")), fmt(full["step"] / v["step"]) if "step" in v and "step" in full
                 else "—", v.get("rejections", "—"), v["note"]) for v in [full] + vs]
        rep.section(f"## {name}" + (f" ({size}x{size} jersey in place of its pattern)" if size else "") +
                    f"\n\nAll effects: {fmt(full.get('step'))} s per step (mean of {max(0, len(full['walls']) - 1)} "
                    f"steps after the first), rejected steps {full.get('rejections', '—')} {full['note']}\n\n"
                    + rep.table(["effect / phase", "ms per step", "share (%)"], shares) + "\n"
                    + rep.table(["variant", "step (s)", "speed-up (×)", "rejected", "note"], rows))
    rep.finish()
    return 0


def plt_colors(n: int) -> list:
    import matplotlib
    cmap = matplotlib.colormaps["tab20"]
    return [cmap(i % 20) for i in range(n)]
