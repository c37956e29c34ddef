"""The one path from a rest-state message to a Model: RestInput (the message's fields, validated once, as numpy
arrays in SI units) and build_model (exactly the scene's effects on it, arrays taken from the rest state, control
points chosen by the scene's selectors; errors name the scene key). Pure (no ROS)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import KnitSimError, ModelError
from .interop import BINDING_FIELDS, SLIDING_FIELDS, SPRING_FIELDS
from .material import Material, Yarn
from .model import Model
from .scene import Scene, SceneError, integrator_settings

# Effects whose arrays come from the rest state's Bindings (the scene only tunes them).
_FROM_BINDINGS = {"bindings": BINDING_FIELDS, "orientation_springs": SPRING_FIELDS}
# Effects that act on control points chosen with `select` (or explicit `points`).
_SELECTS = {"pins", "prescribed_motion", "load"}


@dataclass(frozen=True)
class RestInput:
    """The parts of a RestState message the mechanics needs, as numpy arrays (SI units)."""

    generation: int
    point_offsets: np.ndarray      # (Y+1,)
    points: np.ndarray             # (N, 3) m
    tension: np.ndarray            # (Y,)
    radius: np.ndarray             # (Y,) m
    linear_density: np.ndarray     # (Y,) kg/m
    stitch_yarn: np.ndarray
    stitch_row: np.ndarray
    stitch_segment_begin: np.ndarray
    stitch_segment_end: np.ndarray
    bindings: dict

    @classmethod
    def from_fields(cls, f: dict) -> "RestInput":
        """From knit_ros.msgconv.arrays(RestState msg) (or knit_geometry.to_fields); validates shapes."""
        y = f.get("yarns") or {}
        try:
            offs = np.asarray(y["point_offsets"], dtype=np.int64)
            pts = np.asarray(y["points"], dtype=float)
        except KeyError as exc:
            raise ModelError(f"rest state has no yarns.{exc.args[0]}") from None
        if offs.size < 2 or offs[0] != 0 or np.any(np.diff(offs) < 4):
            raise ModelError(f"rest state: yarns.point_offsets {offs[:8].tolist()}... must start at 0 and give "
                             f">= 4 control points per yarn")
        if pts.size != 3 * offs[-1]:
            raise ModelError(f"rest state: yarns.points has {pts.size} values, point_offsets says "
                             f"{offs[-1]} points ({3 * offs[-1]} values)")
        pts = pts.reshape(-1, 3)
        if not np.isfinite(pts).all():
            raise ModelError(f"rest state: control point {int(np.argwhere(~np.isfinite(pts))[0, 0])} is not finite")
        ny = offs.size - 1
        per_yarn = {}
        for key in ("tension", "radius", "linear_density"):
            a = np.asarray(y.get(key, ()), dtype=float)
            if a.size != ny:
                raise ModelError(f"rest state: yarns.{key} has {a.size} values for {ny} yarns")
            per_yarn[key] = a
        st = {k: np.asarray(f.get(k, ()), dtype=np.int64) for k in
              ("stitch_yarn", "stitch_row", "stitch_segment_begin", "stitch_segment_end")}
        if len({v.size for v in st.values()}) > 1:
            raise ModelError("rest state: stitch_* arrays differ in length")
        _check_bindings(f.get("bindings") or {}, pts.shape[0])  # a bad array is a bad rest state, not a bad scene
        return cls(int(f.get("generation", 0)), offs, pts, bindings=dict(f.get("bindings") or {}), **per_yarn, **st)

    def select(self, selector) -> np.ndarray:
        """Global control point indices named by a selector:
        'top_row' / 'bottom_row' (every control point of the stitches of the last / first row),
        'left_column' / 'right_column' (of the stitch with the least / greatest mean x in every row: the edge
        wales, for a course-direction clamp), {'rows': [r, ...]} (negative counts from the top),
        {'points': [i, ...]}, 'all'."""
        if selector == "all":
            return np.arange(self.points.shape[0])
        if isinstance(selector, dict) and set(selector) == {"points"}:
            return np.unique(np.asarray(selector["points"], dtype=np.int64))
        if self.stitch_row.size == 0:
            raise ModelError(f"selector {selector!r} needs stitches in the rest state")
        top, bottom = int(self.stitch_row.max()), int(self.stitch_row.min())
        base = self.point_offsets[self.stitch_yarn]
        first, stop = base + self.stitch_segment_begin, base + self.stitch_segment_end + 3
        if selector in ("left_column", "right_column"):
            csum = np.concatenate([np.zeros((1, 3)), np.cumsum(self.points, axis=0)])
            x = (csum[stop, 0] - csum[first, 0]) / np.maximum(stop - first, 1)         # mean x of each stitch
            sign = 1.0 if selector == "left_column" else -1.0
            order = np.lexsort((sign * x, self.stitch_row))
            rows_sorted = self.stitch_row[order]
            k = order[np.r_[True, rows_sorted[1:] != rows_sorted[:-1]]]                  # first of every row
            return np.unique(np.concatenate([np.arange(a, b) for a, b in zip(first[k], stop[k])]))
        if selector == "top_row":
            rows = [top]
        elif selector == "bottom_row":
            rows = [bottom]
        elif isinstance(selector, dict) and set(selector) == {"rows"}:
            rows = [int(r) if int(r) >= 0 else top + 1 + int(r) for r in selector["rows"]]
        else:
            raise ModelError(f"unknown selector {selector!r} (top_row, bottom_row, left_column, right_column, all, "
                             f"{{rows: [...]}}, "
                             f"{{points: [...]}})")
        k = np.isin(self.stitch_row, rows)
        if not k.any():
            raise ModelError(f"selector {selector!r}: no stitch in rows {rows}")
        return np.unique(np.concatenate([np.arange(a, b) for a, b in zip(first[k], stop[k])]))


# -- rest-state bindings check (issue 13): sparse rows of the Bindings message, vectorized -------------------------
def _check_rows(b: dict, offsets: str, index: str, per_entry: tuple, per_row: tuple, n_points: int) -> None:
    off = np.asarray(b.get(offsets, ()), dtype=np.int64)
    idx = np.asarray(b.get(index, ()), dtype=np.int64)
    if off.size == 0 and idx.size == 0:
        return  # none (the scene decides whether the effect needs them)
    if off.size < 1 or off[0] != 0 or off[-1] != idx.size or np.any(np.diff(off) < 0):
        raise ModelError(f"rest state: bindings.{offsets} must start at 0, not decrease and end at "
                         f"len(bindings.{index}) = {idx.size} (got {off[:4].tolist()}...{off[-2:].tolist()})")
    bad = np.flatnonzero((idx < 0) | (idx >= n_points))
    if bad.size:
        raise ModelError(f"rest state: bindings.{index}[{bad[0]}] = {idx[bad[0]]} is not a control point "
                         f"(0..{n_points - 1})")
    for key, n, what in [(k, idx.size, index) for k in per_entry] + [(k, off.size - 1, "rows") for k in per_row]:
        a = np.asarray(b.get(key, ()), dtype=float)
        if a.size != n:
            raise ModelError(f"rest state: bindings.{key} has {a.size} values, expected {n} (one per {what})")
        if not np.isfinite(a).all():
            raise ModelError(f"rest state: bindings.{key}[{int(np.flatnonzero(~np.isfinite(a))[0])}] is not finite")


def _check_bindings(b: dict, n_points: int) -> None:
    _check_rows(b, "row_offsets", "point_index", ("weight",), (), n_points)
    _check_rows(b, "spring_offsets", "spring_point_index", ("spring_weight",),
                ("spring_rest_length", "spring_stiffness"), n_points)
# -- end rest-state bindings check ------------------------------------------------------------------------------


def build_model(rest: RestInput, scene: Scene) -> tuple[Model, dict]:
    """Model of exactly the scene's effects on this rest state; errors name the scene key."""
    yarns = [Yarn(rest.points[a:b], tension=float(t), radius=float(r), linear_density=float(ld))
             for a, b, t, r, ld in zip(rest.point_offsets[:-1], rest.point_offsets[1:], rest.tension,
                                       rest.radius, rest.linear_density)]
    try:
        material = Material.from_dict(scene.material)
    except KnitSimError as exc:
        raise SceneError(str(exc), source=scene.source, key="material") from None
    specs = []
    for i, e in enumerate(scene.effects):
        params = dict(e.params)
        if e.name in _FROM_BINDINGS:
            arrays = {k: rest.bindings.get(k) for k in _FROM_BINDINGS[e.name]}
            if e.name == "bindings" and params.get("sliding"):
                arrays.update({k: rest.bindings.get(k) for k in SLIDING_FIELDS})
            missing = [k for k, v in arrays.items() if v is None or len(v) == 0]
            if e.name == "bindings" and missing:
                raise SceneError(f"the rest state has no binding constraints ({', '.join(missing)} empty)",
                                 source=scene.source, key=f"effects[{i}].bindings")
            if e.name == "orientation_springs" and missing:
                raise SceneError("the rest state has no orientation springs", source=scene.source,
                                 key=f"effects[{i}].orientation_springs")
            params.update(arrays)
        if e.name in _SELECTS:
            select = params.pop("select", None)
            if select is not None:
                params["points"] = rest.select(select)
        specs.append({"name": e.name, **params})
    name, dt, options = integrator_settings(scene.integrator, scene.source)
    try:
        model = Model(yarns, material, specs, integrator=name, options=options)
    except KnitSimError as exc:
        raise SceneError(str(exc), source=scene.source, key="effects") from None
    return model, {"dt": dt}
