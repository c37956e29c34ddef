"""Offline conversion of a recorded bag to .rrd: ``knit bag2rrd BAG -o out.rrd``.

No ROS graph: the bag is read with the mcap library, messages are deserialized from CDR with the
installed message classes and logged with the same SceneLogger (and blueprint) as the live bridge.
"""
from __future__ import annotations

import argparse
import sys
import time

from . import rrd_build, rrd_sinks
from .bag_reader import BagReader
from .msgtypes import deserialize


def add_view_args(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--color-mode', choices=('yarn', 'strain'), default='yarn',
                    help='colour per yarn, or per spline segment by local strain vs the rest state')
    ap.add_argument('--strain-range', type=float, default=0.05,
                    help='strain mapped to full red/blue (dimensionless, default 0.05)')
    ap.add_argument('--no-bindings', action='store_true', help='do not draw bonding points and binding contacts')
    ap.add_argument('--per-segment', type=int, default=6, help='polyline samples per spline segment')
    ap.add_argument('--max-yarn-rate', type=float, default=0.0, metavar='HZ',
                    help='store at most this many yarn states per simulated second (default 0 = all)')


def convert(bag, out, color_mode='yarn', show_bindings=True, per_segment=6, strain_range=0.05,
            warn=None, max_yarn_rate=0.0) -> dict:
    """Convert; returns {'messages': n, 'errors': n, 'counts': {topic: n}}."""
    reader = BagReader(bag)   # fails before any output file is created
    rec = rrd_sinks.new_recording()
    logger = rrd_build.SceneLogger(rec, color_mode=color_mode, show_bindings=show_bindings,
                                   per_segment=per_segment, strain_range=strain_range,
                                   max_yarn_rate=max_yarn_rate)
    sinks = rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(out))
    n = errors = 0
    try:
        with reader:
            topics = [t for t in rrd_build.VISUAL_TOPICS if t in reader.topics]
            for m in reader.messages(topics=topics):
                n += 1
                try:
                    logger.log(m.topic, deserialize(m.data, m.type))
                except (rrd_build.InputError, ValueError, TypeError) as e:
                    errors += 1
                    if warn:
                        warn(f'{m.topic} @ {m.log_time}: {e}')
    finally:
        sinks.close()
    return {'messages': n, 'errors': errors, 'counts': dict(logger.counts), 'thinned': logger.skipped}


def cli(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='knit bag2rrd', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', help='bag directory (with metadata.yaml) or .mcap file')
    ap.add_argument('-o', '--output', required=True, help='output .rrd path')
    add_view_args(ap)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        r = convert(a.bag, a.output, a.color_mode, not a.no_bindings, a.per_segment, a.strain_range,
                    warn=lambda s: print(f'bag2rrd: skipped {s}', file=sys.stderr), max_yarn_rate=a.max_yarn_rate)
    except (OSError, ValueError, ImportError) as e:
        print(f'bag2rrd: {e}', file=sys.stderr)
        return 1
    print(f"bag2rrd: {r['messages']} messages ({r['errors']} skipped) -> {a.output} "
          f'in {time.perf_counter() - t0:.2f} s')
    return 0


def main(argv=None):
    sys.exit(cli(argv))


if __name__ == '__main__':
    main()
