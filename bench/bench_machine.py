"""Machine twin throughput: a job streamed through the virtual machine into the twin (a topology per row) against
parsing the same pattern at once (the baseline, measured in the same run), and the AYAB codec's frame rate.

    tools/run.sh python bench/bench_machine.py [--tying jersey20] [--repeat 3]
"""
import argparse
import sys
import time
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
for pkg in ("knit_machine", "knit_topology"):
    sys.path.insert(0, str(SRC / pkg))

import knit_topology as kt  # noqa: E402
from knit_machine import ayab  # noqa: E402
from knit_machine import program as P  # noqa: E402
from knit_machine.growth import Twin  # noqa: E402
from knit_machine.virtual import Pace, VirtualMachine  # noqa: E402


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def stream(program):
    vm, twin = VirtualMachine(program, Pace(1.0, 0.1)), Twin()
    twin.feed_all(vm.start_events())
    n = 0
    while not vm.done:
        ev = vm.advance(1.0)
        n += len(ev)
        twin.feed_all(ev)
    return n, twin


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tying", default="jersey20")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    text = kt.named_text(a.tying)
    t_parse, topo = best(lambda: kt.parse_alphabet(text), a.repeat)
    program = P.from_alphabet(text)
    t_stream, (n_events, twin) = best(lambda: stream(program), a.repeat)
    assert kt.same_fabric(twin.topology, topo)
    rows = len(topo.rows)
    print(f"{a.tying}: {rows} rows, {len(topo.loops)} loops, {n_events} machine events")
    print(f"  parse at once          {t_parse * 1e3:8.2f} ms (baseline)")
    print(f"  stream VM -> twin      {t_stream * 1e3:8.2f} ms = {t_stream / t_parse:.1f}x the parse "
          f"({rows} topologies, {n_events / t_stream:,.0f} events/s)")
    msgs = [ayab.frame("indState", error=0, state=3, hall_left=1, hall_right=2, carriage=0, position=k % 256,
                       direction=1) for k in range(2000)]
    wire = b"".join(msgs)
    t_dec, n = best(lambda: sum(1 for f in ayab.SlipDecoder().feed(wire) if ayab.decode(f)), a.repeat)
    print(f"  AYAB decode            {n / t_dec:,.0f} indState frames/s "
          f"(the firmware sends at most ~{115200 // 10 // 12:,} per second at 115200 baud)")


if __name__ == "__main__":
    main()
