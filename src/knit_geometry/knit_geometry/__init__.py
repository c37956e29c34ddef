"""knit_geometry: rest-state (as-knitted) yarn geometry and stitch bindings from a knit topology.

Pure library (no ROS).  Public API::

    GeometryParams(...), GeometryParams.from_gauge(npi, ...), GeometryParams.from_stitch_length(m, ...)
    GeometryError                      # ValueError naming the bad parameter / element
    build_rest_state(topology, params) -> RestState   (fields as knit_interfaces/RestState.msg)
    to_fields(rest) -> dict            # message fields, nested dicts for yarns / bindings
    checks.min_clearance(rest), checks.interlock_crossings(rest, topology)
    render.render_png(rest, path)      # rerun screenshot (needs xvfb-run)
All quantities in SI units (m, kg, s, N).
"""
from .params import GeometryError, GeometryParams
from .rest_state import Bindings, RestState, build_rest_state, to_fields
from .stitch import plain_stitch_length

__all__ = ["GeometryError", "GeometryParams", "Bindings", "RestState", "build_rest_state", "to_fields",
           "plain_stitch_length"]
