"""Yarn input data and material parameters (SI units), validated on construction.

Data contract (fixed): per yarn a (n_i, 3) float array of rest control points (m), a Catmull-Rom tension,
a radius (m) and a linear density (kg/m per REST length). Global control point index = concatenation of yarns.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .errors import MaterialError, ModelError


def _positive(name: str, value, allow_zero: bool = False, where: str = "") -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MaterialError(f"{name}{where} must be a number, got {value!r}") from None
    ok = np.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        need = ">= 0" if allow_zero else "> 0"
        raise MaterialError(f"{name}{where} must be finite and {need}, got {value!r}")
    return v


@dataclass(frozen=True)
class Yarn:
    """One yarn: rest control points (n, 3) in m, spline tension, radius (m), linear density (kg/m of rest length)."""

    points: np.ndarray
    tension: float = 0.5
    radius: float = 1e-3
    linear_density: float = 1e-4
    basis: str = "catmull_rom"  # or "uniform_bspline" (tension then ignored)

    def __post_init__(self):
        p = np.array(self.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ModelError(f"yarn points must have shape (n, 3), got {p.shape}")
        if p.shape[0] < 4:
            raise ModelError(f"a yarn needs at least 4 control points, got {p.shape[0]}")
        if not np.all(np.isfinite(p)):
            bad = np.argwhere(~np.isfinite(p))[0]
            raise ModelError(f"yarn rest point {bad[0]} axis {bad[1]} is not finite")
        p.setflags(write=False)
        object.__setattr__(self, "points", p)
        _positive("radius", self.radius)
        _positive("linear_density", self.linear_density)
        if self.basis not in ("catmull_rom", "uniform_bspline"):
            raise ModelError(f"unknown spline basis {self.basis!r}")
        if self.basis == "catmull_rom":
            t = float(self.tension)
            if not (np.isfinite(t) and 0.0 < t <= 2.0):
                raise MaterialError(f"Catmull-Rom tension must be in (0, 2], got {self.tension!r}")


@dataclass(frozen=True)
class Material:
    """Elastic yarn material. Either E (Pa) with the yarn radius (A = pi r^2, I = pi r^4 / 4), or EA (N) and
    EI (N m^2) given directly (effective yarn stiffness, which for a spun yarn is far below the fibre's E*A).
    Values given directly win."""

    young_modulus: Optional[float] = None   # Pa
    EA: Optional[float] = None              # N
    EI: Optional[float] = None              # N m^2

    def __post_init__(self):
        if self.young_modulus is not None:
            _positive("young_modulus", self.young_modulus)
        if self.EA is not None:
            _positive("EA", self.EA)
        if self.EI is not None:
            _positive("EI", self.EI, allow_zero=True)
        if self.young_modulus is None and (self.EA is None or self.EI is None):
            raise MaterialError("material needs young_modulus, or both EA and EI")

    _ALIASES = {"young_modulus": "young_modulus", "youngs_modulus": "young_modulus", "E": "young_modulus",
                "EA": "EA", "EI": "EI"}

    @classmethod
    def from_dict(cls, d: dict) -> "Material":
        """From a scene's material mapping: young_modulus (alias youngs_modulus, E) in Pa, EA in N, EI in N m^2.
        An unknown key raises MaterialError naming it."""
        kw = {}
        for k, v in dict(d or {}).items():
            if k not in cls._ALIASES:
                raise MaterialError(f"unknown material parameter {k!r}; known: {sorted(cls._ALIASES)}")
            kw[cls._ALIASES[k]] = v
        return cls(**kw)

    def stiffness(self, radius: float) -> tuple[float, float]:
        """(EA, EI) for a yarn of this radius (m)."""
        r = _positive("radius", radius)
        ea = self.EA if self.EA is not None else self.young_modulus * np.pi * r * r
        ei = self.EI if self.EI is not None else self.young_modulus * np.pi * r ** 4 / 4.0
        return float(ea), float(ei)


#: Wool-like defaults: fibre-level E = 1 GPa on the full yarn section (very stiff in stretch).
WOOL = Material(young_modulus=1.0e9)
