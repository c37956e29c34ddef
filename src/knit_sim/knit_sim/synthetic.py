"""Synthetic jersey-like swatch (rest yarns + binding rows in the Bindings.msg layout) for tests and benches
that need a small, fast, knit_geometry-free model (real jersey: knit_geometry.build_rest_state, then
knit_sim.interop). Not a knitting model: rows are 3D wavy
yarns (8 segments per stitch, 8N+3 control points per row, like the paper) stacked downwards in the x-z
plane, alternate rows in opposite phase so that the troughs of row r dip below the crests of row r+1 (and pass
them in depth, y); each stitch ties 2 control points of row r at such an overlap to an affine combination of 5
nearby control points of row r+1 (translation and rotation invariant, exact at rest)."""
from __future__ import annotations

import numpy as np

from .material import Yarn


def jersey_like(rows: int = 20, stitches: int = 20, stitch_width: float = 4e-3, row_height: float = 3e-3,
                amp_z: float = 1.8e-3, amp_y: float = 0.6e-3, radius: float = 2.5e-4,
                linear_density: float = 3e-5, tension: float = 0.5, springs: bool = True,
                spring_stiffness: float = 5.0):
    """Returns (yarns, bindings) with bindings a dict of numpy arrays named as in Bindings.msg
    (row_offsets, point_index, weight, spring_*) plus 'bound_pairs' (k, 2): control point on row r and the
    nearest control point on row r+1 for every binding (for interpenetration checks)."""
    n = 8 * stitches + 3
    i = np.arange(n)
    dx = stitch_width / 8.0
    yarns = []
    for r in range(rows):
        ph = 2 * np.pi * i / 8.0
        pts = np.stack([(i - 1) * dx, amp_y * np.cos(ph + np.pi * r),
                        -r * row_height + amp_z * np.sin(ph + np.pi * r)], 1)
        yarns.append(Yarn(pts, tension, radius, linear_density))
    offs = np.arange(rows + 1) * n
    rest = np.vstack([y.points for y in yarns])
    row_offsets, point_index, weight, pairs = [0], [], [], []
    for r in range(rows - 1):
        c = 6 if r % 2 == 0 else 2       # trough of row r = crest of row r+1
        local = (8 * np.arange(stitches)[:, None] + np.array([c - 1, c + 1])).ravel()
        for li in local:
            a = offs[r] + li
            sup = offs[r + 1] + li + np.arange(-2, 3)
            P = rest[sup]
            A = np.vstack([P.T, np.ones(5)])
            w = np.linalg.lstsq(A, np.append(rest[a], 1.0), rcond=None)[0]
            point_index += [a, *sup]
            weight += [1.0, *(-w)]
            row_offsets.append(len(point_index))
            pairs.append((a, offs[r + 1] + li))
    pairs = np.array(pairs, dtype=np.int64)
    b = {"row_offsets": np.array(row_offsets, dtype=np.int64), "point_index": np.array(point_index, np.int64),
         "weight": np.array(weight), "bound_pairs": pairs}
    if springs:
        k = len(pairs)
        b["spring_offsets"] = 2 * np.arange(k + 1)
        b["spring_point_index"] = pairs.ravel()
        b["spring_weight"] = np.tile([1.0, -1.0], k)
        b["spring_rest_length"] = np.linalg.norm(rest[pairs[:, 0]] - rest[pairs[:, 1]], axis=1)
        b["spring_stiffness"] = np.full(k, float(spring_stiffness))
    return yarns, b


def binding_spec(bindings: dict) -> dict:
    return {"name": "bindings", **{k: bindings[k] for k in ("row_offsets", "point_index", "weight")}}


def spring_spec(bindings: dict) -> dict:
    return {"name": "orientation_springs", **{k: v for k, v in bindings.items() if k.startswith("spring_")}}


def hanging_swatch(rows: int = 20, stitches: int = 20, material=None, integrator: str = "implicit_euler",
                   damping_time: float = 1e-3, air_drag_rate: float = 5.0, springs: bool = True, options=None):
    """Model of the jersey-like swatch hanging from its top row (all control points of yarn 0 pinned) under
    gravity + stretching + bending + bindings (+ orientation springs, internal damping, air drag).
    Returns (model, bindings)."""
    from .material import Material
    from .model import Model
    yarns, b = jersey_like(rows, stitches, springs=springs)
    material = material or Material(EA=20.0, EI=5e-8)     # soft effective yarn: the sag is visible
    effects = ["gravity", "stretching", "bending", binding_spec(b),
               {"name": "pins", "points": list(range(yarns[0].points.shape[0]))}]
    if springs:
        effects.append(spring_spec(b))
    if damping_time:
        effects.append({"name": "damping", "relaxation_time": damping_time})
    if air_drag_rate:
        effects.append({"name": "air_drag", "rate": air_drag_rate})
    return Model(yarns, material, effects, integrator, options), b
