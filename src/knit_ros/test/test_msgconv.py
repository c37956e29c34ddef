import numpy as np
import pytest

from knit_interfaces.msg import RestState, SimDiagnostics, Topology
from knit_ros.msgconv import ShapeError, arrays, fill


def test_round_trip_every_array_type_and_nested():
    pts = np.random.default_rng(0).normal(size=(50, 3))
    msg = fill(RestState(), {
        "yarn_mode": "per_row",
        "yarns": {"point_offsets": np.array([0, 20, 50]), "points": pts, "tension": [0.5, 0.5]},
        "bonding_bed": np.array([0, 1, 1], dtype=np.int64),
        "stitch_row": np.array([-1, 3]),
        "needle_pitch": np.float32(1.8e-3),
    })
    back = arrays(msg)
    np.testing.assert_array_equal(back["yarns"]["points"].reshape(-1, 3), pts)
    np.testing.assert_array_equal(back["yarns"]["point_offsets"], [0, 20, 50])
    assert back["bonding_bed"].dtype == np.uint8 and list(back["bonding_bed"]) == [0, 1, 1]
    assert list(back["stitch_row"]) == [-1, 3] and back["yarn_mode"] == "per_row"
    assert isinstance(msg.needle_pitch, float) and msg.needle_pitch == pytest.approx(1.8e-3)
    assert back["yarns"]["velocities"].size == 0


def test_strings_and_scalars():
    msg = fill(SimDiagnostics(), {"effect_names": ["gravity", "bindings"], "effect_time": [1e-4, 2e-3],
                                  "steps": 7, "paused": True})
    assert list(msg.effect_names) == ["gravity", "bindings"] and msg.steps == 7 and msg.paused is True


@pytest.mark.parametrize("fields, what", [
    ({"row_racking": [0.0, np.nan]}, "non-finite"),
    ({"loop_bed": [0, 300]}, "range"),
    ({"loop_direction": [-129]}, "range"),
    ({"no_such_field": [1]}, "no field"),
])
def test_bad_values_are_named(fields, what):
    with pytest.raises(ShapeError, match=what):
        fill(Topology(), fields)
