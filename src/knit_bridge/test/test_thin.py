"""Thin yarn states: float32 positions of a well-formed yarn state; shapes checked; rate decimation."""
import numpy as np
import pytest

from knit_bridge.thin import Decimator, thin_fields


def _fields(n=7, offsets=(0, 3, 7), radius=(1e-3, 2e-3)):
    pts = np.linspace(-0.05, 0.05, 3 * n)
    return {"rest_generation": 4, "sim_time": 1.25,
            "yarns": {"points": pts, "point_offsets": np.array(offsets, np.uint32),
                      "radius": np.array(radius), "velocities": np.ones(3 * n)}}


def test_positions_in_float32_and_nothing_else():
    out = thin_fields(_fields())
    assert out["points"].dtype == np.float32 and out["radius"].dtype == np.float32
    np.testing.assert_allclose(out["points"], _fields()["yarns"]["points"], rtol=0, atol=1e-8)
    assert out["rest_generation"] == 4 and out["sim_time"] == 1.25 and list(out["point_offsets"]) == [0, 3, 7]
    assert "velocities" not in out


@pytest.mark.parametrize("bad, what", [
    (dict(n=7, offsets=(0, 3, 6)), "partition"),
    (dict(n=7, offsets=(0, 5, 3, 7), radius=(1, 1, 1)), "partition"),
    (dict(n=7, radius=(1e-3,)), "radius"),
])
def test_bad_shapes_are_named(bad, what):
    with pytest.raises(ValueError, match=what):
        thin_fields(_fields(**bad))


def test_non_finite_and_ragged_points():
    f = _fields()
    f["yarns"]["points"] = f["yarns"]["points"].copy()
    f["yarns"]["points"][4] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        thin_fields(f)
    f = _fields()
    f["yarns"]["points"] = f["yarns"]["points"][:-1]
    with pytest.raises(ValueError, match="3 per control point"):
        thin_fields(f)


def test_decimation_keeps_one_sample_per_period_on_a_grid():
    d = Decimator(5.0)  # 0.2 s
    times = np.arange(0.0, 2.0, 0.05)  # 20 Hz for 2 s
    kept = [t for t in times if d.due(t)]
    assert len(kept) == 10 and np.allclose(np.diff(kept), 0.2)
    d = Decimator(5.0)
    assert d.due(0.0) and not d.due(0.1) and d.due(0.21) and d.due(0.4) and d.due(5.0) and not d.due(5.1)
    assert all(Decimator(0.0).due(t) for t in times)
    with pytest.raises(ValueError):
        Decimator(float("nan"))
