"""knit bench knitout: a real-shaped knitout program, in process -- import, rest state, and the first simulated
seconds; the budget refusals of oversized patterns.

The program is generated (knit_topology.generate.jersey_program: tuck cast-on with the hook, releasehook, stitch
settings, plain rows, transfers incl. empty needles). Each stage's wall time is also given as a ratio to the
baseline measured in the same run: importing and building the 20x20 jersey20 tying. --sim T runs T simulated
seconds of the default scene (hanging_swatch: gravity, pinned top row) on the program's rest state with
knit_sim.SimRunner (0 skips it). --big also imports a 2.7 MB program (200 x 990).
"""
from __future__ import annotations

import os
import resource
import tempfile
import time

from . import common
from .common import fmt

REFUSED = (("{g*200}*2500", {}), ("{v*200}*2400\n{\nt*200\nT*200\n}*1900\n", {"max_loops": 10**6}),
           (("g" * 100 + "\n") * ((1 << 20) // 101), {}))


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(f, *a, **k):
    t = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t


def add_arguments(p):
    p.add_argument("--needles", type=int, default=None, help="needles of the program (default 80; --quick 10)")
    p.add_argument("--rows", type=int, default=None, help="rows of the program (default 125; --quick 10)")
    p.add_argument("--sim", type=float, default=None, help="simulated seconds on its rest state (default 1; "
                   "--quick 0.1; 0: none)")
    p.add_argument("--big", action="store_true", help="also import a 2.7 MB program (200 x 990)")


def run(args, argv) -> int:
    import knit_geometry as kg
    import knit_topology as kt
    from knit_topology.generate import jersey_program
    quick = args.quick
    needles = args.needles or (10 if quick else 80)
    nrows = args.rows or (10 if quick else 125)
    sim = args.sim if args.sim is not None else (0.1 if quick else 1.0)
    rep = common.Report("knitout", args.out, argv)
    tmp = tempfile.mkdtemp(prefix="knit-bench-knitout-")
    rows = []

    base_topo, t_bp = timed(kt.load_named, "jersey20")
    _, t_br = timed(kg.build_rest_state, base_topo)
    rows.append(("baseline: jersey20 import / rest state", f"{fmt(t_bp * 1e3)} ms / {fmt(t_br * 1e3)} ms", "1", ""))
    rep.progress(f"baseline jersey20: import {t_bp * 1e3:.0f} ms, rest state {t_br * 1e3:.0f} ms")

    def program(n, r):
        path = os.path.join(tmp, f"program_{n}x{r}.k")
        with open(path, "w") as f:
            f.write(jersey_program(n, r))
        topo, t = timed(kt.load_file, path)
        what = (f"{n} × {r} knitout ({os.path.getsize(path) / 1e6:.2f} MB, {len(topo.loops):,} loops, "
                f"{len(topo.rows)} rows, machine {topo.profile}, {len(topo.warnings)} warning(s)): import")
        rows.append((what, f"{fmt(t)} s", fmt(t / t_bp, 2), f"{rss_mb():.0f}"))
        rep.progress(f"{what} {t:.2f} s")
        return topo

    topo = program(needles, nrows)
    est = kg.estimate(topo, kg.GeometryParams())
    rest, t_r = timed(kg.build_rest_state, topo)
    rows.append((f"its rest state: {len(rest.points):,} control points (estimated {est['control_points']:,}), "
                 f"{rest.bindings.n_constraints:,} constraints, relaxation {'on' if est['relaxed'] else 'off'}",
                 f"{fmt(t_r)} s", fmt(t_r / t_br, 2), f"{rss_mb():.0f}"))
    rep.progress(f"rest state {t_r:.2f} s")
    if args.big:
        program(200, 990)

    for text, kw in REFUSED:
        t0 = time.perf_counter()
        try:
            kt.parse_alphabet(text, **kw)
            verdict = "NOT refused"
        except kt.LimitError as e:
            verdict = f"refused: {e.limit}"
        dt = time.perf_counter() - t0
        shown = text if len(text) < 40 else f"{len(text):,}-byte alphabet"
        rows.append((f"`{shown.strip()}`".replace("\n", "⏎") + f" {verdict}", f"{fmt(dt * 1e3)} ms",
                     f"{dt / t_bp:.1g}", ""))
        rep.progress(f"{shown[:40]!r}: {verdict} in {dt * 1e3:.0f} ms")

    sims = []
    if sim > 0:
        from knit_sim.runner import SimRunner
        from knit_sim.scene import load_scene
        runner = SimRunner(load_scene("hanging_swatch"))
        _, t_m = timed(runner.load_rest, kg.to_fields(rest))
        rows.append(("sim model build (hanging_swatch settings)", f"{fmt(t_m)} s", "", f"{rss_mb():.0f}"))
        rep.progress(f"sim model build {t_m:.1f} s, dt {runner.sim.dt} s")
        done = 0.0
        while done < sim - 1e-9:
            step = min(0.25, sim - done)
            _, t_s = timed(runner.advance, step)
            done += step
            sims.append((f"{runner.sim.state.t:.2f}", fmt(t_s), fmt(step / t_s), f"{rss_mb():.0f}"))
            rep.progress(f"t = {runner.sim.state.t:.2f} s simulated: {t_s:.1f} s wall ({step / t_s:.4f}x real time)")

    rep.section(f"## {needles} × {nrows} program{' and 200 × 990' if args.big else ''}\n\n" + rep.table(
        ["stage", "wall time", "× baseline", "max RSS so far (MB)"], rows))
    if sims:
        rep.section(f"## {sim:g} s simulated on its rest state (hanging_swatch: gravity, pinned top row)\n\n" +
                    rep.table(["simulated t (s)", "wall for this chunk (up to 0.25 s simulated) (s)", "× real time", "max RSS (MB)"],
                              sims))
    rep.finish()
    return 0
