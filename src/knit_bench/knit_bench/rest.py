"""knit bench rest: every named tying's rest state -- loops, yarns, control points, constraint rows, the closest
approach of unbound yarn parts (in yarn radii), the pull-throughs realised as interlocks in 3D, build time."""
from __future__ import annotations

import time

import numpy as np

from . import common

QUICK_TYINGS = "jersey20,rib1x1"


def add_arguments(p):
    p.add_argument("--tyings", default=None, help="comma-separated named tyings (default all; --quick "
                   f"{QUICK_TYINGS})")


def run(args, argv) -> int:
    import knit_geometry as kg
    import knit_topology as kt
    from knit_geometry import checks
    names = (args.tyings or (QUICK_TYINGS if args.quick else ",".join(kt.named_tyings()))).split(",")
    rep = common.Report("rest", args.out, argv)
    p = kg.GeometryParams()
    rows, gaps, all_ok = [], [], True
    for name in names:
        topo = kt.load_named(name)
        t0 = time.perf_counter()
        rest = kg.build_rest_state(topo, p)
        ms = (time.perf_counter() - t0) * 1e3
        gap = checks.min_clearance(rest).distance / p.yarn_radius
        cross = checks.interlock_crossings(rest, topo)  # (+1, -1) per pull-through when realised in 3D
        ok, total = int(np.all(cross == [1, -1], axis=1).sum()), len(cross)
        all_ok &= ok == total
        gaps.append(gap)
        rows.append((name, len(topo.loops), len(rest.yarns), sum(len(y) for y in rest.yarns),
                     len(rest.bindings.row_offsets) - 1, f"{gap:.2f}", f"{ok}/{total}", f"{ms:.0f}"))
        rep.progress(f"{name}: closest unbound approach {gap:.2f} yarn radii, interlocks {ok}/{total}, {ms:.0f} ms")
    rep.section(f"## {len(names)} tyings, default geometry\n\n"
                f"{'Every' if all_ok else 'Not every'} pull-through realised as an interlock; closest unbound "
                f"approach {min(gaps):.2f}–{max(gaps):.2f} yarn radii.\n\n" + rep.table(
                    ["tying", "loops", "yarns", "control points", "constraint rows", "closest unbound approach "
                     "(yarn radii)", "interlocks realised", "build (ms)"], rows))
    rep.finish()
    return 0
