"""Thin yarn states for remote viewers: positions only, float32, at most `rate` per second. Pure (no rclpy)."""
from __future__ import annotations

import numpy as np


class Decimator:
    """Lets through at most one sample per 1/rate s of the clock it is given (rate <= 0: every sample)."""

    def __init__(self, rate: float):
        if not np.isfinite(rate):
            raise ValueError(f"thin rate must be finite, got {rate}")
        self.period = 1.0 / rate if rate > 0 else 0.0
        self._next = -np.inf

    def due(self, t: float) -> bool:
        if t < self._next:
            return False
        # Next slot on the period grid, so a late sample does not shift every later one.
        self._next = t + self.period if t - self._next > self.period else self._next + self.period
        return True


def thin_fields(fields: dict) -> dict:
    """YarnState arrays (knit_ros.msgconv.arrays) -> YarnStateThin fields; ValueError naming a bad shape."""
    yarns = fields["yarns"]
    points, offsets, radius = yarns["points"], yarns["point_offsets"], yarns["radius"]
    if points.size % 3:
        raise ValueError(f"yarns.points has {points.size} values, not 3 per control point")
    n = points.size // 3
    if offsets.size < 1 or offsets[0] != 0 or offsets[-1] != n or np.any(np.diff(offsets.astype(np.int64)) < 0):
        raise ValueError(f"yarns.point_offsets {offsets[:4]}... do not partition {n} control points")
    if radius.size != offsets.size - 1:
        raise ValueError(f"yarns.radius has {radius.size} values for {offsets.size - 1} yarns")
    if not np.isfinite(points).all():
        raise ValueError("yarns.points has non-finite values")
    return {"rest_generation": fields["rest_generation"], "sim_time": fields["sim_time"],
            "point_offsets": offsets, "points": points.astype(np.float32), "radius": radius.astype(np.float32)}
