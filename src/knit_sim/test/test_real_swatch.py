"""Issue D.7 on the real geometry: the 20x20 jersey built by knit_geometry (one continuous yarn) hangs from its top
row under the default scene and comes to rest without NaN, interpenetration of bound contacts, or constraint drift."""
import numpy as np

import knit_geometry as kg
import knit_topology as kt
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene
from knit_spline import catmull_rom


def _contact_points(rest_fields, q, side):
    b, offs = rest_fields["bindings"], np.asarray(rest_fields["yarns"]["point_offsets"])
    yarn = np.asarray(b[f"contact_yarn_{side}"])
    seg = np.asarray(b[f"contact_segment_{side}"])
    u = np.asarray(b[f"contact_u_{side}"])
    w = catmull_rom(0.5).weights(u)                                    # (k, 4)
    idx = offs[yarn][:, None] + seg[:, None] + np.arange(4)            # global control points
    return np.einsum("kj,kjd->kd", w, q[idx])


def test_real_jersey20_hangs_and_settles():
    scene = load_scene("hanging_swatch")
    fields = kg.to_fields(kg.build_rest_state(kt.load_named("jersey20"), kg.GeometryParams(**scene.geometry)))
    runner = SimRunner(scene)
    runner.load_rest(fields)
    m = runner.model
    rest = m.disc.rest_q
    d0 = np.linalg.norm(_contact_points(fields, rest, "a") - _contact_points(fields, rest, "b"), axis=1)
    worst_res, worst_gap, grav = 0.0, np.inf, []
    for _ in range(12):                                                # 3 s of simulated time
        runner.advance(0.25)
        q = runner.sim.state.q
        assert np.isfinite(q).all() and np.isfinite(runner.sim.state.v).all()
        worst_res = max(worst_res, m.constraint_residual(q, runner.sim.state.t))
        d = np.linalg.norm(_contact_points(fields, q, "a") - _contact_points(fields, q, "b"), axis=1)
        worst_gap = min(worst_gap, float(np.min(d / d0)))
        grav.append(m.potential_energies(q, runner.sim.state.t)["gravity"])
    assert worst_res < 1e-9                                            # no drift of the bindings (m)
    assert worst_gap > 0.5                                             # bound contacts keep half their rest gap
    sag = rest[:, 1] - runner.sim.state.q[:, 1]
    assert sag.max() > 3e-7                                            # it hung down under gravity (~0.9 um)
    work = m.potential_energies(rest, 1.0)["gravity"] - grav[-1]
    # settled: kinetic energy negligible against the work gravity did
    assert work > 0 and m.kinetic_energy(runner.sim.state.v) < 1e-3 * work
