"""Effect registry, input validation and contact."""
import numpy as np
import pytest

from knit_sim import EFFECTS, Material, MaterialError, Model, ModelError, StepContext, Yarn, step
from knit_sim.material import Material as Mat


def line(n=8, z=0.0, y=0.0, L=0.01):
    x = np.linspace(0, L, n)
    return np.stack([x, np.full(n, y), np.full(n, z)], 1)


def test_registry_names():
    assert set(EFFECTS) == {"gravity", "stretching", "bending", "damping", "air_drag", "bindings",
                            "orientation_springs", "pins", "prescribed_motion", "load", "contact"}


@pytest.mark.parametrize("kw,name", [({"young_modulus": -1.0}, "young_modulus"),
                                     ({"young_modulus": float("nan")}, "young_modulus"),
                                     ({"EA": 0.0, "EI": 1.0}, "EA"), ({"EA": 1.0, "EI": -1.0}, "EI")])
def test_non_physical_material_names_the_parameter(kw, name):
    with pytest.raises(MaterialError, match=name):
        Mat(**kw)


@pytest.mark.parametrize("kw,name", [({"radius": -1e-3}, "radius"), ({"linear_density": float("nan")},
                                                                       "linear_density"),
                                     ({"tension": 3.0}, "tension")])
def test_non_physical_yarn_names_the_parameter(kw, name):
    with pytest.raises(MaterialError, match=name):
        Yarn(line(), **kw)


def test_bad_shapes_and_specs_are_typed_errors():
    with pytest.raises(ModelError, match="shape"):
        Yarn(np.zeros((5, 2)))
    bad = line(); bad[2, 1] = np.nan
    with pytest.raises(ModelError, match="point 2"):
        Yarn(bad)
    y = Yarn(line(), 0.5, 1e-4, 1e-4)
    with pytest.raises(ModelError, match="unknown effect"):
        Model([y], Material(EA=1, EI=1e-6), ["gravityy"])
    with pytest.raises(ModelError, match="out of range"):
        Model([y], Material(EA=1, EI=1e-6), [{"name": "pins", "points": [99]}])
    with pytest.raises(ModelError, match="does not hold at rest"):
        Model([y], Material(EA=1, EI=1e-6), [{"name": "bindings", "row_offsets": [0, 2],
                                              "point_index": [0, 1], "weight": [1.0, -1.0]}])
    m = Model([y], Material(EA=1, EI=1e-6), ["gravity"])
    s = m.initial_state()
    with pytest.raises(ModelError, match="non-finite"):
        step(m, type(s)(s.q * np.nan, s.v, 0.0), 1e-3)


def test_an_effect_not_named_costs_nothing():
    y = Yarn(line(), 0.5, 1e-4, 1e-4)
    m = Model([y], Material(EA=1, EI=1e-6), ["gravity"])
    assert [e.name for e in m.effects] == ["gravity"] and m.constraints == [] and m.n_constraints == 0


@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan")])
def test_stretching_pointwise_share_is_a_fraction(value):
    with pytest.raises(MaterialError, match="pointwise"):
        Model([Yarn(line(), 0.5, 1e-4, 1e-4)], Material(EA=1, EI=1e-6), [{"name": "stretching", "pointwise": value}])


def curved(n=10):
    s = np.linspace(0, 1, n)
    return np.stack([0.01 * np.cos(3 * s), 0.01 * np.sin(3 * s), 0.004 * s], 1)


@pytest.mark.parametrize("pointwise", [0.0, 0.003, 0.5, 1.0])
def test_uniform_stretch_costs_the_same_whatever_the_pointwise_share(pointwise):
    """Every Gauss point has the segment's strain under a uniform stretch, so the mean-strain energy equals the
    pointwise one: 0.5 EA eps^2 L with the Green-Lagrange eps of the stretch."""
    pts = curved()
    m = Model([Yarn(pts, 0.5, 1e-4, 1e-4)], Material(EA=7.0, EI=1e-6),
              [{"name": "stretching", "pointwise": pointwise}])
    L = float(np.sum(m.disc.dl))
    lam = 1.01
    eps = 0.5 * (lam ** 2 - 1)
    assert m.effects[0].energy(lam * pts) == pytest.approx(0.5 * 7.0 * eps ** 2 * L, rel=1e-12)


def test_the_default_stretching_is_the_mean_strain_law_bit_for_bit():
    pts = curved()
    q = pts + 1e-4 * np.random.default_rng(1).standard_normal(pts.shape)
    ms = [Model([Yarn(pts, 0.5, 1e-4, 1e-4)], Material(EA=7.0, EI=1e-6), [spec])
          for spec in ("stretching", {"name": "stretching", "pointwise": 0.003})]
    assert ms[0].effects[0].beta == 0.003
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    (P0, F0, _), (P1, F1, _) = (m.evaluate(q, ctx) for m in ms)
    assert P0 == P1 and np.array_equal(F0, F1)
    assert (ms[0].hessian(q, ctx) != ms[1].hessian(q, ctx)).nnz == 0


def test_a_free_yarn_end_takes_two_mean_strains_and_a_held_one_one():
    """The phantom end point is one more axial DoF than one mean strain holds: split where it is free only."""
    pts = curved()
    specs = [{"name": "stretching", "pointwise": 0.003}, {"name": "pins", "points": [0, 1]}]
    free = Model([Yarn(pts, 0.5, 1e-4, 1e-4)], Material(EA=7.0, EI=1e-6), specs[:1]).effects[0]
    held = Model([Yarn(pts, 0.5, 1e-4, 1e-4)], Material(EA=7.0, EI=1e-6), specs).effects[0]
    split = [np.flatnonzero(e.groups[1][0].any(axis=1)) if len(e.groups) > 1 else [] for e in (free, held)]
    n_seg = len(pts) - 3
    assert list(split[0]) == [0, n_seg - 1] and list(split[1]) == [n_seg - 1]


def cross(n, x, y, z=0.0):
    """A yarn along z (or along y at height z when z is given) crossing line() at x."""
    t = np.linspace(-0.005, 0.005, n)
    if z:
        return np.stack([np.full(n, x), t, np.full(n, z)], 1)
    return np.stack([np.full(n, x), np.full(n, y), t], 1)


def contact_model(gap, smoothing=0.0):
    r = 2e-4
    a = Yarn(line(12, z=0.0), 0.5, r, 1e-4)
    b = Yarn(cross(12, 0.005, 2 * r + gap), 0.5, r, 1e-4)
    return Model([a, b], Material(EA=10.0, EI=1e-6),
                 [{"name": "contact", "stiffness": 1e3, "smoothing": smoothing}]), r


def test_contact_force_is_energy_gradient_and_repels():
    m, r = contact_model(0.0)
    q = m.disc.rest_q.copy()
    q[12:, 1] -= 1e-4           # push yarn b into yarn a
    ctx = StepContext.explicit(0.0, 0 * q)
    E, F, _ = m.evaluate(q, ctx)
    assert E > 0
    assert F[12:, 1].sum() > 0 and F[:12, 1].sum() < 0      # pushes them apart
    assert abs(F.sum(axis=0)).max() < 1e-12 * abs(F).max()  # action = reaction
    dq = 1e-9 * np.random.default_rng(0).standard_normal(q.shape)
    E2, _, _ = m.evaluate(q + dq, ctx)
    assert E2 - E == pytest.approx(-np.sum(F * dq), rel=1e-3)


def test_smoothed_contact_is_c2_at_touch_and_its_force_and_stiffness_are_derivatives():
    from knit_sim.effects.contact import Contact
    m, r = contact_model(0.0)
    c = Contact(m, stiffness=1e3, smoothing=5e-5)
    pen = np.array([0.0, 1e-5, 5e-5 - 1e-12, 5e-5 + 1e-12, 2e-4])
    e, f, k = c._law(pen)
    assert e[0] == f[0] == k[0] == 0.0                      # touching: no energy, force or stiffness jump
    assert e[2] == pytest.approx(e[3], rel=1e-6) and f[2] == pytest.approx(f[3], rel=1e-6) \
        and k[2] == pytest.approx(k[3], rel=1e-6)           # continuous where the cubic meets the quadratic
    h = 1e-9
    for p in (1e-5, 1.2e-4):
        (e0, f0, k0), (e1, f1, k1) = c._law(np.array([p - h])), c._law(np.array([p + h]))
        assert (e1 - e0)[0] / (2 * h) == pytest.approx(c._law(np.array([p]))[1][0], rel=1e-5)
        assert (f1 - f0)[0] / (2 * h) == pytest.approx(c._law(np.array([p]))[2][0], rel=1e-5)
    # the model's force is the gradient of its energy with smoothing too
    ms, _ = contact_model(0.0, smoothing=5e-5)
    q = ms.disc.rest_q.copy()
    q[12:, 1] -= 3e-5                                       # shallow: inside the cubic start
    ctx = StepContext.explicit(0.0, 0 * q)
    E, F, _ = ms.evaluate(q, ctx)
    assert E > 0
    dq = 1e-10 * np.random.default_rng(1).standard_normal(q.shape)
    E2, _, _ = ms.evaluate(q + dq, ctx)
    assert E2 - E == pytest.approx(-np.sum(F * dq), rel=1e-3)
    assert E < m.evaluate(q, ctx)[0]                        # softer than the plain law at a shallow touch


def test_contact_prevents_interpenetration_when_falling():
    r = 2e-4
    a = Yarn(line(12, z=0.0), 0.5, r, 1e-4)
    b = Yarn(cross(12, 0.005, 0.0, z=4 * r), 0.5, r, 1e-4)
    m = Model([a, b], Material(EA=10.0, EI=1e-6),
              ["gravity", "stretching", "bending", {"name": "contact", "stiffness": 50.0},
               {"name": "pins", "points": list(range(12))}, {"name": "air_drag", "rate": 20.0}],
              "implicit_euler")
    s = m.initial_state()
    for _ in range(60):
        s, info = step(m, s, 2e-3)
        assert info.ok, info.reason
    eff = m.effects[3]
    x = eff._samples(s.q)
    da = x[eff.syarn == 0]; db = x[eff.syarn == 1]
    dmin = np.min(np.linalg.norm(da[:, None] - db[None], axis=-1))
    assert s.q[12:, 2].min() < 3 * r            # it fell onto yarn a ...
    assert dmin > 1.5 * r                        # ... and rests on it (penetration < 25 % of 2r)


def test_material_from_scene_mapping():
    m = Mat.from_dict({"youngs_modulus": 1e7})
    ea, ei = m.stiffness(1e-3)
    assert ea == pytest.approx(1e7 * np.pi * 1e-6) and ei == pytest.approx(1e7 * np.pi * 1e-12 / 4)
    assert Mat.from_dict({"EA": 2.0, "EI": 3e-6}).stiffness(1e-3) == (2.0, 3e-6)
    with pytest.raises(MaterialError, match="poisson"):
        Mat.from_dict({"E": 1e7, "poisson": 0.3})


def test_back_and_forth_extension_follows_the_prescribed_path():
    n = 10
    y = Yarn(line(n, L=0.01), 0.5, 1e-4, 1e-4)
    spec = {"name": "prescribed_motion", "points": [n - 2, n - 1], "velocity": [0.01, 0, 0],
            "mode": "back_and_forth", "period": 0.1}
    m = Model([y], Material(EA=1.0, EI=1e-7), ["stretching", "bending", {"name": "pins", "points": [0, 1]}, spec,
                                               {"name": "damping", "relaxation_time": 1e-3}], "bdf2")
    s = m.initial_state()
    ext = []
    for _ in range(100):
        s, info = step(m, s, 1e-3)
        assert info.ok, info.reason
        ext.append(s.q[n - 2, 0] - m.disc.rest_q[n - 2, 0])
    ext = np.array(ext)
    assert ext.max() == pytest.approx(0.01 * 0.05, rel=1e-9)        # out 0.5 mm at t = 50 ms ...
    assert abs(ext[-1]) < 1e-12                                      # ... and back at t = 100 ms
    assert m.constraint_residual(s.q, s.t) < 1e-12
    assert s.q[2:n - 2, 0].max() > m.disc.rest_q[2:n - 2, 0].max() - 1e-3   # interior followed, no NaN


def test_interop_builds_a_model_from_rest_state_fields():
    from knit_sim.interop import binding_specs, yarns_from_rest_state
    from knit_sim.synthetic import jersey_like
    yarns, b = jersey_like(3, 2)
    rest = {"yarns": [y.points for y in yarns], "tension": 0.5, "radius": [2.5e-4] * 3,
            "linear_density": 3e-5}
    ys = yarns_from_rest_state(rest)
    m = Model(ys, Material(EA=1.0, EI=1e-8), ["gravity", *binding_specs(b)])
    assert m.n_constraints == len(b["row_offsets"]) - 1
    assert [e.name for e in m.effects] == ["gravity", "orientation_springs"]
    assert m.constraint_residual(m.disc.rest_q, 0.0) < 1e-15
