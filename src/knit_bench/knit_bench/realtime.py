"""knit bench realtime: a shipped scene (default: the default scene, hanging_swatch) in process, as the sim node
runs it (SimRunner), for T simulated seconds: real-time factor, steps, rejections, factorizations, Newton
iterations, slowest step after the first. Then its first simulated second(s) against a converged run of the same
scene (dt --ref-dt, Newton far below the scene's tolerance): the real-time factor with and without the
factorizations, and the RMS position error at that time as a share of the RMS displacement.

--baseline DIR runs the same measurement on the engine of another checkout (e.g. `git worktree add /tmp/base
COMMIT`: its knit_sim, knit_spline, knit_geometry and knit_topology first on PYTHONPATH), one after the other in
this run, so both sets of figures share the machine's state.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from . import common
from .common import fmt

ENGINE_PACKAGES = ("knit_sim", "knit_spline", "knit_geometry", "knit_topology")


def _scene(name, T=None, dt=None, integrator=None, method=None):
    """The named scene with run.duration T, dt, integrator options and the integrator's name (method) replaced
    (through its YAML, as a user would edit it: an older engine's Scene has the same file format)."""
    import yaml
    from knit_sim.scene import load_scene, parse_scene
    doc = yaml.safe_load(open(load_scene(name).source))
    if T is not None:
        doc.setdefault("run", {})["duration"] = T
    if dt:
        doc["integrator"]["dt"] = dt
    if method:
        doc["integrator"]["name"] = method
    if integrator is not None:
        doc["integrator"] = {k: v for k, v in doc["integrator"].items() if k in ("name", "dt")}
        doc["integrator"].update(integrator)
    return parse_scene(yaml.safe_dump(doc))


def _run(scene, fields, T, chunk, progress, label):
    """Run `scene` for T s in chunks of whole steps, with progress; (runner, build s, wall s, why it stopped
    early or "")."""
    from knit_sim.runner import SimRunner
    r = SimRunner(scene)
    t0 = time.perf_counter()
    r.load_rest(fields)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    done, failed = 0.0, ""
    try:
        while done < T - 1e-9:
            dt = r.sim.dt
            step = min(dt * max(1, round(chunk / dt)), T - done)   # whole steps: a short one would refactorize
            r.advance(step)
            done += step
            c = common.counters(r.sim)
            progress(f"{label}: t = {done:.2f} s, {time.perf_counter() - t0:.1f} s wall, steps {r.sim.steps}, "
                     f"rejected {r.sim.rejections}, factorizations {c.get('factorizations')}")
    except Exception as exc:      # an engine that gives up (SimulationError) is a result of the bench, not its crash
        failed = f"{type(exc).__name__}: {str(exc)[:200]}"
        progress(f"{label}: stopped at t = {r.sim.state.t:.2f} s: {failed}")
    return r, build, time.perf_counter() - t0, failed


def measure(scene_name, size, T, first, ref_dt, dt, progress, method=None) -> dict:
    """All figures of one engine (the one importable here), with the scene's integrator or `method` at the scene's
    dt or `dt`; the reference is the scene's own integrator at ref_dt and a tight tolerance either way."""
    scene = _scene(scene_name, T=max(T, first), dt=dt, method=method)
    fields = common.pattern_fields(scene, size)
    r, build, wall, failed = _run(scene, fields, T, 10.0, progress, f"{T:g} s run")
    c = common.counters(r.sim)
    rest = r.model.disc.rest_q
    out = {"points": int(rest.shape[0]), "dt": r.sim.dt, "integrator": scene.integrator.get("name"),
           "T": float(r.sim.state.t) if failed else T, "failed": failed, "build": build, "wall": wall, "steps": r.sim.steps, "rejections": r.sim.rejections,
           "counters": {k: int(v) for k, v in c.items()},
           "max_step": getattr(r.sim, "max_step_wall", None),
           "disp": float(np.sqrt(np.mean(np.sum((r.sim.state.q - rest) ** 2, axis=1))))}
    r1, _, wall1, failed1 = _run(scene, fields, first, 0.25, progress, f"first {first:g} s")
    ref_scene = _scene(scene_name, T=first, dt=ref_dt, integrator=common.tight_options())
    ref, _, wall_ref, failed_ref = _run(ref_scene, fields, first, 0.25, progress, f"reference dt {ref_dt:g}")
    q, q_ref = r1.sim.state.q, ref.sim.state.q
    fact = common.timers(r1.sim).get("factorization", 0.0)
    out.update(first=first, first_wall=wall1, first_factorizations=int(common.counters(r1.sim)["factorizations"]),
               first_factor_s=fact, ref_dt=ref_dt, ref_wall=wall_ref, ref_options=common.tight_options(),
               first_failed=failed1, ref_failed=failed_ref,
               error=None if failed1 or failed_ref else common.rms_error(q, q_ref, rest),
               ref_disp=float(np.sqrt(np.mean(np.sum((q_ref - rest) ** 2, axis=1)))))
    return out


def baseline(dir_, argv_json, progress) -> dict:
    """measure() in a child process whose engine packages (those it has) come from the checkout at dir_."""
    paths = [p for p in (os.path.join(os.path.abspath(dir_), "src", p) for p in ENGINE_PACKAGES) if os.path.isdir(p)]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths + [os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-m", "knit_bench.realtime", argv_json], env=env,
                            stdout=subprocess.PIPE, text=True)
    last = ""
    for line in proc.stdout:
        if line.startswith("{"):
            last = line
        else:
            progress("baseline " + line.rstrip())
    if proc.wait() != 0 or not last:
        raise SystemExit(f"knit bench realtime: the baseline run in {dir_} failed (exit {proc.returncode})")
    return json.loads(last)


def add_arguments(p):
    p.add_argument("--scene", default="hanging_swatch", help="shipped scene (default hanging_swatch)")
    p.add_argument("--size", type=int, default=None, help="an n x n jersey in place of the scene's pattern "
                   "(default: its own; --quick 6)")
    p.add_argument("--T", type=float, default=None, help="simulated seconds of the long run (default 30; "
                   "--quick 0.5)")
    p.add_argument("--first", type=float, default=None, help="simulated seconds compared with the converged run "
                   "(default 1; --quick 0.2)")
    p.add_argument("--ref-dt", type=float, default=0.01, help="dt of the converged run, s (default 0.01)")
    p.add_argument("--dt", type=float, default=None, help="the measured runs' dt in place of the scene's, s")
    p.add_argument("--integrators", default=None, metavar="A,B", help="measure this tree with each of these "
                   "integrators (default: the scene's own), e.g. bdf2,implicit_euler")
    p.add_argument("--baseline", default=None, metavar="DIR", help="also measure the engine of the checkout at "
                   "DIR (e.g. git worktree add /tmp/base COMMIT)")


def _rows(m) -> list:
    c = m["counters"]
    first_rtf = m["first"] / m["first_wall"]
    without = m["first"] / max(m["first_wall"] - m["first_factor_s"], 1e-9)
    stopped = [("stopped early", f"at t = {m['T']:.2f} s: {m['failed']}")] if m["failed"] else []
    return stopped + [("real-time factor over the whole run", f"**{fmt(m['T'] / m['wall'])}×** ({fmt(m['wall'])} s wall "
             f"for {m['T']:g} s)"),
            ("steps / rejected", f"{m['steps']} / {m['rejections']}"),
            ("factorizations / Jacobian refreshes / Newton iterations / solves",
             " / ".join(str(c.get(k, "—")) for k in ("factorizations", "refreshes", "newton_iterations", "solves"))),
            ("slowest step (s)", fmt(m["max_step"])),
            ("model build (s)", fmt(m["build"])),
            (f"first {m['first']:g} s: real-time factor", f"{fmt(first_rtf)}× ({fmt(m['first_wall'])} s wall, "
             f"{m['first_factorizations']} factorizations = {fmt(m['first_factor_s'])} s; without them "
             f"{fmt(without)}×)"),
            (f"first {m['first']:g} s: RMS position error against the reference",
             f"**{fmt(100 * m['error'])} %** of its {fmt(1e3 * m['ref_disp'])} mm RMS displacement"
             if m["error"] is not None else f"— (stopped early: {m['first_failed'] or m['ref_failed']})"),
            (f"reference (dt {m['ref_dt']:g} s, {m['ref_options']})", f"{fmt(m['ref_wall'])} s wall")]


def run(args, argv) -> int:
    quick = args.quick
    size = args.size or (6 if quick else None)
    T = args.T or (0.5 if quick else 30.0)
    first = args.first or (0.2 if quick else 1.0)
    if args.baseline and not os.path.isdir(os.path.join(args.baseline, "src", "knit_sim")):
        print(f"knit bench realtime: --baseline {args.baseline}: no src/knit_sim there", file=sys.stderr)
        return 2
    rep = common.Report("realtime", args.out, argv)
    if args.dt is not None and not args.dt > 0:
        print(f"knit bench realtime: --dt must be > 0, got {args.dt}", file=sys.stderr)
        return 2
    what = [args.scene, size, T, first, args.ref_dt, args.dt]
    rep.progress(f"{args.scene}" + (f" ({size}x{size} jersey)" if size else "") + f": {T:g} s, then the first "
                 f"{first:g} s against dt {args.ref_dt:g}")
    methods = [m.strip() for m in args.integrators.split(",") if m.strip()] if args.integrators else [None]
    from knit_sim.model import INTEGRATORS
    bad = [m for m in methods if m is not None and m not in INTEGRATORS]
    if bad:
        print(f"knit bench realtime: --integrators: unknown {bad} (choose from {INTEGRATORS})", file=sys.stderr)
        return 2
    engines = {}
    for m in methods:
        engines["this tree" + (f", {m}" if m else "")] = measure(*what, rep.progress, method=m)
    if args.baseline:
        engines[f"baseline {args.baseline} ({_commit(args.baseline)})"] = baseline(args.baseline, json.dumps(what),
                                                                                  rep.progress)
    for name, m in engines.items():
        rep.section(f"## {name}: {args.scene}" + (f", {size}x{size} jersey in place of its pattern" if size else "")
                    + f"\n\n{m['integrator']}, dt {m['dt']:g} s, {m['points']} control points; RMS displacement "
                    f"at T = {m['T']:g} s: {fmt(1e3 * m['disp'])} mm\n\n" + rep.table(["figure", "value"], _rows(m)))
    rep.finish()
    return 0


def _commit(dir_) -> str:
    try:
        return subprocess.run(["git", "-C", dir_, "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              timeout=5).stdout.strip() or "not a git checkout"
    except (OSError, subprocess.SubprocessError):
        return "?"


if __name__ == "__main__":        # the baseline's child: measure() with this interpreter's engine, JSON out
    def _say(msg):
        print(msg, flush=True)
    print(json.dumps(measure(*json.loads(sys.argv[1]), _say)), flush=True)
