"""A shipped scene for T simulated seconds in process (SimRunner, as the sim node runs it), with progress every 10 s:
steps, rejections, factorizations, Newton iterations, solves, slowest step after the first, real-time factor.
Usage: tools/run.sh python bench/long_run.py [SCENE] [T]    (default: hanging_swatch 120)"""
import sys, time, numpy as np, yaml
import knit_geometry as kg, knit_topology as kt
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene, parse_scene
name = sys.argv[1] if len(sys.argv) > 1 else "hanging_swatch"
T = float(sys.argv[2]) if len(sys.argv) > 2 else 120.0
base = load_scene(name); doc = yaml.safe_load(open(base.source)); doc.setdefault("run", {})["duration"] = T
scene = parse_scene(yaml.safe_dump(doc))
fields = kg.to_fields(kg.build_rest_state(kt.load_named(scene.pattern["tying"]), kg.GeometryParams(**scene.geometry)))
r = SimRunner(scene); r.load_rest(fields)
t0 = time.perf_counter()
while r.sim.state.t < T - 1e-9:
    r.advance(min(10.0, T - r.sim.state.t))
    c = r.sim.counters
    print(f"{name} t={r.sim.state.t:.1f} wall {time.perf_counter()-t0:.0f}s steps {r.sim.steps} rej {r.sim.rejections} fact {c['factorizations']} refr {c['refreshes']} newton {c['newton_iterations']} solves {c['solves']} maxstep {r.sim.max_step_wall:.3f}", flush=True)
disp = np.sqrt(np.mean(np.sum((r.sim.state.q - r.model.disc.rest_q)**2, 1)))
print(f"{name} DONE T={T} RTF {T/(time.perf_counter()-t0):.2f} disp {disp*1e3:.4f} mm")
