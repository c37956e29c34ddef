"""Sliding bindings (knit_sim.sliding): off costs nothing and changes nothing; a binding that sticks is the fixed one;
a frictionless one slides and the constraints still hold; the Coulomb cone, the return-mapped slip, the segment
change and the yarn-end limit of one contact."""
import numpy as np
import pytest
import scipy.sparse as sp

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
    a = free.model.sliding.slider.sides[0]
    assert np.all(a.sigma >= sliding.END_MARGIN) and np.all(a.sigma <= a.n_seg - sliding.END_MARGIN)


def _one_contact(friction):
    r = runner(f"bindings: {{sliding: true, friction: {friction}}}", text="ggg\nggg\nggg\n")
    return r, r.model.sliding.slider


def test_the_coulomb_cone_decides_stick_or_slip_and_the_slip_is_return_mapped():
    r, s = _one_contact(0.5)
    q, a = r.model.disc.rest_q, s.sides[0]
    d1 = a.gather(q, a.sigma, 1)
    t = d1 / np.linalg.norm(d1, axis=1)[:, None]
    n = np.cross(t, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    inside = 0.4 * t + 1.0 * n                       # |f_t| = 0.4 < mu N = 0.5: sticks
    assert np.array_equal(s.slip(q, inside), s.sigma)
    outside = 1.0 * t + 1.0 * n                      # excess 0.5 N along +t
    moved = (s.slip(q, outside) - s.sigma)[:, 0]
    assert np.all(moved > 0)                         # the contact point moves along the force's tangential part
    assert np.all(s.slip(q, -outside) - s.sigma < 0)
    held = np.zeros(r.model.n_points, dtype=bool)
    held[a.points(a.sigma)[0]] = True                # a clamp on the first contact's points
    clamped = (s.slip(q, outside, held=held) - s.sigma)[:, 0]
    assert clamped[0] == 0 and clamped.max() > 0          # a clamped contact never moves; the others still slip,
    touches = held[a.points(a.sigma)].any(axis=1) | held[a.points(a.sigma + moved)].any(axis=1) | \
        held[s.frame_idx].any(axis=1)
    assert np.array_equal(clamped == 0, touches)         # all but those that touch a clamp, or would slide onto one
    # return mapping (no fabric response given: along the yarn alone): a small excess, 1 mN, is taken up at once,
    # every contact's tangential force after the slips, through the yarn between the contacts, on its cone
    speed = np.linalg.norm(d1, axis=1)
    slip = (s.slip(q, 0.501 * t + 1.0 * n) - s.sigma)[:, 0] * speed / sliding.RELAX    # m, predicted
    assert np.all(slip > 0) and np.all(slip < sliding.MAX_SLIP * speed)
    A = sliding._chain_matrix(a.yarn, a.sigma, a.n_seg, a.EA, speed)
    assert np.allclose(0.501 - A @ slip, 0.5, rtol=0, atol=1e-9)


def test_a_contact_moves_on_to_the_next_segment_and_stops_before_the_yarn_end():
    r, s = _one_contact(0.0)
    q, a = r.model.disc.rest_q, s.sides[0]
    seg = np.floor(a.sigma) + 1.0
    before, after = a.gather(q, seg - 1e-9, 0), a.gather(q, seg + 1e-9, 0)
    assert np.abs(before - after).max() < 1e-9                  # continuous across the segment change
    G = s.with_sigma(seg + 0.5).matrix(r.model.n_points)
    first = (a.offset + seg).astype(int)
    assert all(set(range(i, i + 4)) <= set(G[k].indices) for k, i in enumerate(first))   # the next segment's points
    for _ in range(8 * int(a.n_seg.max())):
        d1 = s.sides[0].gather(q, s.sides[0].sigma, 1)
        s = s.with_sigma(s.slip(q, 1e3 * d1 / np.linalg.norm(d1, axis=1)[:, None]))   # N along the yarn: far above a cone
    assert np.allclose(s.sigma[:, 0], a.n_seg - sliding.END_MARGIN)


def test_sliding_needs_the_contact_arrays_and_a_physical_friction():
    with pytest.raises(Exception, match="friction"):
        runner("bindings: {sliding: true, friction: -0.1}")
    from knit_sim.effects import Bindings
    with pytest.raises(ModelError, match="contact_yarn_a"):
        r = runner()
        Bindings(r.model, r.model.constraints[0].G.indptr, r.model.constraints[0].G.indices,
                 r.model.constraints[0].G.data, sliding=True)


def test_held_slides_lets_the_held_loop_slide_round_the_yarn_too_and_the_bindings_hold():
    one, both = runner("bindings: {sliding: true, friction: 0.0}"), \
        runner("bindings: {sliding: true, friction: 0.0, held_slides: true}")
    s = both.model.sliding.slider
    assert len(s.sides) == 2 and s.sigma.shape == (both.model.sliding.G.shape[0], 2)
    assert np.abs(both.model.sliding.G @ both.model.disc.rest_q).max() < 1e-12       # the rows hold at rest
    sigma0 = s.sigma.copy()
    one.advance(1.0), both.advance(1.0)
    moved = np.abs(both.model.sliding.slider.sigma - sigma0)
    assert both.sim.counters["rebinds"] > 0 and moved[:, 1].max() > 1e-2           # the held loop's yarn moved too
    assert both.sim.rejections == 0
    new, info = step(both.model, both.sim.state, both.sim.dt, both.sim.data)
    assert info.ok and info.constraint_residual < 1e-9
    for side in both.model.sliding.slider.sides:
        assert np.all(side.sigma >= sliding.END_MARGIN) and np.all(side.sigma <= side.n_seg - sliding.END_MARGIN)
    assert 0 < pull(both) < pull(one)                       # the held loop opening round the yarn softens it more


def test_the_held_yarn_slips_along_its_own_tangent_against_the_force_on_it():
    r = runner("bindings: {sliding: true, friction: 0.5, held_slides: true}", text="ggg\nggg\nggg\n")
    s = r.model.sliding.slider
    q, a, b = r.model.disc.rest_q, *s.sides
    tb = b.gather(q, b.sigma, 1)
    tb /= np.linalg.norm(tb, axis=1)[:, None]
    d = a.gather(q, a.sigma) - b.gather(q, b.sigma)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    tb -= np.einsum("nd,nd->n", tb, n)[:, None] * n             # in the contact plane
    tb /= np.linalg.norm(tb, axis=1)[:, None]
    assert np.array_equal(s.slip(q, 0.4 * tb + n), s.sigma)     # inside the cone: both stick
    moved = s.slip(q, 1.0 * tb + n) - s.sigma                   # the force on yarn b is -lambda: along -t_b
    assert np.all(moved[:, 1] < 0)


def test_held_slides_needs_where_the_contact_is_on_the_held_yarn():
    from knit_sim.effects import Bindings
    r = runner()
    rows = kg.to_fields(kg.build_rest_state(kt.parse("{g*6}*6\n"), kg.GeometryParams()))["bindings"]
    a = {k: rows[k] for k in ("row_offsets", "point_index", "weight", "contact_yarn_a", "contact_segment_a",
                              "contact_u_a")}
    Bindings(r.model, sliding=True, held_slides=False, **a)                # one side needs no more
    with pytest.raises(ModelError, match="contact_yarn_b"):
        Bindings(r.model, sliding=True, held_slides=True, **a)


def test_the_slips_return_every_slipping_contact_to_its_cone_at_once():
    # two contacts coupled through the yarn between them (A: force change per unit slip)
    A = np.array([[2.0, -1.0], [-1.0, 2.0]])
    for M in (A, sp.csr_matrix(A)):                                       # the fabric's (dense) or the chain's
        d = sliding._active_set(M, np.array([1.0, 0.1]), np.array([0.5, 0.5]))
        assert d[1] == 0 and d[0] == pytest.approx(0.25)               # the one past its cone moves, onto it
        d = sliding._active_set(M, np.array([1.0, -0.9]), np.array([0.5, 0.5]))
        assert np.allclose(np.array([1.0, -0.9]) - A @ d, [0.5, -0.5])  # both on their cones, in one solve


def _pull_force(speed, bindings, monkeypatch=None, chain=False):
    r = runner(bindings)
    if chain:
        monkeypatch.setattr(sliding, "MAX_RESPONSE", 0)
    pm = next(c for c in r.model.constraints if c.name == "prescribed_motion")
    pm.vel[:] = pm.vel / np.linalg.norm(pm.vel) * speed                 # m/s
    r.advance(1e-3 / speed)                                              # 1 mm out
    assert r.sim.rejections == 0
    return pull(r)


def test_slips_solved_through_the_fabric_reach_the_quasi_static_limit(monkeypatch):
    # Contact by contact (along the yarn alone) the yarn flows through its loops over many steps, so a pull at a
    # finite speed meets a lagging, stiffer fabric; the slips solved through the fabric's response keep up.
    b = "bindings: {sliding: true, friction: 0.0, held_slides: true}"
    fabric, slower = _pull_force(2e-4, b), _pull_force(2e-5, b)
    assert fabric == pytest.approx(slower, rel=0.25)
    assert fabric < 0.4 * _pull_force(2e-4, b, monkeypatch, chain=True)
