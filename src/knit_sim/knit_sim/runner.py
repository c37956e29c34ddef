"""Scene runner: a paced, pausable, rebuildable simulation of a scene on rest states (knit_sim.rest_input builds
each Model).

Pure (no ROS): the sim node is a thin adapter around knit_sim.live.LiveSim, which drives a SimRunner. Everything
physical is in Model/Simulator; this module carries state across rebuilds and collects diagnostics.
"""
from __future__ import annotations

import threading
import time

import numpy as np

from knit_spline import same_rows

from .effects.constraints import admissible, reaction_forces
from .errors import SimulationError
from .integrators import Simulator, project
from .model import Model, State
from .newton import SolverData
from .rest_input import RestInput, build_model
from .scene import Scene


EDIT_HOLD = 0.5   # s: longest the runner waits for the rest state of an announced edit before stepping on


def _corresponding_points(new: np.ndarray, old: np.ndarray, tol: float = 1e-9):
    """Indices (new, old) of control points with the same rest position (to tol m), vectorized."""
    _, inv = same_rows(np.vstack([old, new]), tol)
    owner = np.full(inv.max() + 1, -1, np.int64)
    owner[inv[:len(old)][::-1]] = np.arange(len(old))[::-1]  # first old point of each position
    match = owner[inv[len(old):]]
    hit = np.flatnonzero(match >= 0)
    return hit, match[hit]


def _topology_generation(fields) -> int:
    try:
        return int(fields.get("topology_generation", 0) or 0)
    except (AttributeError, TypeError, ValueError):   # malformed fields: load_rest reports them
        return 0


class SimRunner:
    """Holds the current model and simulator; never replaces a good state with a failed one.

    Live use steps on one thread while another loads rest states, resets and reads outputs: `lock` (re-entrant,
    may be shared with the owner) guards every swap of the model and simulator and every read of them, but not the
    stepping itself. A new model or a reset supersedes a simulator that is still stepping: it is not waited for,
    and what it does afterwards (its state, its failure, its timing) is dropped."""

    def __init__(self, scene: Scene, lock=None):
        self.scene = scene
        self.lock = lock if lock is not None else threading.RLock()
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
        self.loading = 0          # load_rest calls between a rest state's arrival and its model's swap
        self.relax_report = None  # knit_sim.relax.RelaxReport of the last model that started relaxed
        self.held_until = 0.0     # time.monotonic() s: an announced edit holds the stepping of what it replaces
        self._held_for = 0        # the topology generation whose rest state ends the hold
        self._topology_seen = 0   # the newest topology generation a rest state has come for

    # -- model lifecycle ---------------------------------------------------------------------------------------
    def expect(self, topology_generation: int):
        """A topology newer than the current rest state's is out: its rest state follows within tens of ms.
        Until it arrives (or EDIT_HOLD s pass) the fabric it replaces takes no step, and a step in progress gives
        up at its next Newton iteration: that work would be dropped, and it would share the CPU (and here the
        interpreter) with the builds on the edit's way to the first yarn state (`knit bench latency`)."""
        with self.lock:
            g = int(topology_generation)
            if g > self._topology_seen:
                self._held_for = max(self._held_for, g)
                if not self.held:            # a newer topology during a hold does not extend it: at most EDIT_HOLD
                    self.held_until = time.monotonic() + EDIT_HOLD

    @property
    def held(self) -> bool:
        return time.monotonic() < self.held_until

    def release(self):
        """End a hold (a rest state was refused before it reached load_rest)."""
        with self.lock:
            self.held_until = 0.0

    def load_rest(self, fields: dict) -> int:
        """Build a model for a new rest state; returns how many control points kept their state (those whose rest
        position is unchanged: an edit keeps the unchanged part of the fabric moving). On error the previous model
        and state stay (the exception propagates)."""
        # From here on the old simulator takes no new step, a step in progress gives up at its next Newton
        # iteration (the build need not share the CPU with it), and nothing it makes is output: the new model
        # starts at the snapshot's time, so time never runs backwards on the wire. A refused rest state lets the
        # old simulator go on.
        with self.lock:
            self.loading += 1
        try:
            rest = RestInput.from_fields(fields)
            model, meta = build_model(rest, self.scene)
            with self.lock:
                old, old_rest = self.sim, self.rest
                now = old.state if old is not None else None
            return self._load(rest, model, meta, old, old_rest, now)
        finally:
            with self.lock:
                self.loading -= 1
                arrived = _topology_generation(fields)     # refused or not, it has come
                self._topology_seen = max(self._topology_seen, arrived)
                if arrived == 0 or arrived >= self._held_for:   # 0: a rest state that does not say (a tool's)
                    self.held_until = 0.0

    def _load(self, rest, model, meta, old, old_rest, now) -> int:
        state = model.initial_state()
        carried = 0
        if old is not None:
            new_idx, old_idx = _corresponding_points(rest.points, old_rest.points)
            carried = int(new_idx.size)
            if carried:
                q, v = state.q.copy(), state.v.copy()
                q[new_idx] = now.q[old_idx]
                v[new_idx] = now.v[old_idx]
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
                q = admissible(model, q, free, now.t, project)
                state = State(q, v, now.t, **self._carried_history(now, new_idx, old_idx, q, fresh,
                                                                     nn if fresh.size else None))
            else:
                state = State(state.q, state.v, now.t)
        relaxed = None
        if self.scene.relax and not carried:      # a new fabric starts from its relaxed shape; an edit keeps its own
            from .relax import fabric_shape, relax
            state, relaxed = relax(model, state, dt=meta["dt"], **self.scene.relax)
            relaxed.shape = {"as_knitted": fabric_shape(rest, rest.points), "relaxed": fabric_shape(rest, state.q)}
        sim = self._simulator(model, state, meta["dt"], ladder=not carried)
        with self.lock:
            self.model, self.rest, self.relax_report = model, rest, relaxed or self.relax_report
            self.sim = sim
            self.failed, self._debt = "", 0.0
            self._reset_window()
        return carried

    @staticmethod
    def _carried_history(old, new_idx, old_idx, q, fresh, nn) -> dict:
        """Multistep history (BDF2's previous step) for the new model, carried like the positions from the old
        state: an extrapolated start from a loaded state would use the unconstrained acceleration and fail."""
        if old.prev_q is None or old.prev_dt is None:
            return {}
        prev_q, prev_v = q.copy(), np.zeros_like(q)
        prev_q[new_idx], prev_v[new_idx] = old.prev_q[old_idx], old.prev_v[old_idx]
        if fresh.size:  # fresh points: the step their nearest kept neighbour made
            step = (q[new_idx] - prev_q[new_idx])[nn]
            prev_q[fresh], prev_v[fresh] = q[fresh] - step, prev_v[new_idx][nn]
        return {"prev_q": prev_q, "prev_v": prev_v, "prev_dt": old.prev_dt}

    def _simulator(self, model, state, dt, ladder=True) -> Simulator:
        # an edit goes on at dt: the start ladder's step sizes would each refactor the step matrix (0.3-0.4 s on a
        # 20x20), holding the edited fabric still for over a second
        sim = Simulator(model, state, dt=dt, ladder=ladder)
        sim.data.interrupt = lambda: self.loading > 0 or sim is not self.sim or self.held   # superseded or about to be
        return sim

    def reset(self):
        with self.lock:
            if self.model is not None:
                self.sim = self._simulator(self.model, self.model.initial_state(), self.sim.dt)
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
        with self.lock:
            sim = self.sim
        return self._advance(sim, sim_seconds, budget)

    def _advance(self, sim, sim_seconds, budget):
        with self.lock:
            if sim is None or sim is not self.sim or self.failed or self.loading or self.held:
                return self.sim.state if self.sim is not None else None
            if self.scene.duration > 0:
                sim_seconds = min(sim_seconds, self.scene.duration - sim.state.t)
            if sim_seconds <= 0:
                return sim.state
            t0, steps0, ts0 = time.perf_counter(), sim.steps, sim.state.t
        try:
            sim.advance(sim_seconds, budget=budget)          # not under the lock: a new model need not wait
        except Exception as exc:  # noqa: BLE001 - re-raised unless superseded
            with self.lock:
                if sim is not self.sim:                     # superseded meanwhile: its failure is moot
                    return self.sim.state
                if isinstance(exc, SimulationError) and exc.state is not None:
                    sim.state = exc.state
                self.failed = str(exc) if isinstance(exc, SimulationError) else f"{type(exc).__name__}: {exc}"
            raise
        finally:
            with self.lock:
                if sim is self.sim:
                    self.model = sim.model            # sliding bindings re-bind the model as they slip
                    w = self._window
                    w["wall"] += time.perf_counter() - t0
                    w["steps"] += sim.steps - steps0
                    w["sim"] += sim.state.t - ts0
        return sim.state

    def advance_paced(self, sim_seconds: float, budget: float | None = None) -> State:
        """Advance by whole nominal steps only, carrying the remainder to the next call (a constant step keeps the
        factorized Jacobian valid), and by at most `budget` wall seconds: bounded work per call. A sim that cannot
        keep up owes at most one second of simulated time; the rest is dropped and counted in `lag` (s)."""
        with self.lock:
            sim = self.sim
            if not self.ready or self.failed:
                return sim.state if sim is not None else None
            self._debt += sim_seconds
            n = int(self._debt / sim.dt + 1e-9)
            t0 = sim.state.t
        if n:
            self._advance(sim, n * sim.dt, budget)
            with self.lock:
                if sim is self.sim:
                    self._debt -= sim.state.t - t0
                    cap = max(1.0 * max(self.real_time_factor, 0.0), sim.dt)
                    if self._debt > cap:
                        self.lag += self._debt - cap
                        self._debt = cap
        return sim.state

    def step_n(self, n: int) -> State:
        self.release()   # steps asked for are taken now, edit or not
        for _ in range(int(n)):
            self.advance(self.sim.dt)
        return self.sim.state

    # -- diagnostics ---------------------------------------------------------------------------------------------
    def _reset_window(self):
        self._window = {"sim": 0.0, "wall": 0.0, "steps": 0,
                        "timers": dict(self.sim.timers) if self.sim else {}}

    def diagnostics(self, state: State | None = None, model: Model | None = None) -> dict:
        """Fields of SimDiagnostics over the window since the last call (then the window restarts), of `state`
        and `model` (default: the simulator's now). The caller holds `lock` where another thread may swap the model,
        and passes the state it publishes: the stepping thread replaces it unlocked (messages.outputs does)."""
        s, w = self.sim, self._window
        st = state if state is not None else s.state
        m = model if model is not None else s.model   # the binding set of its state (sliding re-binds as it steps)
        names = [e.name for e in m.effects + m.constraints]
        phases = list(SolverData.PHASES)
        steps = max(w["steps"], 1)
        timers = {n: (s.timers.get(n, 0.0) - w["timers"].get(n, 0.0)) / steps for n in names + phases}
        pot = s.potential_energies(st, m)
        out = {
            "sim_time": st.t, "dt": s.h, "integrator": m.integrator, "steps": s.steps,
            "rejected_steps": s.rejections, "constraint_residual": m.constraint_residual(st.q, st.t),
            "kinetic_energy": m.kinetic_energy(st.v),
            "effect_names": names + phases,
            "effect_energy": [pot.get(n, 0.0) for n in names] + [0.0] * len(phases),
            "effect_time": [timers[n] for n in names + phases],
            "step_wall_time": w["wall"] / steps,
            "real_time_factor": w["sim"] / w["wall"] if w["wall"] > 0 else 0.0,
            "paused": bool(self.paused or self.failed or self.done),
        }
        if self.scene.reaction_forces:
            forces = reaction_forces(m, st, self._gg)
            out["reaction_names"] = list(forces)
            out["reaction_force"] = np.array(list(forces.values())).ravel()
            out["prescribed_displacement"] = np.array(
                [c.s(st.t) * c.vel for c in m.constraints if c.name == "prescribed_motion"]).ravel()
        self._reset_window()
        return out

    def reaction_forces(self) -> dict:
        """Total force (N, (3,)) that each pins / prescribed_motion effect applies to the fabric (quasi-static)."""
        with self.lock:
            return reaction_forces(self.sim.model, self.sim.state, self._gg)

    def yarn_fields(self, state: State | None = None) -> dict:
        """YarnArray fields of `state` (default: the current state)."""
        with self.lock:
            r, s = self.rest, state if state is not None else self.sim.state
        return {"point_offsets": r.point_offsets, "points": s.q, "velocities": s.v, "tension": r.tension,
                "radius": r.radius, "linear_density": r.linear_density}
