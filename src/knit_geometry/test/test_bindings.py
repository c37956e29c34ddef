import numpy as np
import pytest

import knit_topology as kt
from knit_geometry import GeometryParams, build_rest_state
from knit_spline import catmull_rom

import tyings


def _rotation(seed):
    rng = np.random.default_rng(seed)
    a, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return a * np.sign(np.linalg.det(a)), rng.normal(size=3) * 0.05


@pytest.mark.parametrize("name", tyings.names())
@pytest.mark.parametrize("mode", ["one_sided", "symmetric"])
def test_constraints_hold_at_rest_and_are_rigid_invariant(name, mode):
    t = tyings.load(name)
    r = build_rest_state(t, GeometryParams(constraint_mode=mode))
    b = r.bindings
    q = r.points
    npull = len(t.pull_through_pairs())
    per_pull = 2 if mode == "one_sided" else 4
    assert b.n_constraints == per_pull * npull
    assert np.abs(b.residual(q)).max() < 1e-12                       # holds at rest (m)
    sums = np.add.reduceat(b.weight, b.row_offsets[:-1].astype(int))
    assert np.abs(sums).max() < 1e-12                                # affine: weights sum to 0
    R, tr = _rotation(len(name))
    assert np.abs(b.residual(q @ R.T + tr)).max() < 1e-12           # rigid motions keep it
    # springs: rest length is the rest distance, unchanged by a rigid motion
    d = np.linalg.norm(b.spring_vectors(q @ R.T + tr), axis=1)
    np.testing.assert_allclose(d, b.spring_rest_length, rtol=0, atol=1e-12)
    assert np.all(b.spring_stiffness == r.params.spring_stiffness)
    assert b.n_springs == 4 * npull


def test_constraint_is_linear_with_constant_jacobian():
    r = build_rest_state(kt.load_named("rib1x1"))
    b = r.bindings
    A = b.constraint_matrix(len(r.points))
    rng = np.random.default_rng(1)
    q1, q2 = rng.normal(size=(2, len(r.points), 3))
    np.testing.assert_allclose(A @ q1, b.residual(q1), atol=1e-12)
    np.testing.assert_allclose(b.residual(q1 + 2.0 * q2), b.residual(q1) + 2.0 * b.residual(q2), atol=1e-12)


def test_constraint_ties_pulled_through_yarn_to_held_loop():
    """Moving one row's yarn (the pulled-through loops) off the row below violates exactly the
    constraints of the pull-throughs between them, by the displacement."""
    t = kt.load_named("jersey20")
    r = build_rest_state(t, GeometryParams(yarn_mode="per_row"))
    b = r.bindings
    q = r.points.copy()
    y = 7
    delta = np.array([0.0, 0.0, 1.0e-4])
    q[r.point_offsets[y]: r.point_offsets[y + 1]] += delta
    res = b.residual(q)
    pairs = t.pull_through_pairs()
    child_row = np.array([t.loops[pairs[k][0]].row for k in b.constraint_pull])
    parent_row = np.array([t.loops[pairs[k][1]].row for k in b.constraint_pull])
    moved_child = child_row == y
    moved_parent = parent_row == y
    np.testing.assert_allclose(res[moved_child], np.broadcast_to(delta, res[moved_child].shape), atol=1e-12)
    np.testing.assert_allclose(res[moved_parent], np.broadcast_to(-delta, res[moved_parent].shape), atol=1e-12)
    assert np.abs(res[~moved_child & ~moved_parent]).max() < 1e-12


def test_contacts_are_on_the_right_yarns_and_stitches():
    t = kt.load_named("full_cardigan")
    r = build_rest_state(t)
    b = r.bindings
    pairs = t.pull_through_pairs()
    q = r.points
    basis = catmull_rom(r.params.tension)
    for k in range(b.n_constraints):
        ch, pa = pairs[b.constraint_pull[k]]
        assert b.contact_yarn_a[k] == r.stitch_yarn[ch] and b.contact_yarn_b[k] == r.stitch_yarn[pa]
        assert r.stitch_segment_begin[ch] <= b.contact_segment_a[k] < r.stitch_segment_end[ch]
        assert r.stitch_segment_begin[pa] <= b.contact_segment_b[k] < r.stitch_segment_end[pa]
        assert 0.0 <= b.contact_u_a[k] <= 1.0 and 0.0 <= b.contact_u_b[k] <= 1.0
        pa_pt = basis.evaluate(r.yarns[b.contact_yarn_a[k]], b.contact_segment_a[k], b.contact_u_a[k])
        pb_pt = basis.evaluate(r.yarns[b.contact_yarn_b[k]], b.contact_segment_b[k], b.contact_u_b[k])
        # a contact is a close approach: yarns touch (about 2 radii), not far apart
        assert 1.9 * r.params.yarn_radius < np.linalg.norm(pa_pt - pb_pt) < 4.0 * r.params.yarn_radius
    # the constrained point's weights are the spline basis weights of its contact (first 4 entries)
    w0 = b.weight[b.row_offsets[0]: b.row_offsets[0] + 4]
    np.testing.assert_allclose(w0, basis.weights(np.array([b.contact_u_a[0]]))[0])
    assert list(b.point_index[:4]) == list(r.point_offsets[b.contact_yarn_a[0]] + b.contact_segment_a[0]
                                           + np.arange(4))


@pytest.mark.parametrize("name", tyings.names())
def test_pull_throughs_of_one_shape_share_a_contact_search_with_the_result_of_searching_each(name, monkeypatch):
    from knit_geometry import rest_state, to_fields
    t = tyings.load(name)
    shared = to_fields(build_rest_state(t, GeometryParams()))
    calls = []
    real = rest_state._closest
    monkeypatch.setattr(rest_state, "_closest", lambda *a: calls.append(len(a[2])) or real(*a))
    monkeypatch.setattr(rest_state, "same_rows", lambda v, tol: (np.arange(len(v)), np.arange(len(v))))
    each = to_fields(build_rest_state(t, GeometryParams()))
    b0, b1 = shared["bindings"], each["bindings"]
    for key in ("contact_segment_a", "contact_u_a", "contact_segment_b", "contact_u_b", "point_index", "weight",
                "spring_point_index", "spring_weight", "spring_rest_length"):
        assert np.array_equal(np.asarray(b0[key]), np.asarray(b1[key])), key
    assert sum(calls) == 4 * len(t.pull_through_pairs())      # the patched run did search every pull-through
