"""Typed errors of the knit_sim library (never a NaN state: bad input fails loudly, naming what and where)."""
from __future__ import annotations


class KnitSimError(Exception):
    """Base class of every knit_sim error."""


class MaterialError(KnitSimError, ValueError):
    """A non-physical material or yarn parameter (negative / NaN modulus, density, radius...)."""


class ModelError(KnitSimError, ValueError):
    """Inconsistent model input: mismatched shapes, bad indices, unknown effect, singular constraints."""


class SimulationError(KnitSimError, RuntimeError):
    """A step could not be completed down to the step floor. `state` is the last good state."""

    def __init__(self, message: str, state=None, info=None):
        super().__init__(message)
        self.state = state
        self.info = info
