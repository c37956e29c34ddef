"""knit bench machine: a job streamed through the virtual machine into the twin (a topology per row) against
parsing the same pattern at once (the baseline, measured in the same run), and the AYAB codec's frame rate
(best of --repeat runs each). Then the `follow_machine` scene in one process: after each row the twin's fabric
gets a new rest state and a new model (what the rest_state and sim nodes do under `knit up follow_machine`), and
the sim simulates that row's pass (row_time of simulated time): per row, the rebuild's cost and the real-time
factor."""
from __future__ import annotations

import time

from . import common

BAUD = 115200


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def stream(program):
    from knit_machine.growth import Twin
    from knit_machine.virtual import Pace, VirtualMachine
    vm, twin = VirtualMachine(program, Pace(1.0, 0.1)), Twin()
    twin.feed_all(vm.start_events())
    n = 0
    while not vm.done:
        ev = vm.advance(1.0)
        n += len(ev)
        twin.feed_all(ev)
    return n, twin


def follow(rows: int, progress):
    """[(row, loops, rest state s, model build s, wall s for the row's row_time of simulation, rejected)]."""
    import knit_geometry as kg
    import knit_topology as kt
    from knit_machine import program as P
    from knit_machine.growth import Twin
    from knit_machine.virtual import build_job
    from knit_sim.errors import KnitSimError
    from knit_sim.runner import SimRunner
    from knit_sim.scene import SceneError, load_scene
    scene = load_scene("follow_machine")
    job = {k: v for k, v in scene.machine.items() if k in ("carriage_speed", "row_time")}
    vm, _, _ = build_job(P.from_alphabet(kt.named_text(scene.pattern["tying"])), **job)
    twin, runner, out = Twin(), SimRunner(scene), []
    twin.feed_all(vm.start_events())
    params = kg.GeometryParams(**scene.geometry)
    while not vm.done and len(out) < rows:
        done = twin.rows_done
        twin.feed_all(vm.advance(0.05))
        if twin.rows_done == done:
            continue
        t0 = time.perf_counter()
        fields = kg.to_fields(kg.build_rest_state(twin.topology, params))
        t1 = time.perf_counter()
        try:
            runner.load_rest(fields)
        except (SceneError, KnitSimError, ValueError) as exc:   # as the sim node: refused, the last model stays
            out.append((twin.rows_done, len(twin.topology.loops), t1 - t0, None, None, str(exc).rsplit(": ", 1)[-1]))
            progress(f"follow_machine row {twin.rows_done}: model refused ({out[-1][5]})")
            continue
        t2 = time.perf_counter()
        rejected = runner.sim.rejections
        runner.advance(float(job["row_time"]))
        out.append((twin.rows_done, len(twin.topology.loops), t1 - t0, t2 - t1, time.perf_counter() - t2,
                    runner.sim.rejections - rejected))
        progress(f"follow_machine row {out[-1][0]}: {out[-1][1]} loops, rest state {1e3 * out[-1][2]:.0f} ms, "
                 f"model {1e3 * out[-1][3]:.0f} ms, {job['row_time']:g} s simulated in {out[-1][4]:.2f} s")
    return out, float(job["row_time"])


def add_arguments(p):
    p.add_argument("--tying", default="jersey20", help="named tying (default jersey20)")
    p.add_argument("--repeat", type=int, default=None, help="runs of each, the best counts (default 3; --quick 1)")
    p.add_argument("--frames", type=int, default=None, help="AYAB indState frames decoded (default 2000; "
                   "--quick 200)")
    p.add_argument("--follow", type=int, default=None, help="rows of the follow_machine scene simulated in process "
                   "(default 20; --quick 2; 0 = none)")


def run(args, argv) -> int:
    import knit_topology as kt
    from knit_machine import ayab
    from knit_machine import program as P
    repeat = args.repeat or (1 if args.quick else 3)
    frames = args.frames or (200 if args.quick else 2000)
    rep = common.Report("machine", args.out, argv)
    text = kt.named_text(args.tying)
    t_parse, topo = best(lambda: kt.parse_alphabet(text), repeat)
    rep.progress(f"parse {args.tying} at once: {t_parse * 1e3:.2f} ms")
    t_stream, (n_events, twin) = best(lambda: stream(P.from_alphabet(text)), repeat)
    if not kt.same_fabric(twin.topology, topo):
        raise SystemExit(f"knit bench machine: the twin grown from {args.tying}'s events is not the parsed fabric")
    rep.progress(f"stream VM -> twin: {t_stream * 1e3:.2f} ms, {n_events} events")
    wire = b"".join(ayab.frame("indState", error=0, state=3, hall_left=1, hall_right=2, carriage=0,
                               position=k % 256, direction=1) for k in range(frames))
    t_dec, n = best(lambda: sum(1 for f in ayab.SlipDecoder().feed(wire) if ayab.decode(f)), repeat)
    rep.progress(f"AYAB decode: {n / t_dec:,.0f} frames/s")
    rows = [("parse at once (baseline)", f"{t_parse * 1e3:.2f} ms", "1"),
            (f"stream virtual machine → twin ({len(topo.rows)} topologies, {n_events} events)",
             f"{t_stream * 1e3:.2f} ms ({n_events / t_stream:,.0f} events/s)", f"{t_stream / t_parse:.1f}"),
            (f"AYAB: decode {n} indState frames", f"{n / t_dec:,.0f} frames/s (the firmware sends at most "
             f"~{BAUD // 10 // 12:,} per second at {BAUD} baud)", "")]
    rep.section(f"## {args.tying}: {len(topo.rows)} rows, {len(topo.loops)} loops (best of {repeat})\n\n" +
                rep.table(["what", "time", "× the parse"], rows))
    n_follow = (2 if args.quick else 20) if args.follow is None else args.follow
    if n_follow:
        per_row, row_time = follow(n_follow, rep.progress)
        fmt = common.fmt
        rep.section(f"## follow_machine in one process: {len(per_row)} rows, {row_time:g} s of simulation per row"
                    f"\n\nAfter each row: a rest state of the twin's fabric, a model (the first factorization "
                    f"comes with the row's first step), then the row's pass simulated.\n\n" + rep.table(
                        ["row", "loops", "rest state (ms)", "model build (ms)",
                         f"wall for {row_time:g} s simulated (s)", "real-time factor", "rejected steps"],
                        [(r, n, fmt(1e3 * a), fmt(1e3 * b), fmt(c), fmt(row_time / c), k) if b is not None else
                         (r, n, fmt(1e3 * a), f"refused: {k}", "—", "—", "—") for r, n, a, b, c, k in per_row]))
    rep.finish()
    return 0
