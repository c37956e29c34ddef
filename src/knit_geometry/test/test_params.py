import math

import pytest

from knit_geometry import GeometryError, GeometryParams, plain_stitch_length


def test_defaults_are_a_10_gauge_knit():
    p = GeometryParams()
    assert p.needle_pitch == pytest.approx(0.0254 / 10)
    assert 0.25e-3 <= p.yarn_radius <= 0.5e-3
    assert p.elevation == pytest.approx(2.2 * p.yarn_radius)
    assert p.yarn_mode == "continuous"
    assert p.tension == 0.5


def test_from_gauge_sets_pitch():
    assert GeometryParams.from_gauge(7).needle_pitch == pytest.approx(0.0254 / 7)
    with pytest.raises(GeometryError, match="gauge"):
        GeometryParams.from_gauge(0)


@pytest.mark.parametrize("field, value", [
    ("needle_pitch", -1.0), ("needle_pitch", float("nan")), ("bed_spacing", 0.0), ("yarn_radius", "thick"),
    ("course_spacing", math.inf), ("tension", 2.5), ("tension", 0.0), ("linear_density", -3e-5),
    ("spring_stiffness", 0.0), ("elevation", -1e-3), ("yarn_mode", "spiral"), ("constraint_mode", "both"),
])
def test_bad_parameter_names_itself(field, value):
    with pytest.raises(GeometryError) as e:
        GeometryParams(**{field: value})
    assert e.value.what == field
    assert field in str(e.value)


def test_inconsistent_sizes_are_rejected():
    with pytest.raises(GeometryError, match="needle_pitch"):
        GeometryParams(needle_pitch=1e-3, yarn_radius=0.3e-3)
    with pytest.raises(GeometryError, match="bed_spacing"):
        GeometryParams(bed_spacing=1.0e-3)


def test_from_stitch_length_reaches_the_length():
    for L in (9e-3, 11e-3, 14e-3):
        p = GeometryParams.from_stitch_length(L)
        assert plain_stitch_length(p) == pytest.approx(L, rel=1e-9)
    longer = GeometryParams.from_stitch_length(14e-3)
    shorter = GeometryParams.from_stitch_length(9e-3)
    assert longer.course_spacing > shorter.course_spacing
    with pytest.raises(GeometryError, match="stitch_length"):
        GeometryParams.from_stitch_length(1e-4)


def test_params_are_frozen():
    p = GeometryParams()
    with pytest.raises(Exception):
        p.yarn_radius = 1.0


def test_every_scalar_parameter_is_a_node_parameter_read_at_each_build():
    from knit_geometry import params

    class FakeNode:  # duck-typed rclpy Node
        def __init__(self):
            self.values = {}

        def has_parameter(self, name):
            return name in self.values

        def declare_parameter(self, name, value):
            self.values[name] = value

        def get_parameter(self, name):
            return type("P", (), {"value": self.values[name]})()

    node = FakeNode()
    params.declare(node)
    assert set(node.values) == set(params.node_parameters()) and "yarn_radius" in node.values
    assert params.read(node) == GeometryParams()
    node.values["yarn_radius"] = 1.2 * GeometryParams().yarn_radius
    assert params.read(node).yarn_radius == 1.2 * GeometryParams().yarn_radius
