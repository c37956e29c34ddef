"""Scene runner: rest state (message fields) + scene -> Model; a paced, pausable, rebuildable simulation.

Pure (no ROS): the sim node is a thin adapter around SimRunner. Everything physical is in Model/Simulator;
this module only resolves what a scene names (point selectors, effect parameters taken from the rest state),
carries state across rebuilds and collects diagnostics.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .errors import KnitSimError, ModelError, SimulationError
from .integrators import Simulator
from .interop import BINDING_FIELDS, SLIDING_FIELDS, SPRING_FIELDS
from .sliding import constraint_multipliers
from .material import Material, Yarn
from .model import INTEGRATORS, IntegratorOptions, Model, State
from .newton import SolverData
from .scene import Scene, SceneError, load_scene

# Effects whose arrays come from the rest state's Bindings (the scene only tunes them).
_FROM_BINDINGS = {"bindings": BINDING_FIELDS, "orientation_springs": SPRING_FIELDS}
# Effects that act on control points chosen with `select` (or explicit `points`).
_SELECTS = {"pins", "prescribed_motion", "load"}
_INTEGRATOR_KEYS = {"name", "dt"} | set(IntegratorOptions.__dataclass_fields__)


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
            if e.name == "orientation_springs":
                if missing:
                    raise SceneError("the rest state has no orientation springs", source=scene.source,
                                     key=f"effects[{i}].orientation_springs")
                scale = float(params.pop("stiffness_scale", 1.0))
                arrays["spring_stiffness"] = np.asarray(arrays["spring_stiffness"], float) * scale
            params.update(arrays)
        if e.name in _SELECTS:
            select = params.pop("select", None)
            if select is not None:
                params["points"] = rest.select(select)
        specs.append({"name": e.name, **params})
    integ = dict(scene.integrator)
    unknown = set(integ) - _INTEGRATOR_KEYS
    if unknown:
        raise SceneError(f"unknown key(s) {sorted(unknown)} (allowed: {sorted(_INTEGRATOR_KEYS)})",
                         source=scene.source, key="integrator")
    name = integ.pop("name", "implicit_euler")
    dt = float(integ.pop("dt", 1e-2))
    if not (np.isfinite(dt) and dt > 0):
        raise SceneError(f"dt must be > 0 s, got {dt!r}", source=scene.source, key="integrator.dt")
    if name not in INTEGRATORS:
        raise SceneError(f"unknown integrator {name!r} ({', '.join(INTEGRATORS)})", source=scene.source,
                         key="integrator.name")
    try:
        model = Model(yarns, material, specs, integrator=name, options=IntegratorOptions(**integ))
    except KnitSimError as exc:
        raise SceneError(str(exc), source=scene.source, key="effects") from None
    return model, {"dt": dt}


def _corresponding_points(new: np.ndarray, old: np.ndarray, tol: float = 1e-9):
    """Indices (new, old) of control points with the same rest position (to tol m), vectorized."""
    keys = np.round(np.vstack([old, new]) / tol).astype(np.int64)
    _, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.ravel()
    owner = np.full(inv.max() + 1, -1, np.int64)
    owner[inv[:len(old)][::-1]] = np.arange(len(old))[::-1]  # first old point of each position
    match = owner[inv[len(old):]]
    hit = np.flatnonzero(match >= 0)
    return hit, match[hit]


def _admissible(model: Model, q: np.ndarray, free: np.ndarray, t: float) -> np.ndarray:
    """Smallest change of the free control points that satisfies G q = c(t); all points if that is not enough."""
    from scipy.sparse.linalg import lsqr
    from .integrators import project

    if not model.n_constraints:
        return q
    c = model.constraint_target(t)
    r = c - model.G @ q
    Gf = model.G[:, np.flatnonzero(free)]
    q = q.copy()
    for axis in range(3):
        q[free, axis] += lsqr(Gf, r[:, axis], atol=1e-14, btol=1e-14, iter_lim=10 * Gf.shape[1])[0]
    if model.constraint_residual(q, t) > 1e-10:
        q = project(model, q, c)
    return q


class SimRunner:
    """Holds the current model and simulator; never replaces a good state with a failed one."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.real_time_factor = scene.real_time_factor
        self.model: Model | None = None
        self.sim: Simulator | None = None
        self.rest: RestInput | None = None
        self.paused = False
        self.failed: str = ""
        self._debt = 0.0          # sim time owed by advance_paced (s)
        self.lag = 0.0            # sim time dropped because the sim could not keep up (s)
        self._gg: dict = {}       # G G^T factor of the current model (reaction forces)
        self._window = {"sim": 0.0, "wall": 0.0, "steps": 0, "timers": {}}

    # -- model lifecycle ---------------------------------------------------------------------------------------
    def load_rest(self, fields: dict) -> int:
        """Build a model for a new rest state; returns how many control points kept their state (those whose rest
        position is unchanged: an edit keeps the unchanged part of the fabric moving). On error the previous model
        and state stay (the exception propagates)."""
        rest = RestInput.from_fields(fields)
        model, meta = build_model(rest, self.scene)
        state = model.initial_state()
        carried = 0
        if self.sim is not None:
            new_idx, old_idx = _corresponding_points(rest.points, self.rest.points)
            carried = int(new_idx.size)
            if carried:
                q, v = state.q.copy(), state.v.copy()
                q[new_idx] = self.sim.state.q[old_idx]
                v[new_idx] = self.sim.state.v[old_idx]
                free = np.ones(model.n_points, bool)
                free[new_idx] = False
                fresh = np.flatnonzero(free)
                if fresh.size:
                    # Fresh points move with their nearest kept neighbour (in the rest state), so new rows start
                    # unstrained against the sagged fabric; the constraint correction below is then small.
                    from scipy.spatial import cKDTree
                    _, nn = cKDTree(rest.points[new_idx]).query(rest.points[fresh])
                    q[fresh] = rest.points[fresh] + (q[new_idx] - rest.points[new_idx])[nn]
                    v[fresh] = v[new_idx][nn]
                # Kept points meet fresh ones at rest: make the state admissible by moving only the fresh ones.
                q = _admissible(model, q, free, self.sim.state.t)
                state = State(q, v, self.sim.state.t, **self._carried_history(rest, new_idx, old_idx, q, fresh,
                                                                               nn if fresh.size else None))
            else:
                state = State(state.q, state.v, self.sim.state.t)
        self.model, self.rest = model, rest
        self.sim = Simulator(model, state, dt=meta["dt"])
        self.failed, self._debt = "", 0.0
        self._reset_window()
        return carried

    def _carried_history(self, rest, new_idx, old_idx, q, fresh, nn) -> dict:
        """Multistep history (BDF2's previous step) for the new model, carried like the positions: an
        extrapolated start from a loaded state would use the unconstrained acceleration and fail."""
        old = self.sim.state
        if old.prev_q is None or old.prev_dt is None:
            return {}
        prev_q, prev_v = q.copy(), np.zeros_like(q)
        prev_q[new_idx], prev_v[new_idx] = old.prev_q[old_idx], old.prev_v[old_idx]
        if fresh.size:  # fresh points: the step their nearest kept neighbour made
            step = (q[new_idx] - prev_q[new_idx])[nn]
            prev_q[fresh], prev_v[fresh] = q[fresh] - step, prev_v[new_idx][nn]
        return {"prev_q": prev_q, "prev_v": prev_v, "prev_dt": old.prev_dt}

    def reset(self):
        if self.model is not None:
            self.sim = Simulator(self.model, self.model.initial_state(), dt=self.sim.dt)
            self.failed, self._debt = "", 0.0
            self._reset_window()

    @property
    def ready(self) -> bool:
        return self.sim is not None

    @property
    def done(self) -> bool:
        return self.ready and self.scene.duration > 0 and self.sim.state.t >= self.scene.duration - 1e-12

    # -- stepping ------------------------------------------------------------------------------------------------
    def advance(self, sim_seconds: float, budget: float | None = None) -> State:
        """Advance by sim_seconds (clipped at the scene's duration), or until `budget` wall seconds are spent.
        SimulationError leaves the last good state in place and marks the runner failed (paused) until reset or a
        new rest state."""
        if not self.ready or self.failed:
            return self.sim.state if self.ready else None
        if self.scene.duration > 0:
            sim_seconds = min(sim_seconds, self.scene.duration - self.sim.state.t)
        if sim_seconds <= 0:
            return self.sim.state
        t0, steps0, ts0 = time.perf_counter(), self.sim.steps, self.sim.state.t
        try:
            self.sim.advance(sim_seconds, budget=budget)
        except SimulationError as exc:
            self.sim.state = exc.state if exc.state is not None else self.sim.state
            self.failed = str(exc)
            raise
        finally:
            self.model = self.sim.model       # sliding bindings re-bind the model as they slip
            w = self._window
            w["wall"] += time.perf_counter() - t0
            w["steps"] += self.sim.steps - steps0
            w["sim"] += self.sim.state.t - ts0
        return self.sim.state

    def advance_paced(self, sim_seconds: float, budget: float | None = None) -> State:
        """Advance by whole nominal steps only, carrying the remainder to the next call (a constant step keeps the
        factorized Jacobian valid), and by at most `budget` wall seconds: bounded work per call. A sim that cannot
        keep up owes at most one second of simulated time; the rest is dropped and counted in `lag` (s)."""
        if not self.ready or self.failed:
            return self.sim.state if self.ready else None
        self._debt += sim_seconds
        n = int(self._debt / self.sim.dt + 1e-9)
        if n:
            t0 = self.sim.state.t
            self.advance(n * self.sim.dt, budget)
            self._debt -= self.sim.state.t - t0
            cap = max(1.0 * max(self.real_time_factor, 0.0), self.sim.dt)
            if self._debt > cap:
                self.lag += self._debt - cap
                self._debt = cap
        return self.sim.state

    def step_n(self, n: int) -> State:
        for _ in range(int(n)):
            self.advance(self.sim.dt)
        return self.sim.state

    # -- diagnostics ---------------------------------------------------------------------------------------------
    def _reset_window(self):
        self._window = {"sim": 0.0, "wall": 0.0, "steps": 0,
                        "timers": dict(self.sim.timers) if self.sim else {}}

    def diagnostics(self) -> dict:
        """Fields of SimDiagnostics over the window since the last call (then the window restarts)."""
        m, s, w = self.model, self.sim, self._window
        names = [e.name for e in m.effects + m.constraints]
        phases = list(SolverData.PHASES)
        steps = max(w["steps"], 1)
        timers = {n: (s.timers.get(n, 0.0) - w["timers"].get(n, 0.0)) / steps for n in names + phases}
        pot = m.potential_energies(s.state.q, s.state.t, s.state.aux)
        out = {
            "sim_time": s.state.t, "dt": s.h, "integrator": m.integrator, "steps": s.steps,
            "rejected_steps": s.rejections, "constraint_residual": m.constraint_residual(s.state.q, s.state.t),
            "kinetic_energy": m.kinetic_energy(s.state.v),
            "effect_names": names + phases,
            "effect_energy": [pot.get(n, 0.0) for n in names] + [0.0] * len(phases),
            "effect_time": [timers[n] for n in names + phases],
            "step_wall_time": w["wall"] / steps,
            "real_time_factor": w["sim"] / w["wall"] if w["wall"] > 0 else 0.0,
            "paused": bool(self.paused or self.failed or self.done),
        }
        if self.scene.reaction_forces:
            forces = self.reaction_forces()
            out["reaction_names"] = list(forces)
            out["reaction_force"] = np.array(list(forces.values())).ravel()
            out["prescribed_displacement"] = np.array(
                [c.s(s.state.t) * c.vel for c in m.constraints if c.name == "prescribed_motion"]).ravel()
        self._reset_window()
        return out

    def reaction_forces(self) -> dict:
        """Total force (N, (3,)) that each pins / prescribed_motion effect applies to the fabric, quasi-static:
        the constraint forces G^T lambda balance the generalized forces Q, lambda from (G G^T) lambda = -G Q
        (G G^T factorized once per model)."""
        m, s = self.model, self.sim.state
        wanted = [c for c in m.constraints if c.name in ("pins", "prescribed_motion")]
        if not wanted:
            return {}
        lam = constraint_multipliers(m, s.q, s.v, s.t, m.aux_of(s), self._gg)
        out, row = {}, 0
        for c in m.constraints:
            n = c.G.shape[0]
            if c in wanted:
                out[c.name] = lam[row:row + n].sum(axis=0)
            row += n
        return out

    def yarn_fields(self) -> dict:
        """YarnArray fields of the current state."""
        r, s = self.rest, self.sim.state
        return {"point_offsets": r.point_offsets, "points": s.q, "velocities": s.v, "tension": r.tension,
                "radius": r.radius, "linear_density": r.linear_density}


# -- live operation: what the sim node does between its messages, pure ------------------------------------------
@dataclass(frozen=True)
class Verdict:
    """A status to report: level 'ok', 'warn' or 'error', a code, a text and where it applies."""
    level: str
    code: str
    text: str
    source: str = ""
    generation: int = 0


class LiveSim:
    """A SimRunner under live control: a scene swap rebuilds on the last good rest state (a bad scene is refused
    and the current one stays), each output period does bounded, paced work, and every outcome is a Verdict."""

    def __init__(self, real_time_factor: float = -1.0):
        self.rtf_override = float(real_time_factor)   # >= 0 replaces each scene's real_time_factor
        self.runner = SimRunner(load_scene(None))     # the embedded default until set_scene takes a good one
        if self.rtf_override >= 0:
            self.runner.real_time_factor = self.rtf_override
        self.fields: dict | None = None               # message fields of the last good rest state
        self._warned = 0.0                            # monotonic time of the last "struggling" warning
        self._warned_at = 0                           # rejected steps counted at that warning

    @property
    def scene(self) -> Scene:
        return self.runner.scene

    @property
    def period(self) -> float:
        """Output period (s) of the current scene."""
        return 1.0 / self.scene.output_rate

    @property
    def generation(self) -> int:
        return self.runner.rest.generation if self.runner.rest is not None else 0

    def set_scene(self, ref: str) -> Verdict | None:
        """Load a scene (file, built-in name, "" = default) and rebuild on the current rest state; None when
        done, else the refusal (the current scene and state stay)."""
        try:
            runner = SimRunner(load_scene(ref or None))
            if self.fields is not None:
                runner.load_rest(self.fields)
        except (SceneError, KnitSimError, ValueError) as exc:
            return Verdict("error", getattr(exc, "code", "bad_scene"), f"scene {ref!r} refused: {exc}",
                           source=getattr(exc, "source", ref) or ref)
        if self.rtf_override >= 0:
            runner.real_time_factor = self.rtf_override
        self.runner = runner
        return None

    def refused(self, what: str, exc: Exception, source: str) -> Verdict:
        return Verdict("error", getattr(exc, "code", "bad_rest_state"), f"{what} refused: {exc}", source=source,
                       generation=self.generation)

    def load_rest(self, fields: dict, source: str = "") -> Verdict:
        """Build the model of a rest state (message fields); on error the previous model and state stay."""
        t0 = time.perf_counter()
        generation = int(fields.get("generation", 0))
        try:
            carried = self.runner.load_rest(fields)
        except (KnitSimError, SceneError, ValueError) as exc:
            return self.refused(f"rest state {generation}", exc, source)
        self.fields, self._warned_at = fields, 0
        m = self.runner.model
        return Verdict("ok", "ok", f"model for rest state {generation}: {m.n_points} control points, "
                       f"{m.n_constraints} constraint rows, {m.integrator}, built in "
                       f"{time.perf_counter() - t0:.3f} s; {carried} control point(s) kept their state",
                       generation=generation)

    def tick(self, now: float | None = None) -> list[Verdict] | None:
        """About one output period of stepping (paced by the real-time factor, or as fast as possible), bounded
        by one period of wall time; None when there was nothing to do (no model, paused, failed or done), else
        the verdicts (possibly none) after which the new state is published."""
        r, period = self.runner, self.period
        if not r.ready or r.paused or r.failed or r.done:
            return None
        out = []
        try:
            if r.real_time_factor > 0:
                r.advance_paced(r.real_time_factor * period, budget=period)
            else:
                r.advance(1e9, budget=period)
        except KnitSimError as exc:
            out.append(Verdict("error", "integrator_failed", f"{exc}; last good state kept, paused until reset or "
                               f"a new rest state", generation=self.generation))
        now = time.monotonic() if now is None else now
        if r.sim.rejections > self._warned_at and now - self._warned > 1.0:   # within a second, not every tick
            self._warned, self._warned_at = now, r.sim.rejections
            out.append(Verdict("warn", "struggling", f"step rejected ({r.sim.rejections} so far), dt now "
                               f"{r.sim.h:.3g} s: {r.sim.last_rejection}", generation=self.generation))
        if r.done:
            out.append(Verdict("ok", "ok", f"scene duration {self.scene.duration:g} s reached",
                               generation=self.generation))
        return out

    def reset(self) -> tuple[bool, str]:
        self.runner.reset()
        return (True, "reset to the rest state") if self.runner.ready else (False, "no model yet")

    def pause(self, paused: bool) -> tuple[bool, str]:
        self.runner.paused = bool(paused)
        return True, "paused" if paused else "running"

    def step(self, n: int) -> tuple[bool, str]:
        if not self.runner.ready:
            return False, "no model yet"
        try:
            self.runner.step_n(n)
        except KnitSimError as exc:
            return False, str(exc)
        return True, f"{n} step(s)"

    def set_pacing(self, real_time_factor: float) -> tuple[bool, str]:
        if not real_time_factor >= 0:  # also refuses NaN
            return False, f"real_time_factor must be >= 0, got {real_time_factor}"
        self.runner.real_time_factor = float(real_time_factor)
        return True, f"real_time_factor {real_time_factor:g}"

    def describe(self) -> str:
        s = self.scene
        return (f"scene {s.name}: effects {[e.name for e in s.effects]}, output {s.output_rate:g} Hz, "
                + ("waiting for a rest state" if self.fields is None else f"rest state {self.generation}"))
