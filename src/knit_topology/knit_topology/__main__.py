"""Check pattern files: ``python -m knit_topology FILE...`` prints a summary or the error."""
from __future__ import annotations

import sys
from collections import Counter

from . import load_file, load_named, named_tyings
from .errors import PatternError


def summary(t) -> str:
    beds = Counter(l.bed.name.lower() for l in t.loops)
    kinds = Counter(l.kind.name.lower() for l in t.loops)
    return (f"{t.source}: {t.format}, {len(t.rows)} rows, {len(t.loops)} loops "
            f"({', '.join(f'{v} {k}' for k, v in sorted(beds.items()))}; "
            f"{', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))}), "
            f"needles {t.min_needle}..{t.min_needle + t.needle_count - 1}, {len(t.transfers)} transfers, "
            f"{len(t.pull_through_pairs())} pull-throughs, {len(t.unconsumed)} unconsumed, machine {t.profile}")


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m knit_topology",
                                 description="Check pattern files (.knit alphabet, .k knitout, else detected): print "
                                             "a summary of each topology, or the error naming line and column.")
    ap.add_argument("files", nargs="*", metavar="FILE", help="pattern files (use ./--name for a file named --name)")
    ap.add_argument("--named", nargs="*", metavar="NAME",
                    help="check shipped tyings instead (all when no NAME is given)")
    a = ap.parse_args(sys.argv[1:] if argv is None else list(argv))
    if a.named is None and not a.files:
        ap.print_usage(sys.stderr)
        return 2
    status = 0
    if a.named is not None:
        targets = [(load_named, n) for n in (a.named or named_tyings())]
    else:
        targets = [(load_file, f) for f in a.files]
    for fn, name in targets:
        try:
            t = fn(name)
            print(summary(t))
            for w in t.warnings:
                print(f"  {w}")
        except PatternError as e:
            print(f"error: {e}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
