"""Shared parts of `knit bench`: the machine stamp, progress lines, output (markdown table + PNG plots), a
wall-time budget, and the set-up of swatches and scenes through the engine's public API only.

Engine coupling is kept in a few small accessors (timers, counters, option names, n_gauss) so that an engine
rewrite changes one line each, not the benches.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import os
import platform
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np


# ----------------------------------------------------------------------------------------- engine accessors ---
def timers(sim) -> dict:
    """Accumulated wall time per effect / solver phase (s). The new engine keeps them on the simulator's mutable
    side (sim.timers); today's on the model."""
    t = getattr(sim, "timers", None)
    return dict(t if t is not None else sim.model.timers)


def counters(sim) -> dict:
    c = getattr(sim, "counters", None)
    return dict(c if c is not None else sim.model.counters)


def option_names() -> set:
    """Integrator option names the engine accepts (scene `integrator:` keys besides name and dt)."""
    from knit_sim.model import IntegratorOptions
    return set(IntegratorOptions.__dataclass_fields__)


def tolerance():
    """(option name, sweep values, tight value, unit) of the engine's Newton tolerance: today's absolute
    `newton_tol` (m); an engine with a relative `rtol` instead gets a relative sweep."""
    names = option_names()
    if "newton_tol" in names:
        return "newton_tol", (1e-4, 1e-6, 1e-8), 1e-9, "m"
    if "rtol" in names:
        return "rtol", (1e-2, 1e-3, 1e-4), 1e-8, "relative"     # the engine refuses rtol above 1e-2
    return None, (None,), None, ""


def tight_options() -> dict:
    """Integrator settings of a converged reference run: tight Newton tolerance, many iterations, and full Newton
    where the engine offers it."""
    name, _, tight, _ = tolerance()
    names = option_names()
    out = {name: tight} if name else {}
    if "max_newton" in names:
        out["max_newton"] = 100
    from knit_sim.model import IntegratorOptions
    f = IntegratorOptions.__dataclass_fields__.get("refresh")
    if f is not None and isinstance(f.default, str):
        out["refresh"] = "always"         # full Newton: a Jacobian per iteration (an engine with that option)
    return out


def make_options(**kw):
    """IntegratorOptions from keyword arguments; `tol` maps to the engine's tolerance option, names the engine
    does not have are dropped."""
    from knit_sim.model import IntegratorOptions
    if "tol" in kw:
        tol = kw.pop("tol")
        name = tolerance()[0]
        if name and tol is not None:
            kw[name] = tol
    names = option_names()
    return IntegratorOptions(**{k: v for k, v in kw.items() if k in names})


def effect_names(sim) -> list:
    m = sim.model
    return [e.name for e in list(m.effects) + list(m.constraints)]


@contextlib.contextmanager
def n_gauss(n: Optional[int]):
    """Build models with n Gauss points per segment (a scene has no such key: the runner builds Model with the
    default). None leaves the default."""
    if n is None:
        yield
        return
    import functools
    import knit_sim.rest_input as rest_input
    orig = rest_input.Model
    rest_input.Model = functools.partial(orig, n_gauss=int(n))
    try:
        yield
    finally:
        rest_input.Model = orig


# ------------------------------------------------------------------------------------------------ budgets ---
class BudgetExceeded(Exception):
    """A run went over its wall-time budget (a benchmark bound, never used in tests)."""


@contextlib.contextmanager
def budget(seconds: Optional[float]):
    """Raise BudgetExceeded in the main thread after `seconds` of wall time (even inside one long step)."""
    if not seconds or seconds <= 0:
        yield
        return

    def _fire(*_):
        raise BudgetExceeded(f"over the {seconds:g} s budget")

    old = signal.signal(signal.SIGALRM, _fire)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


# ---------------------------------------------------------------------------------------------- the machine ---
def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=os.path.dirname(os.path.abspath(__file__)))
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, timeout=5, cwd=os.path.dirname(os.path.abspath(__file__)))
        return out.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "") if out.returncode == 0 else "?"
    except (OSError, subprocess.SubprocessError):
        return "?"


class Report:
    """One subcommand's output: progress on the terminal, then docs/bench/<name>.md and <name>_*.png, each
    stamped with the machine (CPU, cores, load average at start and end) and the exact command."""

    def __init__(self, name: str, out_dir: str, argv: Sequence[str], quiet: bool = False):
        self.name = name
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.command = "knit bench " + " ".join(shlex.quote(a) for a in argv)
        self.t0 = time.perf_counter()
        self.started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        self.load0 = os.getloadavg()
        self.load1 = None
        self.quiet = quiet
        self.sections: list[str] = []
        self.figures: list[tuple] = []
        self.written: list[Path] = []

    def progress(self, msg: str):
        if not self.quiet:
            print(f"[{self.name} {time.perf_counter() - self.t0:7.1f} s] {msg}", flush=True)

    def machine(self) -> str:
        load1 = self.load1 or os.getloadavg()
        return (f"{cpu_model()}, {os.cpu_count()} cores, load average (1 min) {self.load0[0]:.2f} at start, "
                f"{load1[0]:.2f} at end; Python {platform.python_version()}, numpy {np.__version__}; "
                f"commit {git_commit()}; {self.started}")

    def section(self, text: str):
        self.sections.append(text.rstrip() + "\n")

    def table(self, headers: Sequence[str], rows: Iterable[Sequence]) -> str:
        lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
        lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
        return "\n".join(lines) + "\n"

    def add_figure(self, fig, stem: str, caption: str = ""):
        self.figures.append((fig, stem, caption))

    def finish(self) -> list[Path]:
        """Write the PNGs and the markdown (load average at end measured now)."""
        import matplotlib.pyplot as plt
        self.load1 = os.getloadavg()
        stamp = f"{self.command}\n{self.machine()}"
        md = [f"# knit bench {self.name}\n", f"Command: `{self.command}`  \nMachine: {self.machine()}  \n"
              f"Wall time of the whole run: {time.perf_counter() - self.t0:.0f} s\n"]
        for fig, stem, caption in self.figures:
            fig.text(0.005, 0.003, stamp, fontsize=5.5, color="0.35", va="bottom", ha="left", family="monospace")
            path = self.out / f"{self.name}_{stem}.png"
            fig.savefig(path, dpi=80)
            plt.close(fig)
            self.written.append(path)
            md.append(f"![{stem}]({path.name})\n\n*{caption}*\n" if caption else f"![{stem}]({path.name})\n")
        md += self.sections
        path = self.out / f"{self.name}.md"
        path.write_text("\n".join(md))
        self.written.append(path)
        self.progress("wrote " + ", ".join(str(p) for p in self.written))
        return self.written


def new_figure(ncols: int = 1, nrows: int = 1, width: float = 6.0, height: float = 4.2):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    fig.subplots_adjust(bottom=0.17 if nrows == 1 else 0.1)
    return fig, axes


# --------------------------------------------------------------------------------------------- set-ups ---
def jersey_text(n: int, rows: Optional[int] = None) -> str:
    """Alphabet text of an n-needle plain jersey swatch of `rows` rows (default n)."""
    return ("g" * int(n) + "\n") * int(rows or n)


def rest_fields(topology, geometry: dict) -> dict:
    import knit_geometry as kg
    return kg.to_fields(kg.build_rest_state(topology, kg.GeometryParams(**geometry)))


def jersey_fields(n: int, geometry: dict, rows: Optional[int] = None) -> dict:
    import knit_topology as kt
    return rest_fields(kt.parse(jersey_text(n, rows)), geometry)


def scene_fields(scene) -> dict:
    import knit_topology as kt
    profile = {"machine": scene.pattern["machine"]} if "machine" in scene.pattern else {}
    topo = (kt.load_file(scene.pattern["file"], **profile) if "file" in scene.pattern
            else kt.load_named(scene.pattern["tying"], **profile))
    return rest_fields(topo, scene.geometry)


def pattern_fields(scene, size: Optional[int] = None) -> dict:
    """Rest-state fields of an n x n plain jersey in the scene's geometry, or of the scene's own pattern (size None)."""
    return jersey_fields(size, scene.geometry) if size else scene_fields(scene)


def scene_with(scene, integrator: Optional[dict] = None, drop: Iterable[str] = (), add: Iterable = ()):
    """A copy of `scene` with integrator keys overridden (options the engine does not know are dropped, so a
    renamed option never breaks a bench), effects left out by name and effects (name, params) appended."""
    from knit_sim.scene import EffectSpec
    integ = dict(scene.integrator)
    if integrator:
        integ.update(integrator)
    allowed = {"name", "dt"} | option_names()
    integ = {k: v for k, v in integ.items() if k in allowed}
    drop = set(drop)
    effects = tuple(e for e in scene.effects if e.name not in drop)
    effects += tuple(EffectSpec(n, dict(p)) for n, p in add)
    return dataclasses.replace(scene, integrator=integ, effects=effects)


def runner(scene, fields: dict, gauss: Optional[int] = None):
    from knit_sim.runner import SimRunner
    r = SimRunner(scene)
    with n_gauss(gauss):
        r.load_rest(fields)
    return r


def rms_error(q: np.ndarray, q_ref: np.ndarray, rest: np.ndarray) -> float:
    """RMS |q - q_ref| over control points as a fraction of the RMS displacement |q_ref - rest|
    (the measure of `knit bench realtime`)."""
    disp = np.sqrt(np.mean(np.sum((q_ref - rest) ** 2, axis=1)))
    return float(np.sqrt(np.mean(np.sum((q - q_ref) ** 2, axis=1))) / max(disp, 1e-300))


def fmt(x, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}"
