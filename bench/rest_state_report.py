"""Every named tying's rest state: counts, closest approach of unbound yarn parts, interlocks realised, build time.

Usage: tools/run.sh python bench/rest_state_report.py
"""
import time

import numpy as np

import knit_geometry as kg
import knit_topology as kt
from knit_geometry import checks


def main():
    p = kg.GeometryParams()
    print(f"{'tying':<16}{'loops':>6}{'yarns':>6}{'points':>8}{'constr':>8}{'min gap/r':>10}{'interlocks':>12}"
          f"{'build ms':>10}")
    for name in kt.named_tyings():
        topo = kt.load_named(name)
        t0 = time.perf_counter()
        rest = kg.build_rest_state(topo, p)
        ms = (time.perf_counter() - t0) * 1e3
        gap = checks.min_clearance(rest).distance
        cross = checks.interlock_crossings(rest, topo)  # (+1, -1) per pull-through when realised in 3D
        ok, total = int(np.all(cross == [1, -1], axis=1).sum()), len(cross)
        n_pts = sum(len(y) for y in rest.yarns)
        print(f"{name:<16}{len(topo.loops):>6}{len(rest.yarns):>6}{n_pts:>8}{len(rest.bindings.row_offsets) - 1:>8}"
              f"{gap / p.yarn_radius:>10.2f}{f'{ok}/{total}':>12}{ms:>10.0f}")


if __name__ == "__main__":
    main()
