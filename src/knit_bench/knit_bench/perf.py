"""knit bench perf: cost per step and real-time factor of jersey swatches from 5x5 to 100x100 stitches
(hanging_swatch settings), split by effect and solver phase, with peak memory; log-log cost against DoFs with
the fitted slope.

Each size runs in its own child process, with its address space capped (6 GiB, KNIT_BENCH_MEM_GB) (`python -m knit_bench.perf --child N`): its peak resident memory
(getrusage ru_maxrss, which includes the sparse factorization's C allocations) is that size's alone, and a size
that goes over its wall-time budget is stopped without losing the steps it finished (the child reports one
JSON line per step). Costs are also given as ratios to the smallest swatch measured in the same run.
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import threading
import time

import numpy as np

from . import common
from .common import fmt


def child(n: int, steps: int, scene_name: str):
    """Run one size; print JSON lines: 'setup' once, then 'step' per step (cumulative timers)."""
    from knit_sim.scene import load_scene

    def emit(**kw):
        print(json.dumps(kw), flush=True)

    # a size too large for this machine fails with MemoryError in its own process instead of pushing the shared
    # machine into swap (address-space cap, GiB; KNIT_BENCH_MEM_GB overrides)
    cap = int(float(os.environ.get("KNIT_BENCH_MEM_GB", "6")) * 2 ** 30)
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    scene = load_scene(scene_name)
    t0 = time.perf_counter()
    fields = common.jersey_fields(n, scene.geometry)
    t_rest = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = common.runner(scene, fields)
    t_build = time.perf_counter() - t0
    m = r.model
    emit(kind="setup", n=n, points=int(m.n_points), dofs=3 * int(m.n_points), constraints=int(m.n_constraints),
         rest_s=t_rest, build_s=t_build, dt=float(r.sim.dt), effects=common.effect_names(r.sim),
         rss0_kb=rss0, rss_kb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    for k in range(steps):
        t0 = time.perf_counter()
        err = ""
        try:
            r.advance(r.sim.dt)
        except (Exception, MemoryError) as exc:     # typed engine error or out of memory: reported, size ends
            err = f"{type(exc).__name__}: {str(exc)[:120]}"
        emit(kind="step", k=k, wall=time.perf_counter() - t0, t=float(r.sim.state.t), steps=int(r.sim.steps),
             rejections=int(r.sim.rejections), timers=common.timers(r.sim), counters=common.counters(r.sim),
             rss_kb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, error=err)
        if err:
            break


def run_size(n, steps, budget_s, scene, progress):
    """Start the child for size n, collect its lines until it ends or the budget is spent (then stop it)."""
    cmd = [sys.executable, "-m", "knit_bench.perf", "--child", str(n), "--steps", str(steps), "--scene", scene]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines, t0 = [], time.perf_counter()

    def reader():
        for line in proc.stdout:
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                continue
            lines.append(d)
            if d["kind"] == "setup":
                progress(f"{n}x{n}: {d['dofs']} DoFs, {d['constraints']} constraint rows, rest state "
                         f"{d['rest_s']:.2f} s, model build {d['build_s']:.2f} s")
            else:
                progress(f"{n}x{n}: step {d['k'] + 1}/{steps} {d['wall']:.3f} s {d['error']}")

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    th.join(budget_s)
    note = ""
    try:
        proc.wait(timeout=10 if not th.is_alive() else 0.01)     # output ended: let it exit
    except subprocess.TimeoutExpired:
        proc.kill()              # our own child, by its handle
        note = f"stopped at the {budget_s:g} s budget"
    proc.wait()
    th.join(5)
    err = proc.stderr.read().strip().splitlines()
    if proc.returncode not in (0, -9) and not note:
        note = f"child exited {proc.returncode}: {err[-1] if err else ''}"
    return summarize(n, lines, note, time.perf_counter() - t0)


PHASES = ("assembly", "factorization", "solve", "linear_solve", "line_search")


def summarize(n, lines, note, wall):
    setup = next((d for d in lines if d["kind"] == "setup"), None)
    st = [d for d in lines if d["kind"] == "step"]
    out = {"n": n, "note": note or (st[-1]["error"] if st and st[-1]["error"] else ""), "wall": wall,
           "steps": len(st)}
    if setup is None:
        return out
    out.update(setup)
    if st:
        out["first"] = st[0]["wall"]
        out["rss_kb"] = max(d["rss_kb"] for d in st)
        out["rejections"] = st[-1]["rejections"]
        out["factorizations"] = st[-1]["counters"].get("factorizations", float("nan"))
    steady = [d for d in st[1:] if not d["error"]]
    if steady:
        walls = np.array([d["wall"] for d in steady])
        out["steady"] = float(np.median(walls))
        out["rtf"] = setup["dt"] / out["steady"]
        t_a, t_b = st[0]["timers"], steady[-1]["timers"]
        per = {k: (t_b.get(k, 0.0) - t_a.get(k, 0.0)) / len(steady) for k in t_b}
        out["per_step"] = per                       # mean over the steps after the first
        out["mean"] = float(np.mean(walls))
        out["other"] = max(0.0, out["mean"] - sum(per.values()))
    return out


def fit_slope(rows, key):
    pts = [(r["dofs"], r[key]) for r in rows if np.isfinite(r.get(key, np.nan)) and r.get(key, 0) > 0]
    if len(pts) < 2:
        return float("nan"), None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    k, c = np.polyfit(x, y, 1)
    return float(k), (np.exp(x), np.exp(c + k * x))


def add_arguments(p):
    p.add_argument("--sizes", default=None, help="swatch sizes n (n x n stitches), comma separated "
                   "(default 5,10,20,40,70,100; --quick 3,5)")
    p.add_argument("--steps", type=int, default=None, help="steps per size (default 8; --quick 3); the first "
                   "includes the factorization and is reported apart")
    p.add_argument("--budget", type=float, default=None, help="wall-time budget per size, s (default 300; "
                   "--quick 20)")
    p.add_argument("--scene", default="hanging_swatch", help="scene whose settings are used (default "
                   "hanging_swatch)")


def run(args, argv) -> int:
    quick = args.quick
    sizes = [int(s) for s in (args.sizes or ("3,5" if quick else "5,10,20,40,70,100")).split(",")]
    steps = args.steps or (3 if quick else 8)
    budget_s = args.budget or (20.0 if quick else 300.0)
    rep = common.Report("perf", args.out, argv)
    rows = []
    for n in sizes:
        rep.progress(f"{n}x{n}: starting (budget {budget_s:g} s, {steps} steps)")
        rows.append(run_size(n, steps, budget_s, args.scene, rep.progress))
    ok = [r for r in rows if "dofs" in r]
    base = next((r for r in ok if np.isfinite(r.get("steady", np.nan))), None)
    slope, line = fit_slope(ok, "steady")
    # a first step whose factorization failed (past the solver's reach) timed the failure, not a step
    slope1, line1 = fit_slope([r for r in ok if r.get("factorizations", 1) > 0], "first")

    fig, axes = common.new_figure(2, 1, width=5.4)
    ax = axes[0][0]
    for key, lab, mk, ln, sl in (("steady", "step after the first", "o", line, slope),
                                 ("first", "first step (incl. factorization)", "s", line1, slope1)):
        xs = [r["dofs"] for r in ok if np.isfinite(r.get(key, np.nan))]
        ys = [r[key] for r in ok if np.isfinite(r.get(key, np.nan))]
        if xs:
            h = ax.loglog(xs, ys, mk, label=f"{lab}: slope {sl:.2f}" if np.isfinite(sl) else lab)
            if ln is not None:
                ax.loglog(ln[0], ln[1], "--", color=h[0].get_color(), lw=1)
    for r in ok:
        ax.annotate(f"{r['n']}x{r['n']}", (r["dofs"], r.get("first", r.get("steady", np.nan))), fontsize=6)
    ax.set_xlabel("degrees of freedom (3 x control points)", fontsize=8)
    ax.set_ylabel("wall time per step (s)", fontsize=8)
    ax.set_title(f"{args.scene} settings on n x n jersey: cost against DoFs (log-log, fitted slope)", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.tick_params(labelsize=7)
    ax = axes[0][1]
    names = []
    for r in ok:
        for k in r.get("per_step", {}):
            if k not in names:
                names.append(k)
    names.append("other")
    with_split = [r for r in ok if "per_step" in r]
    bottom = np.zeros(len(with_split))
    x = np.arange(len(with_split))
    for k in names:
        vals = np.array([(r["per_step"].get(k, 0.0) if k != "other" else r["other"]) /
                         max(r["mean"], 1e-12) * 100 for r in with_split])
        if vals.any():
            ax.bar(x, vals, bottom=bottom, label=k)
            bottom += vals
    ax.set_xticks(x, [f"{r['n']}x{r['n']}" for r in with_split], fontsize=7)
    ax.set_ylabel("share of a step's wall time (%)", fontsize=8)
    ax.set_title("where a step's time goes: effects and solver phases", fontsize=8)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.tick_params(labelsize=7)
    fig.subplots_adjust(right=0.86, wspace=0.3)
    rep.add_figure(fig, "scaling", "Left: wall time per step against DoFs with least-squares slopes. Right: each "
                   "effect's and solver phase's share of a step (steps after the first).")

    hdr = ["swatch", "DoFs", "constraint rows", "rest state (s)", "model build (s)", "first step (s)",
           "step (s, median)", "× smallest", "real-time factor", "peak RSS (MB)", "steps", "rejected", "note"]
    table = [(f"{r['n']}x{r['n']}", r.get("dofs", "—"), r.get("constraints", "—"), fmt(r.get("rest_s")),
              fmt(r.get("build_s")), fmt(r.get("first")), fmt(r.get("steady")),
              fmt(r["steady"] / base["steady"]) if base and "steady" in r else "—", fmt(r.get("rtf")),
              fmt(r.get("rss_kb", np.nan) / 1024), r["steps"], r.get("rejections", "—"), r["note"][:60])
             for r in rows]
    split = rep.table(["swatch"] + names + ["step"],
                      [(f"{r['n']}x{r['n']}", *[fmt(1e3 * (r["per_step"].get(k, 0.0) if k != "other" else r["other"]))
                                                for k in names], fmt(1e3 * r["mean"])) for r in with_split])
    rep.section(f"## Cost per step, {args.scene} settings on n x n plain jersey\n\n"
                f"dt = {ok[0]['dt'] if ok else '—'} s; {steps} steps per size, the first (which factorizes) "
                f"reported apart; the step cost is the median of the others. Fitted log-log slope of the step "
                f"cost against DoFs: **{fmt(slope)}** (first step: {fmt(slope1)}). `× smallest`: ratio to the "
                f"smallest swatch in this run. Peak RSS is the child process's (Python + numpy + factorization)."
                f"\n\n" + rep.table(hdr, table) +
                "\nPer step, mean over the steps after the first (ms; `other` = wall time not under any timer; a "
                "step that refactorizes counts in the mean, not in the median above):\n\n" + split)
    import json
    (rep.out / "perf.json").write_text(json.dumps(rows, indent=1, default=float))
    rep.finish()
    return 0


def main():
    import argparse
    p = argparse.ArgumentParser()
    p.add_argument("--child", type=int, required=True)
    p.add_argument("--steps", type=int, default=5)
    p.add_argument("--scene", default="hanging_swatch")
    a = p.parse_args()
    child(a.child, a.steps, a.scene)


if __name__ == "__main__":
    main()
