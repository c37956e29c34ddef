"""Live operation: what the sim node does between its messages, pure -- a SimRunner under live control whose every
outcome is a Verdict."""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from .errors import KnitSimError
from .runner import SimRunner
from .scene import Scene, SceneError, load_scene


STEP_WAIT = 1.0   # s the step service waits for a tick in progress (a first factorization may take minutes)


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
    and the current one stays), each output period does bounded, paced work, and every outcome is a Verdict.

    Thread use (the sim node): tick() and step() may run on a stepping thread while load_rest(), set_scene(),
    reset(), pause() and messages.outputs(runner) run on another. A new rest state or scene does not wait for a
    step in progress (a first factorization takes 0.5 s on a 20x20 jersey, minutes on a fabric too big for this
    machine): it supersedes it, and that step's result is dropped."""

    def __init__(self, real_time_factor: float = -1.0):
        self.rtf_override = float(real_time_factor)   # >= 0 replaces each scene's real_time_factor
        self.lock = threading.RLock()                 # every runner's lock: swaps and reads of model and state
        self._stepping = threading.Lock()             # one stepper at a time (tick or the step service)
        self.runner = SimRunner(load_scene(None), self.lock)  # the embedded default until set_scene takes one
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
            runner = SimRunner(load_scene(ref or None), self.lock)
            if self.fields is not None:
                runner.load_rest(self.fields)
        except (SceneError, KnitSimError, ValueError) as exc:
            return Verdict("error", getattr(exc, "code", "bad_scene"), f"scene {ref!r} refused: {exc}",
                           source=getattr(exc, "source", ref) or ref)
        if self.rtf_override >= 0:
            runner.real_time_factor = self.rtf_override
        self.runner = runner
        return None

    def expect_rest(self, topology_generation: int):
        """A new topology is out (the sim node hears it beside the rest-state node): see SimRunner.expect."""
        self.runner.expect(topology_generation)

    def refused(self, what: str, exc: Exception, source: str) -> Verdict:
        self.runner.release()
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
        m, rep = self.runner.model, self.runner.relax_report
        relaxed = ""
        if self.runner.scene.relax and not carried and rep is not None:
            shape = rep.shape.get("relaxed") or {}
            relaxed = (f"; relaxed in {rep.steps} steps ({rep.wall:.2f} s), residual force {rep.residual:.2g} N"
                       + ("" if rep.converged else f" (not below {rep.force_tol:g} N: {rep.reason})")
                       + (f", {shape['courses_per_cm']:.2f} courses/cm, {shape['wales_per_cm']:.2f} wales/cm"
                          if shape else ""))
        return Verdict("ok", "ok", f"model for rest state {generation}: {m.n_points} control points, "
                       f"{m.n_constraints} constraint rows, {m.integrator}, built in "
                       f"{time.perf_counter() - t0:.3f} s; {carried} control point(s) kept their state{relaxed}",
                       generation=generation)

    def tick(self, now: float | None = None) -> list[Verdict] | None:
        """About one output period of stepping (paced by the real-time factor, or as fast as possible), bounded
        by one period of wall time; None when there was nothing to do (no model, paused, failed, done, or held for an
        edit's rest state), else
        the verdicts (possibly none) after which the new state is published."""
        with self._stepping:
            return self._tick(self.runner, now)

    def _tick(self, r: SimRunner, now):
        period = 1.0 / r.scene.output_rate
        if not r.ready or r.paused or r.failed or r.done or r.held:
            return None
        sim, out = r.sim, []
        try:
            if r.real_time_factor > 0:
                r.advance_paced(r.real_time_factor * period, budget=period)
            else:
                r.advance(1e9, budget=period)
        except KnitSimError as exc:
            out.append(Verdict("error", "integrator_failed", f"{exc}; last good state kept, paused until reset or "
                               f"a new rest state", generation=self.generation))
        with self.lock:   # a new scene or rest state took over (or is being built) while this stepped: nothing
            if r is not self.runner or r.loading or r.sim is not sim:   # of it to say or publish
                return None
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
        if not self._stepping.acquire(timeout=STEP_WAIT):
            return False, f"busy: a step is in progress (more than {STEP_WAIT:g} s); try again"
        try:
            if not self.runner.ready:
                return False, "no model yet"
            try:
                self.runner.step_n(n)
            except KnitSimError as exc:
                return False, str(exc)
        finally:
            self._stepping.release()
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
