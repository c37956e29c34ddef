"""`knit bench SUBCOMMAND [--quick] [--out DIR] [options]`: the measurements behind every figure the README quotes.
Each writes DIR/<name>.md (and DIR/<name>_*.png where a plot helps; default DIR docs/bench), stamped with the
machine and the exact command; progress on the terminal. --quick: seconds-long sizes (what the tests run).
`hosts` needs root (network namespaces): `sudo tools/run.sh knit bench hosts`."""
from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = {
    "accuracy": "work-precision diagrams: error against wall time (integrators, dt, Newton tol, spatial choices)",
    "perf": "cost per step and real-time factor for jersey swatches 5x5..100x100, by effect and solver phase",
    "effects": "each effect's share of step time on every shipped scene, and the speed-up from leaving it out",
    "fabric": "jersey tensile tests (course, wale; sliding off and on) against measured force per width",
    "latency": "pattern save -> topology -> rest state -> first yarn state, distribution over repeated edits",
    "realtime": "a shipped scene in process for T s: real-time factor, steps, factorizations; error of its first "
                "second against a converged run; optionally the same on a baseline checkout's engine",
    "linalg": "sparse direct solvers on the engine's own step matrix: factorization and solve time, residual",
    "rest": "every named tying's rest state: size, closest unbound approach, interlocks realised, build time",
    "knitout": "a generated knitout program (80 x 125): import, rest state, first simulated seconds; budget refusals",
    "machine": "a job streamed through the virtual machine into the twin against parsing it at once; AYAB decoding",
    "bridge": "the rerun bridge per yarn state (20 yarns x 163 points): logging, (de)serialization, bag2rrd; its "
              "memory growth logging into one .rrd against a split one",
    "limits": "oversized inputs against the nodes' budgets: time to the ERROR on /knit/status, the node's peak memory",
    "hosts": "yarn states between two network namespaces (root): delivery, throughput, latency per link and QoS",
}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="knit bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="which", required=True, metavar="{" + ",".join(SUBCOMMANDS) + "}")
    for name, text in SUBCOMMANDS.items():
        sp = sub.add_parser(name, help=text, description=text)
        sp.add_argument("--quick", action="store_true", help="seconds-long sizes (what CI runs)")
        sp.add_argument("--out", default="docs/bench", help="output directory (default docs/bench)")
        importlib.import_module(f"knit_bench.{name}").add_arguments(sp)
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    import matplotlib
    matplotlib.use("Agg")          # files only, never a display
    args = parser().parse_args(argv)
    return int(importlib.import_module(f"knit_bench.{args.which}").run(args, argv) or 0)


if __name__ == "__main__":
    sys.exit(main())
