"""Relaxation to equilibrium: the as-knitted rest state -> the fabric's relaxed shape (pure, no ROS).

A yarn whose natural shape is not its knitted shape (`bending: {set: s}` with s < 1: it keeps only part of the
curvature it was knitted with) is stressed in the rest state; its loops, held by the bindings, find a new shape.
`relax` finds it quasi-statically: implicit Euler steps of the fabric alone (the surroundings, gravity, loads and
air drag, left out) from zero velocity at frozen time, each a proximal-point minimization of the potential
E(x) + |x - q|^2_M / (2 h^2); h doubles after every accepted step (towards a plain Newton solve of the statics) and
halves after a rejected one, which also caps it from then on. It stops when the largest constrained residual force on a control point, |F - G^T lam|
with lam the least-squares multipliers, is below `force_tol` (N), or after `max_steps` steps (then `converged` is
False and the report says how far it got). Pins, clamps and bindings hold throughout; sliding contacts stay where
the rest state put them.

`fabric_shape` reports what a knitter measures on the result: courses and wales per cm, and the loops' width and
height (medians over the stitches)."""
from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import asdict, dataclass, field
from typing import Optional

import numpy as np

from .errors import ModelError
from .integrators import step
from .model import RTOL_MAX, Model, State
from .newton import SolverData
from .sliding import multipliers_for

POSITION_TOL = 1e-9                              # m, Newton's absolute floor within a relaxation step
POLISH_STEPS = 3                                 # static steps at the model's own floor once force_tol is met
SURROUNDINGS = ("gravity", "load", "air_drag")   # effects of the world on the fabric, not of the fabric itself


@dataclass
class RelaxReport:
    converged: bool
    residual: float            # N, largest constrained residual force on a control point at the end
    force_tol: float           # N
    initial_residual: float    # N, the same at the start (the rest state)
    steps: int
    rejections: int
    h_last: float              # s, the last proximal step
    wall: float                # s
    moved: float               # m, RMS displacement from the start
    reason: str = ""
    shape: dict = field(default_factory=dict)      # fabric_shape of the result (with 'as_knitted' when known)

    def as_dict(self) -> dict:
        return asdict(self)


def fabric_model(model: Model) -> Model:
    """The model without its surroundings (SURROUNDINGS), integrated by implicit Euler: a shallow copy sharing
    discretization, mass matrix, effects and constraints."""
    m = copy.copy(model)
    # statics from a stressed start: every Hessian that has an exact form takes it (Newton's fallback 2 projects it
    # where it gives no step). Measured on a tight 6x6 jersey (set 0.7): projected stretching and orientation
    # springs stalled Newton at ~8 um increments, 19 steps and 6 rejected in 17 s; exact, 8 steps and 2 rejected.
    m.effects = [_exact(e) for e in model.effects if e.name not in SURROUNDINGS]
    m.exact_hessian = any(getattr(e, "exact", False) for e in m.effects)
    m.stateful = [e for e in m.effects if getattr(e, "stateful", False)]
    m.integrator = "implicit_euler"
    # each proximal step only has to descend (the end is judged by the residual force), so the loosest relative
    # tolerance and a floor of 1 nm (near the end a step moves little, and a purely relative test asked for more
    # than linear convergence gives: steps of the 20x20 swatch failed after 40 iterations)
    m.options = dataclasses.replace(model.options, rtol=RTOL_MAX, atol=max(model.options.atol, POSITION_TOL),
                                    max_newton=max(model.options.max_newton, 20))
    return m


def _exact(effect):
    """The effect with its exact Hessian (a shallow copy; the scene's model keeps its own choice)."""
    if getattr(effect, "exact", True):
        return effect
    e = copy.copy(effect)
    e.exact = True
    return e


def _residual(model: Model, q: np.ndarray, aux, cache: dict) -> float:
    """The largest |F + G^T lambda| over the control points (N): the force the constraints cannot hold, lambda by
    least squares (knit_sim.sliding.multipliers_for)."""
    F = model.force(q, np.zeros_like(q), 0.0, aux)
    if model.n_constraints:
        F = F + model.G.T @ multipliers_for(model, F, cache)
    return float(np.sqrt(np.sum(F * F, axis=1)).max()) if F.size else 0.0


def relax(model: Model, state: Optional[State] = None, *, force_tol: float = 1e-6, max_steps: int = 200,
          dt: float = 0.05, h_max: float = 100.0, budget: Optional[float] = None,
          progress=None) -> tuple[State, RelaxReport]:
    """(relaxed state at rest, report). state: where to start (default the rest state); dt: the first proximal
    step (s); budget: wall seconds (None = no limit); progress(steps, residual N, h s, why) is called after every
    attempt (h < 0 and why = the reason for a rejected one). Never returns a non-finite state: a step that fails
    is retried smaller, and after 12 failures in a row relaxation stops where it is (converged False)."""
    for k, v in (("force_tol", force_tol), ("dt", dt), ("h_max", h_max)):
        if not (np.isfinite(v) and v > 0):
            raise ModelError(f"relax: {k} must be finite and > 0, got {v!r}")
    if int(max_steps) < 0:
        raise ModelError(f"relax: max_steps must be >= 0, got {max_steps!r}")
    t0 = time.perf_counter()
    m = fabric_model(model)
    data = SolverData(m)
    state = state or model.initial_state()
    q0 = state.q
    aux = m.aux_of(state)
    cur = State(state.q.copy(), np.zeros_like(state.q), 0.0, aux=aux)
    cache: dict = {}

    def resid(q, aux_):
        return _residual(m, q, aux_, cache)

    r0 = r = resid(cur.q, aux)
    h, steps, rejections, streak, reason = float(dt), 0, 0, 0, ""
    while r > force_tol:
        if steps >= max_steps:
            reason = f"not converged in {steps} steps"
            break
        if budget is not None and time.perf_counter() - t0 > budget:
            reason = f"over its {budget:g} s budget after {steps} steps"
            break
        new, info = step(m, cur, h, data, check_energy=False)
        if not info.ok:
            if progress is not None:
                progress(steps, r, -h, info.reason)
            rejections += 1
            streak += 1
            if streak >= 12:
                reason = f"a step failed 12 times in a row (last: {info.reason}, h={h:.3g} s)"
                break
            h *= 0.5
            h_max = min(h_max, h)           # a failed step is expensive (a full Newton budget): do not try it again
            continue
        streak = 0
        steps += 1
        cur = State(new.q, np.zeros_like(new.q), 0.0, aux=new.aux)   # at rest again, time frozen
        r = resid(cur.q, cur.aux)
        if progress is not None:
            progress(steps, r, h, "")
        h = min(2.0 * h, h_max)
    if r <= force_tol:
        # polish: a few static steps with the model's own Newton floor, so the state is an equilibrium to the
        # engine's round-off too (with only the 1 nm floor the scene's first steps from it could not converge:
        # Newton contracts slowly at rest there and its increments hovered just above the 1e-12 m floor)
        mp = copy.copy(m)
        mp.options = dataclasses.replace(m.options, atol=model.options.atol)
        pdata = SolverData(mp)
        for _ in range(POLISH_STEPS):
            new, info = step(mp, cur, h, pdata, check_energy=False)
            if not info.ok:
                break
            rn = resid(new.q, new.aux)
            if rn > r:
                break
            cur, r = State(new.q, np.zeros_like(new.q), 0.0, aux=new.aux), rn
            steps += 1
    moved = float(np.sqrt(np.mean(np.sum((cur.q - q0) ** 2, axis=1))))
    report = RelaxReport(converged=r <= force_tol, residual=r, force_tol=float(force_tol), initial_residual=r0,
                         steps=steps, rejections=rejections, h_last=h, wall=time.perf_counter() - t0, moved=moved,
                         reason=reason)
    return State(cur.q, np.zeros_like(cur.q), state.t, aux=cur.aux), report


def fabric_shape(rest, q: np.ndarray) -> dict:
    """Courses and wales per cm and the loops' median width and height (m) of positions q on a rest state's
    stitches (knit_sim.rest_input.RestInput): a stitch's centre is the mean of its control points; the wale
    spacing is the median distance between neighbouring stitches of a row (same yarn, consecutive), the course
    spacing the median distance between the centres of consecutive rows; width and height are a stitch's extent
    along and across its row. Empty when the rest state has fewer than two rows or two stitches in a row."""
    if rest.stitch_row.size < 2:
        return {}
    base = rest.point_offsets[rest.stitch_yarn]
    first, stop = base + rest.stitch_segment_begin, base + rest.stitch_segment_end + 3
    csum = np.concatenate([np.zeros((1, 3)), np.cumsum(q, axis=0)])
    centre = (csum[stop] - csum[first]) / np.maximum(stop - first, 1)[:, None]
    rows = rest.stitch_row
    order = np.lexsort((np.arange(rows.size), rows))
    same = (rows[order][1:] == rows[order][:-1]) & (rest.stitch_yarn[order][1:] == rest.stitch_yarn[order][:-1])
    gaps = np.linalg.norm(np.diff(centre[order], axis=0), axis=1)[same]   # (the stitches of a row are consecutive)
    urows, inv = np.unique(rows, return_inverse=True)
    if gaps.size == 0 or urows.size < 2:
        return {}
    rc = np.zeros((urows.size, 3))
    np.add.at(rc, inv, centre)
    rc /= np.bincount(inv, minlength=urows.size)[:, None]
    course = float(np.median(np.linalg.norm(np.diff(rc, axis=0), axis=1)))
    wale = float(np.median(gaps))
    # fabric directions: along the rows (the neighbour steps, turned one way: rows alternate direction) and across
    steps = np.diff(centre[order], axis=0)[same]
    along = np.sum(steps * np.sign(steps @ steps[0])[:, None], axis=0)
    across = rc[-1] - rc[0]
    along /= max(np.linalg.norm(along), 1e-300)
    across -= along * (across @ along)
    across /= max(np.linalg.norm(across), 1e-300)
    count = stop - first
    seg_of_point = np.repeat(np.arange(rows.size), count)
    pts = q[np.repeat(first, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)]
    width = np.zeros(rows.size)
    height = np.zeros(rows.size)
    for d, out in ((along, width), (across, height)):
        x = pts @ d
        hi = np.full(rows.size, -np.inf)
        lo = np.full(rows.size, np.inf)
        np.maximum.at(hi, seg_of_point, x)
        np.minimum.at(lo, seg_of_point, x)
        out[:] = hi - lo
    return {"courses_per_cm": 0.01 / course, "wales_per_cm": 0.01 / wale, "course_spacing": course,
            "wale_spacing": wale, "loop_width": float(np.median(width)), "loop_height": float(np.median(height)),
            "stitches": int(rows.size), "rows": int(urows.size)}
