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
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        print("usage: python -m knit_topology FILE... | --named [NAME...]", file=sys.stderr)
        return 2
    status = 0
    if args[0] == "--named":
        targets = [(load_named, n) for n in (args[1:] or named_tyings())]
    else:
        targets = [(load_file, a) for a in args]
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
