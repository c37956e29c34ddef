"""Experiment (not a feature yet): a jammed jersey, then its tensile tests -- what the wale/course ratio needs.

The as-knitted layout is loose (29 yarn radii per stitch on tensile_jersey_wale) and its yarns overlap, so contact,
which skips pairs overlapping at rest, cannot jam it. This script:
1. clears the scene's layout with the clearance pass (knit_geometry.relax, forced on: 300 passes);
2. compacts it: the yarns' rest length times --shrink, EA times --ea-scale, contact --contact N/m, fixed bindings, no
   clamps, relaxed (knit_sim.relax) until the residual force is below 1e-5 N or --budget s;
3. takes that state as the rest state of tensile_jersey_wale (without its orientation springs; contact as above)
   and pulls it both ways with sliding bindings (friction 0.3) and bending stiffness --ei, as `knit bench fabric`.
Contact here differs from the shipped effect in one way: a pair that overlaps at rest keeps its rest distance
(instead of being skipped), so the compacted fabric's touching yarns stay apart.
It patches library internals (the clearance pass's trigger, Contact's pair geometry, Stretching's rest lengths):
an experiment to build the feature from, not an interface.

Usage: tools/run.sh python bench/jammed_fabric.py [--shrink 0.45] [--contact 1e6] [--ea-scale 0.05] [--ei 4e-8]
"""
import argparse
import copy
import dataclasses
import time

import numpy as np

import knit_geometry as kg
import knit_sim.scene as scenes
import knit_topology as kt
from knit_bench import common, fabric
from knit_geometry import checks
from knit_geometry import rest_state as rs
from knit_sim.effects import contact as contact_mod
from knit_sim.relax import fabric_shape, relax
from knit_sim.runner import SimRunner
from knit_sim.scene import EffectSpec


def contact_keeps_rest_gaps():
    """Contact pairs that overlap at rest act at their rest distance (patched into the Contact class)."""
    cls = contact_mod.Contact
    init = cls.__init__

    def __init__(self, model, *a, **kw):
        init(self, model, *a, **kw)
        pairs, x = self._pairs(model.disc.rest_q, use_rest=False)
        self.rest_d = np.zeros(0)
        if pairs.size:
            d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
            close = d < (1 - 1e-9) * (self.srad[pairs[:, 0]] + self.srad[pairs[:, 1]])
            keys = pairs[close, 0] * self.n_samples + pairs[close, 1]
            order = np.argsort(keys)
            self.rest_keys, self.rest_d = keys[order], d[close][order]

    def _geometry(self, q):
        pairs, x = self._pairs(q, use_rest=False)
        if pairs.size == 0:
            return pairs, None, None, None
        i, j = pairs[:, 0], pairs[:, 1]
        target = self.srad[i] + self.srad[j]
        if self.rest_keys.size:
            keys = i * self.n_samples + j
            pos = np.minimum(np.searchsorted(self.rest_keys, keys), self.rest_keys.size - 1)
            target = np.where(self.rest_keys[pos] == keys, self.rest_d[pos], target)
        dvec = x[i] - x[j]
        dist = np.linalg.norm(dvec, axis=1)
        pen = target - dist
        m = pen > 0
        return pairs[m], dvec[m] / np.maximum(dist[m], 1e-300)[:, None], pen[m], dist[m]
    cls.__init__, cls._geometry = __init__, _geometry


def clear_layout(scene):
    special = rs._special_loops
    rs._special_loops = lambda topo, f, p: np.ones(len(topo.loops), bool)   # clear every loop, not only special ones
    try:
        topo = kt.load_named(scene.pattern["tying"])
        rest = kg.build_rest_state(topo, kg.GeometryParams(**{**scene.geometry, "relax_iterations": 300}))
    finally:
        rs._special_loops = special
    crossings = checks.interlock_crossings(rest, topo)
    ok = bool(np.all((crossings[:, 0] == 1) & (crossings[:, 1] == -1)))
    print(f"clear layout: smallest clearance {checks.min_clearance(rest).ratio:.2f} radii, interlocks kept {ok}",
          flush=True)
    return rest


def compact(scene, rest, args):
    spec = dataclasses.replace(scene, effects=(
        EffectSpec("stretching", {"hessian": "exact", "scale": args.ea_scale}),
        EffectSpec("bending", {}),
        EffectSpec("damping", {"relaxation_time": 1e-3}),
        EffectSpec("bindings", {}),
        EffectSpec("contact", {"stiffness": args.contact, "smoothing": 1e-4})),
        material={**scene.material, "EI": args.compact_ei}, integrator={**scene.integrator, "max_newton": 20})
    r = SimRunner(spec)
    r.load_rest(kg.to_fields(rest))
    st = next(e for e in r.model.effects if e.name == "stretching")
    st.a0sq = st.a0sq * args.shrink ** 2             # rest length x shrink, at every Gauss point and segment mean
    st.kS = st.EAdl / st.a0sq
    st.set_held(np.zeros(r.model.n_points, bool))
    t0 = time.perf_counter()
    state, rep = relax(r.model, r.sim.state, dt=0.05, force_tol=1e-5, max_steps=400, budget=args.budget,
                       progress=lambda n, res, h, why: n % 20 == 0 and h > 0 and print(
                           f"  compaction step {n}: residual {res:.3g} N", flush=True))
    joins = r.model.disc.yarn_offsets[1:-1] - 1       # the steps from one yarn's last point to the next's first

    def polygon(x):
        seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
        seg[joins] = 0.0
        return float(seg.sum())
    poly = [polygon(x) for x in (r.rest.points, state.q)]
    before, after = fabric_shape(r.rest, r.rest.points), fabric_shape(r.rest, state.q)
    print(f"compaction: {rep.steps} steps, {rep.rejections} rejected, converged {rep.converged}, residual "
          f"{rep.residual:.3g} N, {time.perf_counter() - t0:.0f} s; yarn polygon x{poly[1] / poly[0]:.3f}; "
          f"{before['wales_per_cm']:.2f} -> {after['wales_per_cm']:.2f} wales/cm, {before['courses_per_cm']:.2f} -> "
          f"{after['courses_per_cm']:.2f} courses/cm", flush=True)
    fields = copy.deepcopy(kg.to_fields(rest))
    fields["yarns"]["points"] = state.q.reshape(-1).astype(np.float64)
    return fields


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shrink", type=float, default=0.45, help="rest-length factor of the compaction")
    ap.add_argument("--contact", type=float, default=1e6, help="contact stiffness, N/m (compaction and pulls)")
    ap.add_argument("--ea-scale", type=float, default=0.05, help="EA factor during the compaction")
    ap.add_argument("--compact-ei", type=float, default=1.6e-7, help="EI during the compaction, N m^2")
    ap.add_argument("--ei", type=float, default=4e-8, help="EI of the pulls, N m^2")
    ap.add_argument("--budget", type=float, default=400.0, help="s of wall time for the compaction")
    args = ap.parse_args()
    contact_keeps_rest_gaps()
    scene = scenes.load_scene("tensile_jersey_wale")
    fields = compact(scene, clear_layout(scene), args)
    common.pattern_fields = lambda _scene, _size=None: fields
    plain = dataclasses.replace(scene, effects=tuple(e for e in scene.effects if e.name != "orientation_springs"))
    scenes.load_scene = lambda _name: plain
    res = {}
    for d in ("wale", "course"):
        out = fabric.tensile(d, True, 0.3, 0.2, None, 0.1, 900, lambda m: print(m, flush=True),
                             contact=args.contact, smoothing=1e-4, bending=args.ei)
        res[d] = [fabric.at(out, s) for s in fabric.STRAINS[:2]]
        meas = fabric.MEASURED["pearl cotton 3/2"][d]
        print(f"{d}: " + ", ".join(f"{100 * s:.0f} % {v:.4g} N/mm ({v / m:.2f}x)" for s, v, m in
                                   zip(fabric.STRAINS, res[d], meas) if v) +
              f"; {out['rejections']} rejected steps, {out['wall']:.0f} s {out['note']}", flush=True)
    print("wale/course: " + ", ".join(f"{100 * s:.0f} % {w / c:.2f}" for s, w, c in
                                      zip(fabric.STRAINS, res["wale"], res["course"]) if w and c) +
          " (measured: acrylic 3.37, 3.84; pearl cotton 3/2 6.47, 9.85)")


if __name__ == "__main__":
    main()
