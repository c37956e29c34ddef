"""Every shipped scene for 120 s of simulated time (rib_stretch: 120 back-and-forth extensions) in process, as the sim
node runs it (SimRunner on the scene's own rest state): no rejected step and steps == T / dt.

Asserted on step counts, never on wall time. Bounded: the step floor is set to the nominal dt, so the first
step that would be rejected (and, on an engine that stalls, halved for a minute) ends the run at once with the
SimulationError naming the time. Each scene is its own test: `pytest -k hanging` runs one.
"""
import dataclasses

import numpy as np
import pytest

from knit_sim.errors import SimulationError
from knit_sim.model import IntegratorOptions
from knit_sim.scene import load_scene

T_LONG = 120.0
SCENES = {"hanging_swatch": T_LONG, "drape_jersey": T_LONG, "drape_rib1x1": T_LONG, "cable_swatch": T_LONG,
          "rib_stretch": T_LONG, "tensile_jersey_wale": T_LONG, "follow_machine": None}   # None: the machine knits it (not a long-run scene)


def _runner(name, T):
    import knit_geometry as kg
    import knit_topology as kt
    from knit_sim.runner import SimRunner
    scene = load_scene(name)
    integ = dict(scene.integrator)
    if "dt_min" in IntegratorOptions.__dataclass_fields__:
        integ["dt_min"] = float(integ["dt"])            # no halving: a rejected step raises at once
    scene = dataclasses.replace(scene, integrator=integ, duration=T or scene.duration)
    topo = kt.load_file(scene.pattern["file"]) if "file" in scene.pattern else kt.load_named(scene.pattern["tying"])
    fields = kg.to_fields(kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry)))
    r = SimRunner(scene)
    r.load_rest(fields)
    return r, scene


@pytest.mark.parametrize("name", sorted(n for n, T in SCENES.items() if T))
def test_scene_runs_its_long_duration_without_a_rejected_step(name):
    r, scene = _runner(name, SCENES[name])
    T, dt = scene.duration, r.sim.dt
    n = int(round(T / dt))
    chunk = max(1, int(round(1.0 / dt)))                 # 1 s of simulated time per call, whole steps
    done = 0
    while done < n:
        k = min(chunk, n - done)
        try:
            r.advance(k * dt)
        except SimulationError as exc:
            pytest.fail(f"{name}: step rejected at t = {r.sim.state.t:.3f} s of {T:g} s "
                        f"({r.sim.steps} steps, {r.sim.rejections} rejected): {exc}", pytrace=False)
        done += k
        assert np.all(np.isfinite(r.sim.state.q)), f"{name}: non-finite state at t = {r.sim.state.t:.3f} s"
    assert r.sim.state.t == pytest.approx(T)
    assert r.sim.rejections == 0
    assert r.sim.steps == n
    assert r.sim.h == pytest.approx(dt)
    # against the constraints the last step was solved with: a sliding scene re-binds after each step, and the
    # slip it has just made is not drift (mid-run it is up to ~1 mm on the tensile scene, under either law)
    assert r.sim.last_info.constraint_residual < 1e-8
    if r.model.sliding is None:
        assert r.model.constraint_residual(r.sim.state.q, r.sim.state.t) < 1e-8
