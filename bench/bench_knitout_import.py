"""Real-shaped knitout programs, in process: import, rest state, and the first simulated seconds; budget refusals.

Usage: tools/run.sh python bench/bench_knitout_import.py [--needles 80] [--rows 125] [--sim 1.0] [--big]

The program is generated here (knit_topology.generate.jersey_program: tuck cast-on with the hook, releasehook,
stitch settings, plain rows, transfers incl. empty needles). Prints each stage's wall time and its ratio to the
baseline measured in the same run: importing and building the 20x20 jersey20 tying. --sim T runs T simulated
seconds of the default scene (hanging_swatch: gravity, pinned top row) on the rest state with knit_sim.SimRunner
(0 skips it). --big also imports a 2.7 MB program (200 x 990). The budget refusals (issue 13) are timed last.
"""
import argparse
import os
import resource
import tempfile
import time

import knit_geometry as kg
import knit_topology as kt
from knit_topology.generate import jersey_program


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def timed(f, *a, **k):
    t = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--needles", type=int, default=80)
    ap.add_argument("--rows", type=int, default=125)
    ap.add_argument("--sim", type=float, default=1.0, help="simulated seconds (0 = no simulation)")
    ap.add_argument("--big", action="store_true")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="knit-bench-")

    base_topo, t_bp = timed(kt.load_named, "jersey20")
    _, t_br = timed(kg.build_rest_state, base_topo)
    print(f"baseline jersey20: import {t_bp * 1e3:.0f} ms, rest state {t_br * 1e3:.0f} ms")

    path = os.path.join(tmp, "program.k")
    with open(path, "w") as f:
        f.write(jersey_program(args.needles, args.rows))
    topo, t_p = timed(kt.load_file, path)
    print(f"{args.needles} x {args.rows} knitout ({os.path.getsize(path) / 1e6:.2f} MB, {len(topo.loops):,} loops, "
          f"{len(topo.rows)} rows, machine {topo.profile}, {len(topo.warnings)} warning(s)): import {t_p:.2f} s "
          f"({t_p / t_bp:.0f}x baseline)")
    est = kg.estimate(topo, kg.GeometryParams())
    rest, t_r = timed(kg.build_rest_state, topo)
    print(f"rest state: {len(rest.points):,} control points (estimated {est['control_points']:,}), "
          f"{rest.bindings.n_constraints:,} constraints, relaxation {'on' if est['relaxed'] else 'off'}: "
          f"{t_r:.2f} s ({t_r / t_br:.0f}x baseline); max RSS {rss_mb():.0f} MB")

    if args.big:
        big = os.path.join(tmp, "big.k")
        with open(big, "w") as f:
            f.write(jersey_program(200, 990))
        t, t_big = timed(kt.load_file, big)
        print(f"200 x 990 knitout ({os.path.getsize(big) / 1e6:.2f} MB, {len(t.loops):,} loops): import {t_big:.2f} s "
              f"({t_big / t_bp:.0f}x baseline); max RSS {rss_mb():.0f} MB")

    for text, kw in (("{g*200}*2500", {}), ("{v*200}*2400\n{\nt*200\nT*200\n}*1900\n", {"max_loops": 10**6}),
                     (("g" * 100 + "\n") * ((1 << 20) // 101), {})):
        t0 = time.perf_counter()
        try:
            kt.parse_alphabet(text, **kw)
            print("not refused?")
        except kt.LimitError as e:
            dt = time.perf_counter() - t0
            print(f"refused {len(text):,}-byte alphabet in {dt * 1e3:.0f} ms ({dt / t_bp:.1f}x baseline): {e.limit}")

    if args.sim > 0:
        from knit_sim.runner import SimRunner
        from knit_sim.scene import load_scene

        runner = SimRunner(load_scene("hanging_swatch"))
        _, t_m = timed(runner.load_rest, kg.to_fields(rest))
        print(f"sim model build: {t_m:.1f} s, dt {runner.sim.dt} s; max RSS {rss_mb():.0f} MB", flush=True)
        done = 0.0
        while done < args.sim - 1e-9:
            step = min(0.25, args.sim - done)
            _, t_s = timed(runner.advance, step)
            done += step
            print(f"  t = {runner.sim.state.t:.2f} s simulated: {t_s:.1f} s wall for {step} s "
                  f"({step / t_s:.4f}x real time); max RSS {rss_mb():.0f} MB", flush=True)


if __name__ == "__main__":
    main()
