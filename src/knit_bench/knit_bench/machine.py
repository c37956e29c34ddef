"""knit bench machine: a job streamed through the virtual machine into the twin (a topology per row) against
parsing the same pattern at once (the baseline, measured in the same run), and the AYAB codec's frame rate
(best of --repeat runs each)."""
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


def add_arguments(p):
    p.add_argument("--tying", default="jersey20", help="named tying (default jersey20)")
    p.add_argument("--repeat", type=int, default=None, help="runs of each, the best counts (default 3; --quick 1)")
    p.add_argument("--frames", type=int, default=None, help="AYAB indState frames decoded (default 2000; "
                   "--quick 200)")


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
    rep.finish()
    return 0
