"""knit_spline: the bases' defining properties, and that every sampling helper lands on the curve."""
import numpy as np
import pytest

from knit_spline import (cardinal_weights, catmull_rom, grid, midpoints, params, polyline, polyline_length,
                         powers, segment_weights, stacked_segments, uniform_bspline)

BASES = [catmull_rom(0.5), catmull_rom(0.2), catmull_rom(2.0), uniform_bspline()]
rng = np.random.default_rng(7)
POINTS = rng.normal(size=(9, 3))


@pytest.mark.parametrize("basis", BASES, ids=lambda b: b.name)
def test_weights_are_a_partition_of_unity_and_derivatives_sum_to_zero(basis):
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(basis.weights(u).sum(axis=-1), 1.0, atol=1e-15)
    for d in (1, 2):
        np.testing.assert_allclose(basis.weights(u, d).sum(axis=-1), 0.0, atol=1e-13)


@pytest.mark.parametrize("basis", BASES, ids=lambda b: b.name)
def test_derivatives_match_central_differences_of_the_curve(basis):
    seg, u, h = np.array([0, 2, 5]), np.array([0.1, 0.5, 0.93]), 1e-6
    for d in (1, 2):
        fd = (basis.evaluate(POINTS, seg, u + h, d - 1) - basis.evaluate(POINTS, seg, u - h, d - 1)) / (2 * h)
        np.testing.assert_allclose(basis.evaluate(POINTS, seg, u, d), fd, rtol=1e-6, atol=1e-6)


def test_catmull_rom_interpolates_the_inner_control_points_with_any_tension():
    for t in (0.1, 0.5, 1.3):
        b = catmull_rom(t)
        seg = np.arange(len(POINTS) - 3)
        np.testing.assert_allclose(b.evaluate(POINTS, seg, np.zeros(len(seg))), POINTS[1:-2], atol=1e-15)
        np.testing.assert_allclose(b.evaluate(POINTS, seg, np.ones(len(seg))), POINTS[2:-1], atol=1e-15)


def test_uniform_bspline_is_c2_across_segment_joins():
    b = uniform_bspline()
    for d in (0, 1, 2):
        np.testing.assert_allclose(b.evaluate(POINTS, np.arange(5), np.ones(5), d),
                                   b.evaluate(POINTS, np.arange(1, 6), np.zeros(5), d), atol=1e-12)


@pytest.mark.parametrize("tension", [0.0, -0.1, 2.5, np.nan, np.inf])
def test_catmull_rom_refuses_a_tension_outside_its_range(tension):
    with pytest.raises(ValueError, match="tension must be in"):
        catmull_rom(tension)


def test_powers_refuse_a_third_derivative():
    with pytest.raises(ValueError, match="derivative must be 0, 1 or 2"):
        powers(0.5, 3)


def test_cardinal_weights_with_a_tension_per_parameter_equal_each_tensions_basis():
    t = np.array([0.3, 0.5, 1.0, 2.0])
    u = np.linspace(0, 1, 7)
    for d in (0, 1, 2):
        w = cardinal_weights(u[None], t[:, None], d)                       # (4, 7, 4)
        for i, ti in enumerate(t):
            np.testing.assert_allclose(w[i], catmull_rom(ti).weights(u, d), atol=1e-15)


def test_polyline_runs_through_the_sampled_segments_and_ends_on_the_last_one():
    b = catmull_rom(0.5)
    whole = polyline(b, POINTS, 4)
    assert whole.shape == (6 * 4 + 1, 3)
    np.testing.assert_allclose(whole[0], POINTS[1], atol=1e-15)
    np.testing.assert_allclose(whole[-1], POINTS[-2], atol=1e-15)
    np.testing.assert_array_equal(b.sample(POINTS, 4), whole)
    part = polyline(b, POINTS, 4, 2, 5)                                    # segments 2, 3, 4
    np.testing.assert_allclose(part, whole[8:21], atol=1e-15)


@pytest.mark.parametrize("points, begin, end, match", [
    (POINTS[:3], 0, None, "at least 4 control points, got 3"),
    (POINTS, 3, 3, r"segments \[3, 3\)"),
    (POINTS, 0, 7, r"segments \[0, 7\) .* yarn's 6"),
    (POINTS, -1, 2, r"segments \[-1, 2\)"),
])
def test_polyline_refuses_a_range_that_is_not_on_the_yarn(points, begin, end, match):
    with pytest.raises(ValueError, match=match):
        polyline(catmull_rom(0.5), points, 4, begin, end)


def test_grid_and_params_place_the_samples():
    seg, u = grid(2, 4, 3)
    np.testing.assert_array_equal(seg, [2, 2, 2, 3, 3, 3, 3])
    np.testing.assert_allclose(u, [0, 1 / 3, 2 / 3, 0, 1 / 3, 2 / 3, 1])
    seg, u = grid(2, 4, 3, end=False)
    assert len(seg) == len(u) == 6
    np.testing.assert_allclose(params(4, end=True), [0, 0.25, 0.5, 0.75, 1])
    np.testing.assert_allclose(midpoints(4), [0.125, 0.375, 0.625, 0.875])


def test_polyline_length_of_a_straight_evenly_spaced_yarn_is_its_chord():
    pts = np.outer(np.arange(8.0), [0.003, 0.004, 0.0])                   # 5 mm apart along a line
    assert polyline_length(catmull_rom(0.5), pts, 0, 5, 16) == pytest.approx(5 * 0.005, rel=1e-12)
    assert polyline_length(catmull_rom(0.5), pts, 1, 3, 16) == pytest.approx(2 * 0.005, rel=1e-12)


def test_stacked_segments_index_each_yarn_in_the_stacked_array():
    start, yarn = stacked_segments([4, 6, 5])
    np.testing.assert_array_equal(yarn, [0, 1, 1, 1, 2, 2])
    np.testing.assert_array_equal(start, [0, 4, 5, 6, 10, 11])
    q = rng.normal(size=(15, 3))
    b = catmull_rom(0.5)
    # a segment of the stacked array is the same curve as that segment of its own yarn
    np.testing.assert_allclose(b.evaluate(q, start[3], 0.4), b.evaluate(q[4:10], 2, 0.4), atol=1e-15)


def test_segment_weights_give_each_segment_its_own_basis():
    bases = [catmull_rom(0.5), uniform_bspline()]
    u = midpoints(3)
    W = segment_weights(bases, [1, 0, 0, 1], u, 1)
    assert W.shape == (4, 3, 4)
    np.testing.assert_array_equal(W[0], uniform_bspline().weights(u, 1))
    np.testing.assert_array_equal(W[2], catmull_rom(0.5).weights(u, 1))


def test_same_rows_groups_rows_equal_to_the_tolerance_and_survives_a_hash_collision(monkeypatch):
    from knit_spline import grouping, same_rows
    base = np.random.default_rng(3).normal(size=(5, 6))
    rows = np.concatenate([base, base + 1e-15, base[::-1]])         # each row three times, two of them shifted
    first, inverse = same_rows(rows, 1e-12)
    assert len(first) == 5
    assert np.array_equal(rows[first[inverse]].round(9), rows.round(9))
    assert len(set(inverse[:5])) == 5 and np.array_equal(inverse[:5], inverse[5:10])
    assert np.array_equal(inverse[10:], inverse[:5][::-1])
    assert len(same_rows(rows + np.arange(15)[:, None] * 1e-9, 1e-12)[0]) == 15   # 1 nm apart: all distinct
    # every row hashing alike must not merge distinct rows: the check falls back to sorting whole rows
    monkeypatch.setattr(grouping.np, "random", type("R", (), {"default_rng": staticmethod(
        lambda seed: type("G", (), {"integers": staticmethod(lambda lo, hi, n: np.zeros(n, np.int64))})())}))
    first2, inverse2 = same_rows(rows, 1e-12)
    assert len(first2) == 5 and np.array_equal(rows[first2[inverse2]].round(9), rows.round(9))
    assert same_rows(np.zeros((0, 4)), 1.0)[0].size == 0
