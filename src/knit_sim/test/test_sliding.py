"""Sliding bindings (knit_sim.sliding): off costs nothing and changes nothing; a binding that sticks is the fixed one;
a frictionless one slides and the constraints still hold; the Coulomb cone, the return-mapped slip, the segment
change and the yarn-end limit of one contact."""
import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt
from knit_sim import sliding
from knit_sim.errors import ModelError
from knit_sim.integrators import step
from knit_sim.runner import SimRunner
from knit_sim.scene import parse_scene

SCENE = """
pattern: {tying: jersey}
material: {EA: 20.0, EI: 5.0e-8}
effects:
  - stretching: {hessian: exact}
  - bending
  - damping: {relaxation_time: 1.0e-3}
  - air_drag: {rate: 5.0}
  - BINDINGS
  - orientation_springs
  - pins: {select: bottom_row}
  - prescribed_motion: {select: top_row, velocity: [0.0, 2.0e-3, 0.0]}
integrator: {name: bdf2, dt: 0.05, atol: 1.0e-9}
run: {duration: 0, output_rate: 20, real_time_factor: 0, reaction_forces: true}
"""


def runner(bindings="bindings", text="{g*6}*6\n"):
    scene = parse_scene(SCENE.replace("BINDINGS", bindings))
    r = SimRunner(scene)
    r.load_rest(kg.to_fields(kg.build_rest_state(kt.parse(text), kg.GeometryParams())))
    return r


def pull(r):
    return float(r.reaction_forces()["prescribed_motion"][1])


def test_sliding_off_is_the_fixed_binding_bit_for_bit_and_builds_nothing():
    a, b = runner(), runner("bindings: {sliding: false, friction: 0.3}")
    assert a.model.sliding is None and b.model.sliding is None
    a.advance(0.5), b.advance(0.5)
    assert np.array_equal(a.sim.state.q, b.sim.state.q) and pull(a) == pull(b)
    assert "sliding" not in a.sim.timers and a.sim.counters["rebinds"] == 0


def test_a_binding_that_sticks_is_the_fixed_one_to_round_off():
    fixed, stuck = runner(), runner("bindings: {sliding: true, friction: 1.0e6}")
    fixed.advance(0.5), stuck.advance(0.5)
    assert stuck.sim.counters["rebinds"] == 0 and "sliding" in stuck.sim.timers
    assert np.abs(stuck.sim.state.q - fixed.sim.state.q).max() < 1e-12
    assert abs(pull(stuck) - pull(fixed)) <= 1e-9 * abs(pull(fixed))


def test_frictionless_yarn_slides_through_its_loops_and_the_bindings_still_hold():
    fixed, free = runner(), runner("bindings: {sliding: true, friction: 0.0}")
    sigma0 = free.model.sliding.slider.sigma.copy()
    fixed.advance(1.0), free.advance(1.0)
    moved = np.abs(free.model.sliding.slider.sigma - sigma0)
    assert free.sim.counters["rebinds"] > 0 and moved.max() > 1e-2         # contact points moved along the yarn
    assert free.sim.rejections == 0
    # the last slip moved the contact points; the next step pulls the yarn through to them: bindings hold again
    slipped = free.model.constraint_residual(free.sim.state.q, free.sim.state.t)
    new, info = step(free.model, free.sim.state, free.sim.dt, free.sim.data)
    assert info.ok and slipped > 1e-7 and info.constraint_residual < 1e-9 * slipped / 1e-7   # m
    assert 0 < pull(free) < pull(fixed)                                    # sliding softens the fabric
    s = free.model.sliding.slider
    assert np.all(s.sigma >= sliding.END_MARGIN) and np.all(s.sigma <= s.n_seg - sliding.END_MARGIN)


def _one_contact(friction):
    r = runner(f"bindings: {{sliding: true, friction: {friction}}}", text="ggg\nggg\nggg\n")
    return r, r.model.sliding.slider


def test_the_coulomb_cone_decides_stick_or_slip_and_the_slip_is_return_mapped():
    r, s = _one_contact(0.5)
    q = r.model.disc.rest_q
    d1 = s._gather(q, s.sigma, 1)
    t = d1 / np.linalg.norm(d1, axis=1)[:, None]
    n = np.cross(t, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    inside = 0.4 * t + 1.0 * n                       # |f_t| = 0.4 < mu N = 0.5: sticks
    assert np.array_equal(s.slip(q, inside), s.sigma)
    outside = 1.0 * t + 1.0 * n                      # excess 0.5 N along +t
    moved = s.slip(q, outside) - s.sigma
    assert np.all(moved > 0)                         # the contact point moves along the force's tangential part
    assert np.all(s.slip(q, -outside) - s.sigma < 0)
    inner = moved < sliding.MAX_SLIP - 1e-12
    # return mapping: RELAX * excess / k_t along the yarn, with k_t of the yarn either side (EA / l), >= 2 EA / L
    speed = np.linalg.norm(d1, axis=1)
    assert np.all(moved[inner] * speed[inner] <= sliding.RELAX * 0.5 / (2 * 20.0 / (s.n_seg[inner] * speed[inner])))


def test_a_contact_moves_on_to_the_next_segment_and_stops_before_the_yarn_end():
    r, s = _one_contact(0.0)
    q = r.model.disc.rest_q
    seg = np.floor(s.sigma) + 1.0
    before, after = s._gather(q, seg - 1e-9, 0), s._gather(q, seg + 1e-9, 0)
    assert np.abs(before - after).max() < 1e-9                  # continuous across the segment change
    G = s.matrix(seg + 0.5, r.model.n_points)
    first = (s.offset + seg).astype(int)
    assert all(set(range(a, a + 4)) <= set(G[k].indices) for k, a in enumerate(first))   # the next segment's points
    for _ in range(8 * int(s.n_seg.max())):
        d1 = s._gather(q, s.sigma, 1)
        s.sigma = s.slip(q, 1e3 * d1 / np.linalg.norm(d1, axis=1)[:, None])   # N along the yarn: far above a cone
    assert np.allclose(s.sigma, s.n_seg - sliding.END_MARGIN)


def test_sliding_needs_the_contact_arrays_and_a_physical_friction():
    with pytest.raises(Exception, match="friction"):
        runner("bindings: {sliding: true, friction: -0.1}")
    from knit_sim.effects import Bindings
    with pytest.raises(ModelError, match="contact_yarn_a"):
        r = runner()
        Bindings(r.model, r.model.constraints[0].G.indptr, r.model.constraints[0].G.indices,
                 r.model.constraints[0].G.data, sliding=True)
