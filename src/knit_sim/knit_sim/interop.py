"""Glue from knit_geometry's RestState (or its message fields) to knit_sim inputs, duck-typed (no import of
knit_geometry): rest.yarns, rest.tension, rest.radius, rest.linear_density, rest.bindings.<Bindings.msg arrays>."""
from __future__ import annotations

import numpy as np

from .material import Yarn

BINDING_FIELDS = ("row_offsets", "point_index", "weight")
SLIDING_FIELDS = ("contact_yarn_a", "contact_segment_a", "contact_u_a",   # where each row's contact point is
                  "contact_yarn_b", "contact_segment_b", "contact_u_b")   # on either yarn
SPRING_FIELDS = ("spring_offsets", "spring_point_index", "spring_weight", "spring_rest_length", "spring_stiffness")


def _get(obj, name):
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def yarns_from_rest_state(rest) -> list[Yarn]:
    """Per-yarn Yarn objects (global point order = concatenation, as in the rest state)."""
    ys = _get(rest, "yarns")
    tension, radius, lam = (np.broadcast_to(np.asarray(_get(rest, k), float), (len(ys),))
                            for k in ("tension", "radius", "linear_density"))
    return [Yarn(np.asarray(p, float), float(t), float(r), float(l)) for p, t, r, l in zip(ys, tension, radius, lam)]


def binding_specs(bindings, springs: bool = True) -> list[dict]:
    """Effect specs "bindings" (+ "orientation_springs" if it has springs) from Bindings.msg-shaped data."""
    specs = [{"name": "bindings", **{k: np.asarray(_get(bindings, k)) for k in BINDING_FIELDS}}]
    if springs and len(np.asarray(_get(bindings, "spring_offsets"))) > 1:
        specs.append({"name": "orientation_springs", **{k: np.asarray(_get(bindings, k)) for k in SPRING_FIELDS}})
    return specs
