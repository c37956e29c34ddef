"""Effects: composable force and constraint modules, built only when a scene names them (the registry below).

One module per family behind the interface in `base` (StepContext, Effect, ConstraintEffect):
`elastic` (stretching, damping, bending), `external` (gravity, air drag, loads), `springs` (orientation springs),
`contact` (yarn-yarn penalty contact), `constraints` (bindings, pins and clamps, prescribed motion).
"""
from __future__ import annotations

from ..errors import ModelError
from .base import ConstraintEffect, Effect, StepContext
from .constraints import Bindings, Pins, PrescribedMotion
from .contact import Contact
from .elastic import Bending, Damping, Stretching
from .external import AirDrag, Gravity, Load
from .springs import OrientationSprings

__all__ = [
    "StepContext", "Effect", "ConstraintEffect", "Stretching", "Damping", "Bending", "Gravity", "AirDrag", "Load",
    "OrientationSprings", "Contact", "Bindings", "Pins", "PrescribedMotion", "EFFECTS", "build_effect",
]

EFFECTS = {
    "gravity": Gravity, "stretching": Stretching, "bending": Bending, "damping": Damping,
    "air_drag": AirDrag, "bindings": Bindings, "orientation_springs": OrientationSprings, "pins": Pins,
    "prescribed_motion": PrescribedMotion, "load": Load, "contact": Contact,
}


def build_effect(model, spec):
    """spec: {"name": str, **params} or (name, params) or a bare name."""
    if isinstance(spec, str):
        name, params = spec, {}
    elif isinstance(spec, dict):
        params = dict(spec)
        name = params.pop("name", None)
    elif isinstance(spec, (tuple, list)) and len(spec) == 2:
        name, params = spec[0], dict(spec[1])
    else:
        raise ModelError(f"bad effect spec {spec!r}")
    if name not in EFFECTS:
        raise ModelError(f"unknown effect {name!r}; registered: {sorted(EFFECTS)}")
    try:
        return EFFECTS[name](model, **params)
    except TypeError as exc:
        raise ModelError(f"effect {name!r}: bad parameters: {exc}") from None
