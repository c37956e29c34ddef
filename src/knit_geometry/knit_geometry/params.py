"""Physical parameters of the rest-state geometry (SI units throughout).

Every length is in metres, masses in kilograms, stiffnesses in N/m.  The defaults describe a
10-gauge (10 needles per inch) wool-like knit: needle pitch 2.54 mm, yarn radius 0.25 mm,
course spacing 2.0 mm, needle-bed spacing 2.4 mm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

INCH = 0.0254  # m

YARN_MODES = ("continuous", "per_row")
CONSTRAINT_MODES = ("one_sided", "symmetric")


class GeometryError(ValueError):
    """Bad geometry input: a parameter, a topology element, or an impossible layout.

    ``what`` names the offending parameter or element, ``where`` (optional) locates it
    (e.g. ``"loop 12 (row 3, needle 5)"``).
    """

    def __init__(self, message: str, what: str = "", where: str = ""):
        self.what = what
        self.where = where
        full = message
        if what:
            full = f"{what}: {message}"
        if where:
            full = f"{full} (at {where})"
        super().__init__(full)


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise GeometryError(f"must be a number, got {value!r}", what=name) from None
    if not math.isfinite(v) or v <= 0.0:
        raise GeometryError(f"must be a finite positive number, got {value!r}", what=name)
    return v


@dataclass(frozen=True)
class GeometryParams:
    """Rest-state parameters, SI units.

    needle_pitch      m     distance between neighbouring needles of one bed (wale spacing as knitted)
    bed_spacing       m     distance between the front and back needle-bed planes (z direction)
    yarn_radius       m     yarn (centre line to surface) radius, constant along the yarn
    course_spacing    m     distance between consecutive rows (courses) in y
    tension           1     Catmull-Rom tension tau in (0, 2]; 0.5 is classic Catmull-Rom
    linear_density    kg/m  yarn mass per unit rest length (default 7e-5 kg/m = 70 tex, about Nm 14,
                            a 2/28 Nm wool typical of 10-gauge knitting)
    yarn_mode         -     "continuous": one yarn per carrier through all its rows (selvedge turns);
                            "per_row": the paper's one yarn per row (8N+3 control points per row)
    spring_stiffness  N/m   stiffness of every orientation spring
    elevation         m     loop elevation amplitude h (z offset of legs/head/feet from the bed plane);
                            None -> 2.2 * yarn_radius
    constraint_mode   -     "one_sided": one constraint per contact (the pulled-through yarn's contact point
                            in the held loop's frame); "symmetric": also the held loop's contact point in the
                            pulled-through loop's frame (the paper's pair B1-in-(A2B2C2), B2-in-(A1B1C1))
    relax_iterations  -     passes of the clearance relaxation (relax.py) pushing apart yarn parts closer
                            than 2.05 radii after the layout; 0 = the raw layout
    """

    needle_pitch: float = INCH / 10
    bed_spacing: float = 2.4e-3
    yarn_radius: float = 0.25e-3
    course_spacing: float = 2.0e-3
    tension: float = 0.5
    linear_density: float = 7.0e-5
    yarn_mode: str = "continuous"
    spring_stiffness: float = 100.0
    elevation: float | None = None
    constraint_mode: str = "one_sided"
    relax_iterations: int = 60

    def __post_init__(self):
        if isinstance(self.relax_iterations, bool) or not isinstance(self.relax_iterations, (int, np.integer)) \
                or self.relax_iterations < 0:
            raise GeometryError(f"must be a whole number >= 0, got {self.relax_iterations!r}",
                                what="relax_iterations")
        object.__setattr__(self, "relax_iterations", int(self.relax_iterations))
        for name in ("needle_pitch", "bed_spacing", "yarn_radius", "course_spacing", "linear_density",
                     "spring_stiffness"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        t = _positive("tension", self.tension)
        if t > 2.0:
            raise GeometryError(f"must be in (0, 2], got {self.tension!r}", what="tension")
        object.__setattr__(self, "tension", t)
        if self.elevation is None:
            object.__setattr__(self, "elevation", 2.2 * self.yarn_radius)
        else:
            object.__setattr__(self, "elevation", _positive("elevation", self.elevation))
        if self.yarn_mode not in YARN_MODES:
            raise GeometryError(f"must be one of {YARN_MODES}, got {self.yarn_mode!r}", what="yarn_mode")
        if self.constraint_mode not in CONSTRAINT_MODES:
            raise GeometryError(f"must be one of {CONSTRAINT_MODES}, got {self.constraint_mode!r}",
                                what="constraint_mode")
        r = self.yarn_radius
        # The layout needs room: neighbouring heads of one row are 0.3 pitch apart, loop layers 2h apart.
        if self.needle_pitch < 6.0 * r:
            raise GeometryError(f"{self.needle_pitch:g} m is too small for yarn radius {r:g} m "
                                f"(need >= 6 radii)", what="needle_pitch")
        if self.course_spacing < 4.0 * r:
            raise GeometryError(f"{self.course_spacing:g} m is too small for yarn radius {r:g} m "
                                f"(need >= 4 radii)", what="course_spacing")
        if self.elevation < 1.0 * r:
            raise GeometryError(f"{self.elevation:g} m is below one yarn radius ({r:g} m)", what="elevation")
        if self.bed_spacing < 2.0 * self.elevation + 2.0 * r:
            raise GeometryError(f"{self.bed_spacing:g} m is too small: front and back loop layers would "
                                f"overlap (need >= 2*elevation + 2*yarn_radius = "
                                f"{2 * self.elevation + 2 * r:g} m)", what="bed_spacing")

    # -- alternative constructors ---------------------------------------------------------------
    @classmethod
    def from_gauge(cls, gauge: float, **kw) -> "GeometryParams":
        """Parameters for a machine gauge in needles per inch (needle_pitch = 0.0254 m / gauge)."""
        g = _positive("gauge", gauge)
        return cls(needle_pitch=INCH / g, **kw)

    @classmethod
    def from_stitch_length(cls, stitch_length: float, **kw) -> "GeometryParams":
        """Parameters whose plain (jersey) stitch absorbs ``stitch_length`` m of yarn.

        Solves for course_spacing (bisection on the rest geometry of one jersey stitch); all other
        parameters come from ``kw``.  Raises GeometryError when the length cannot be reached.
        """
        from .stitch import plain_stitch_length  # local import: stitch imports params

        target = _positive("stitch_length", stitch_length)
        kw = dict(kw)
        kw.pop("course_spacing", None)
        probe = cls(**kw)
        lo, hi = 4.0 * probe.yarn_radius, 20.0 * probe.needle_pitch
        f_lo = plain_stitch_length(cls(course_spacing=lo, **kw))
        f_hi = plain_stitch_length(cls(course_spacing=hi, **kw))
        if not (f_lo <= target <= f_hi):
            raise GeometryError(f"{target:g} m is outside the reachable range [{f_lo:g}, {f_hi:g}] m for "
                                f"these pitch/radius/elevation", what="stitch_length")
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if plain_stitch_length(cls(course_spacing=mid, **kw)) < target:
                lo = mid
            else:
                hi = mid
        return cls(course_spacing=0.5 * (lo + hi), **kw)

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


# -- the rest-state node's parameters: every scalar GeometryParams field, same name and unit (duck-typed node) --
_SCALARS = (bool, int, float, str)


def node_parameters() -> dict:
    """name -> default of every GeometryParams field a ROS parameter can hold."""
    defaults = GeometryParams()
    return {f.name: getattr(defaults, f.name) for f in fields(GeometryParams)
            if isinstance(getattr(defaults, f.name), _SCALARS)}


def declare(node) -> None:
    for name, default in node_parameters().items():
        if not node.has_parameter(name):
            node.declare_parameter(name, default)


def read(node) -> GeometryParams:
    """The node's current GeometryParams (read at each build: a `ros2 param set` applies to the next one)."""
    return GeometryParams(**{name: node.get_parameter(name).value for name in node_parameters()})
