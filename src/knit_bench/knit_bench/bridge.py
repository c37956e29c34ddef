"""knit bench bridge: the rerun bridge's cost per yarn state of a 20x20 jersey with one yarn per row (20 yarns x
163 control points, the default scene's geometry): SceneLogger into an .rrd FileSink (yarn and strain colours),
rclpy (de)serialization, BagWriter and bag2rrd; and the bridge's resident memory (VmRSS) while it logs into one
.rrd against the same .rrd split at --split-mb (rrd_sinks.Sinks max_size, as the node's split timer does).

Frames: a default-scene SimRunner's messages (knit_sim.messages.outputs), its state swinging in a wave so every
frame differs; a pool of --pool distinct frames is cycled with increasing simulated time."""
from __future__ import annotations

import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from . import common

N_NEEDLES = 20
DT = 0.05       # s of simulated time between frames (the sim's 20 Hz)


def add_arguments(p):
    p.add_argument("--frames", type=int, default=None, help="frames timed per measurement (default 300; --quick 20)")
    p.add_argument("--memory-frames", type=int, default=None, help="frames logged for each memory figure "
                   "(default 4000; --quick 100)")
    p.add_argument("--split-mb", type=float, default=5.0, help="size of a split .rrd part in MB (default 5)")
    p.add_argument("--pool", type=int, default=50, help="distinct frames cycled (default 50)")


def vm_rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def scene_messages(n_pool: int):
    """(RestState, [(YarnState, SimDiagnostics)] * n_pool) of the default scene as a per-row 20x20 jersey."""
    from knit_interfaces.msg import RestState
    from knit_ros.msgconv import fill
    from knit_sim import messages
    from knit_sim.scene import load_scene
    scene = load_scene()
    fields = common.jersey_fields(N_NEEDLES, {**scene.geometry, "yarn_mode": "per_row"})
    runner = common.runner(scene, fields)
    rest = fill(RestState(), fields)
    rest.generation = runner.rest.generation
    s0 = runner.sim.state
    x = s0.q[:, 0] / max(np.ptp(s0.q[:, 0]), 1e-9) * 2 * np.pi
    pool = []
    for k in range(n_pool):
        q = s0.q.copy()
        q[:, 2] += 1e-3 * np.sin(x + 2 * np.pi * k / n_pool)
        runner.sim.state = dataclasses.replace(s0, q=q, t=k * DT)
        state, _, diag = messages.outputs(runner)
        pool.append((state, diag))
    return rest, pool


def frames(pool, n: int):
    """n frames cycled from the pool, simulated time increasing (the logger stores each as a new time)."""
    from builtin_interfaces.msg import Time
    for i in range(n):
        state, diag = pool[i % len(pool)]
        t = i * DT
        stamp = Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)
        state.sim_time = diag.sim_time = t
        state.header.stamp = diag.header.stamp = stamp
        yield state, diag


def log_frames(rest, pool, n, path: Path, mode="yarn", split_bytes=0):
    """Log n frames into path (split at split_bytes if > 0): (s, MB of VmRSS before, after n // 2 frames (the
    allocator and Rerun's buffers warmed up), after n frames, parts)."""
    from knit_bridge import rrd_build, rrd_sinks
    rec = rrd_sinks.new_recording()
    sinks = rrd_sinks.Sinks(rec, viewer="none", rrd_path=str(path), max_size=split_bytes)
    lg = rrd_build.SceneLogger(rec, color_mode=mode)
    lg.log("/knit/rest_state", rest)
    rec.flush(timeout_sec=10.0)
    rss0 = vm_rss_mb()
    t0 = time.perf_counter()
    for i, (state, diag) in enumerate(frames(pool, n)):
        if i == n // 2:
            rec.flush(timeout_sec=10.0)
            rss_half = vm_rss_mb()
        lg.log("/knit/yarn_state", state)
        lg.log("/knit/sim_diagnostics", diag)
        if split_bytes and sinks.maybe_split() is not None:
            lg.new_part()
    dt = time.perf_counter() - t0
    rec.flush(timeout_sec=10.0)
    rss1 = vm_rss_mb()
    sinks.close()
    return dt, rss0, rss_half, rss1, len(sinks.parts)


def run(args, argv) -> int:
    from rclpy.serialization import deserialize_message, serialize_message
    from knit_bridge import bag2rrd, bagformat
    from knit_bridge.bag_writer import BagWriter
    from knit_interfaces.msg import YarnState
    n = args.frames or (20 if args.quick else 300)
    n_mem = args.memory_frames or (100 if args.quick else 4000)
    if min(n, n_mem, args.pool) < 1 or not args.split_mb > 0:
        raise SystemExit("knit bench bridge: --frames, --memory-frames and --pool must be >= 1, --split-mb > 0")
    rep = common.Report("bridge", args.out, argv)
    rest, pool = scene_messages(min(args.pool, n_mem))
    pts = len(pool[0][0].yarns.points) // 3
    ny = len(pool[0][0].yarns.point_offsets) - 1
    rep.progress(f"{len(pool)} distinct frames of {ny} yarns, {pts} control points")
    tmp = Path(tempfile.mkdtemp(prefix="knit_bench_bridge_"))
    try:  # the .rrd files and the bag are GBs: gone with the run
        rows = []
        for mode in ("yarn", "strain"):
            dt, *_ = log_frames(rest, pool, n, tmp / f"{mode}.rrd", mode)
            size = (tmp / f"{mode}.rrd").stat().st_size
            rep.progress(f"SceneLogger {mode}: {dt / n * 1e3:.2f} ms/frame")
            rows.append((f"SceneLogger → .rrd FileSink, {mode} colours (YarnState + SimDiagnostics)",
                         f"{dt / n * 1e3:.2f} ms", f"{size / n / 1e3:.0f} kB in the .rrd"))
        data = [serialize_message(s) for s, _ in frames(pool, n)]   # each now: frames() reuses the pool's messages
        t0 = time.perf_counter()
        for b in data:
            deserialize_message(b, YarnState)
        rows.append((f"deserialize YarnState ({len(data[0]) / 1e3:.0f} kB)",
                     f"{(time.perf_counter() - t0) / n * 1e3:.2f} ms", ""))
        w = BagWriter(tmp / "bag")
        w.add_topic("/knit/yarn_state", "knit_interfaces/msg/YarnState", [bagformat.qos_dict()])
        t0 = time.perf_counter()
        for i, b in enumerate(data):
            w.write("/knit/yarn_state", b, 10**9 + i * int(DT * 1e9))
        w.close()
        rows.append(("BagWriter", f"{(time.perf_counter() - t0) / n * 1e3:.2f} ms", ""))
        t0 = time.perf_counter()
        bag2rrd.convert(tmp / "bag", tmp / "off.rrd")
        rows.append(("bag2rrd (a bag of those frames → .rrd)", f"{(time.perf_counter() - t0) / n * 1e3:.2f} ms",
                     f"{n} frames"))
        rep.progress(f"(de)serialization, BagWriter, bag2rrd: {n} frames")
        mem = []
        split = int(args.split_mb * 1e6)
        for label, b in (("one .rrd", 0), (f".rrd split at {args.split_mb:g} MB", split)):
            dt, rss0, rss_half, rss1, parts = log_frames(rest, pool, n_mem, tmp / f"mem{b}.rrd", split_bytes=b)
            grow, late = ((rss1 - rss0) / n_mem * 1000, (rss1 - rss_half) / (n_mem - n_mem // 2) * 1000)
            rep.progress(f"memory, {label}: VmRSS {rss0:.0f} -> {rss_half:.0f} -> {rss1:.0f} MB over {n_mem} frames "
                         f"({grow:.1f} MB per 1000; second half {late:.1f}), {parts} part(s)")
            mem.append((label, f"{rss0:.0f} / {rss_half:.0f} / {rss1:.0f} MB", f"{grow:.1f} MB",
                        f"**{late:.1f} MB**", parts, f"{dt / n_mem * 1e3:.2f} ms"))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rep.section(f"## Cost per frame ({ny} yarns × {pts // ny} control points, {n} frames)\n\n" +
                rep.table(["what", "per frame", ""], rows))
    rep.section(f"## The bridge's resident memory (VmRSS) over {n_mem} frames, yarn colours\n\n" +
                rep.table(["sink", "VmRSS before / half-way / after", "growth per 1000 frames",
                          "the same, second half only", ".rrd parts", "per frame"], mem))
    rep.finish()
    return 0
