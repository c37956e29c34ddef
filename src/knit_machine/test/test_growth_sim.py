"""The simulated fabric grows by one row per row done, keeps the state of what was knitted, stays finite."""
import numpy as np

import knit_geometry as kg
from knit_machine import program as P
from knit_sim.runner import SimRunner, _corresponding_points
from knit_sim.scene import load_scene

from machine_testutil import knit

STEPS_PER_ROW = 4


def grown_topologies(text, faults=()):
    _, _, _, verdicts, _ = knit(P.from_alphabet(text), faults)
    return [v.topology for v in verdicts if v.kind == "row"]


def test_sim_grows_one_row_per_row_done_and_keeps_the_knitted_rows_moving():
    scene = load_scene("follow_machine")
    params = kg.GeometryParams(**scene.geometry)
    topos = grown_topologies("g*6\n" * 6)
    assert len(topos) == 6
    runner = SimRunner(scene)
    prev_q = prev_rest = None
    # the cast-on row alone has no pull-through to bind (the sim refuses it): the twin node publishes from row 2
    for r, topo in enumerate(topos[1:], start=1):
        fields = kg.to_fields(kg.build_rest_state(topo, params))
        rest_pts = np.asarray(fields["yarns"]["points"]).reshape(-1, 3)
        carried = runner.load_rest(fields)
        m = runner.model
        assert m.n_points == len(rest_pts)
        assert runner.rest.stitch_row.max() == r               # exactly one new row
        if prev_q is not None:
            new_idx, old_idx = _corresponding_points(rest_pts, prev_rest)
            # every control point of the knitted rows keeps its place, except the yarn's free end
            assert carried == len(new_idx) >= len(prev_rest) - 1
            np.testing.assert_array_equal(runner.sim.state.q[new_idx], prev_q[old_idx])
            assert runner.sim.steps == 0 and runner.sim.state.t > 0   # the clock goes on, nothing restarts
        runner.step_n(STEPS_PER_ROW)
        assert runner.sim.steps == STEPS_PER_ROW and not runner.failed
        d = runner.diagnostics()
        assert np.isfinite(d["effect_energy"]).all() and np.isfinite(d["kinetic_energy"])
        assert d["constraint_residual"] < 1e-6
        q = runner.sim.state.q
        assert np.isfinite(q).all()
        if r:
            assert not np.allclose(q, rest_pts)   # it hangs and moves: not a fresh rest state
        prev_q, prev_rest = q.copy(), rest_pts
    assert abs(runner.sim.state.t - 5 * STEPS_PER_ROW * runner.sim.dt) < 1e-9


def test_appending_a_row_leaves_the_rest_geometry_of_earlier_rows_unchanged():
    params = kg.GeometryParams(yarn_mode="continuous")
    topos = grown_topologies("(ggee)*3\n" * 4)   # 2x2 rib, two beds
    prev = None
    for topo in topos:
        pts = np.asarray(kg.to_fields(kg.build_rest_state(topo, params))["yarns"]["points"]).reshape(-1, 3)
        if prev is not None:
            np.testing.assert_array_equal(pts[:len(prev) - 1], prev[:-1])   # all but the yarn's end point
        prev = pts


def test_a_dropped_stitch_still_builds_and_simulates():
    scene = load_scene("follow_machine")
    params = kg.GeometryParams(**scene.geometry)
    topos = grown_topologies("g*6\n" * 4, ["dropped_stitch:row=2:needle=3"])
    runner = SimRunner(scene)
    for topo in topos[1:]:
        runner.load_rest(kg.to_fields(kg.build_rest_state(topo, params)))
        runner.step_n(2)
    d = runner.diagnostics()
    assert np.isfinite(d["effect_energy"]).all() and not runner.failed
