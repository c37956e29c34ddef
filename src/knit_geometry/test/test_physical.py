"""The rest state is physically acceptable for every tying: no interpenetration, every
pull-through realised in 3D, and a check that would catch a wrong elevation."""
import numpy as np
import pytest

import knit_topology as kt
from knit_geometry import GeometryParams, build_rest_state
from knit_geometry.checks import interlock_crossings, min_clearance

import tyings


@pytest.fixture(scope="module", params=tyings.names())
def case(request):
    t = tyings.load(request.param)
    return request.param, t, build_rest_state(t, GeometryParams())


def test_relaxation_only_moves_special_tyings_and_little():
    for name, moved in (("jersey20", False), ("rib2x2", False), ("tuck", True), ("cable", True)):
        t = kt.load_named(name)
        a = build_rest_state(t, GeometryParams(relax_iterations=0)).points
        b = build_rest_state(t, GeometryParams()).points
        shift = np.linalg.norm(a - b, axis=1).max()
        assert (shift > 0) == moved, name
        assert shift < 1.5 * GeometryParams().yarn_radius, name


def test_no_interpenetration(case):
    name, t, r = case
    c = min_clearance(r)
    print(f"{name}: min clearance {c.distance * 1e3:.3f} mm = {c.ratio:.2f} yarn radii")
    assert c.ratio >= tyings.clearance_min(name), (name, c)


def test_every_pull_through_is_interlocked(case):
    name, t, r = case
    x = interlock_crossings(r, t)
    assert len(x) == len(t.pull_through_pairs()) > 0
    assert np.all(x[:, 0] == 1) and np.all(x[:, 1] == -1), (name, np.unique(x, axis=0))


def test_per_row_and_continuous_share_the_stitches(case):
    name, t, r = case
    pr = build_rest_state(t, GeometryParams(yarn_mode="per_row"))
    # the layout places the same bonding points in both modes; the clearance relaxation (which sees
    # the selvedge turns) may move them by a small fraction of a yarn radius
    raw_c = build_rest_state(t, GeometryParams(relax_iterations=0))
    raw_p = build_rest_state(t, GeometryParams(yarn_mode="per_row", relax_iterations=0))
    np.testing.assert_allclose(raw_p.bonding_points, raw_c.bonding_points, atol=1e-12)
    np.testing.assert_allclose(pr.bonding_points, r.bonding_points, atol=0.1 * r.params.yarn_radius)
    assert np.all(interlock_crossings(pr, t) == [1, -1])


def _mirror_rows(r, rows_to_flip):
    """Per-row rest state with the elevation of some rows mirrored about the front bed plane."""
    yarns = []
    zb = 0.5 * r.bed_spacing
    for y, q in enumerate(r.yarns):
        q = q.copy()
        if r.yarn_row[y] in rows_to_flip:
            q[:, 2] = 2 * zb - q[:, 2]
        yarns.append(q)
    return r.__class__(**{**r.__dict__, "yarns": tuple(yarns)})


def test_interlock_check_fails_on_a_wrong_elevation():
    t = kt.load_named("jersey")
    r = build_rest_state(t, GeometryParams(yarn_mode="per_row"))
    assert np.all(interlock_crossings(r, t) == [1, -1])
    bad = _mirror_rows(r, set(range(1, len(t.rows), 2)))   # odd rows: legs behind, heads in front
    x = interlock_crossings(bad, t)
    assert not np.all(x == [1, -1])
    assert np.mean(np.all(x == [1, -1], axis=1)) < 0.5
    flat = r.__class__(**{**r.__dict__, "yarns": tuple(np.c_[q[:, :2], np.zeros(len(q))] for q in r.yarns)})
    assert not np.all(interlock_crossings(flat, t) == [1, -1])


def test_jersey20_binding_counts():
    t = kt.load_named("jersey20")
    r = build_rest_state(t)
    assert r.bindings.n_constraints == 2 * 380 and r.bindings.n_springs == 4 * 380
