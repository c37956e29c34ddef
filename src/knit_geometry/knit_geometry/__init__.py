"""knit_geometry: rest-state (as-knitted) yarn geometry and stitch bindings from a knit topology.

Pure library (no ROS).  Public API::

    GeometryParams(...), GeometryParams.from_gauge(npi, ...), GeometryParams.from_stitch_length(m, ...)
    GeometryError                      # ValueError naming the bad parameter / element
    build_rest_state(topology, params, limits=None) -> RestState   (fields as knit_interfaces/RestState.msg)
    estimate(topology, params) -> dict  # counts of a build (control points, bindings...), before building
    REST_LIMITS, RestStateLimitError    # work budgets, checked on those counts first
    to_fields(rest) -> dict            # message fields, nested dicts for yarns / bindings
    checks.min_clearance(rest), checks.interlock_crossings(rest, topology)
    render.render_png(rest, path)      # rerun screenshot (needs xvfb-run)
All quantities in SI units (m, kg, s, N).
"""
from .budget import REST_LIMITS, RestStateLimitError, estimate
from .params import GeometryError, GeometryParams
from .rest_state import BindingRows, RestState, build_rest_state, to_fields
from .stitch import plain_stitch_length

__all__ = ["REST_LIMITS", "RestStateLimitError", "estimate", "GeometryError", "GeometryParams", "BindingRows", "RestState", "build_rest_state", "to_fields",
           "plain_stitch_length"]
