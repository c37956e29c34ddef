"""``knit``: the knit twin command line.

Subcommands are loaded lazily, only the one that is run is imported, so a broken or not yet installed
subcommand module cannot break ``knit up``. A command target is either

    'pkg.module'           the module provides add_arguments(parser) and run(args) -> int (exit status)
    'pkg.module:function'  function(argv: list[str]) -> int gets the arguments after the command name

Register one in COMMANDS below or, from another package without touching this file, as an entry point
in that package's setup.py (entry points never override COMMANDS):

    entry_points={'knit_cli.commands': ['render = knit_bridge.render:cli']}
"""
from __future__ import annotations

import argparse
import importlib
import sys
from importlib import metadata
from typing import Dict, List, Optional, Tuple

# name -> (target, one-line help shown without importing anything)
COMMANDS: Dict[str, Tuple[str, str]] = {
    'up': ('knit_cli.up', 'start the node graph, one process per node (Ctrl-C stops it)'),
    'demo': ('knit_cli.demo', 'run a scene end to end for a bounded time; leave .rrd, bag, screenshot'),
    'replay': ('knit_bridge.replay:cli', 'republish a recorded bag with its original timing'),
    'bag2rrd': ('knit_bridge.bag2rrd:cli', 'convert a recorded bag to a Rerun .rrd file'),
    'bag-recover': ('knit_bridge.bag_recover:cli', 'finalize a bag whose recorder was killed (no metadata.yaml)'),
    'render': ('knit_geometry.render:main', 'render tyings\' rest states to PNG: knit render OUT_DIR [TYING...]'),
    'relax': ('knit_cli.relax', 'the fabric\'s relaxed shape: courses and wales per cm, loop shape, against the as-knitted rest state'),
    'check': ('knit_cli.check', 'what the twin will do with a program: rows, loops, warnings, rest-state size, sim cost'),
    'bench': ('knit_bench.cli:main', 'the measurements behind the README\'s figures: knit bench SUBCOMMAND [--quick] -> docs/bench/'),
}

ENTRY_POINT_GROUP = 'knit_cli.commands'


def commands() -> Dict[str, Tuple[str, str]]:
    found = dict(COMMANDS)
    try:
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            found.setdefault(ep.name, (ep.value, f'(from {ep.value})'))
    except Exception:  # a broken distribution's metadata must not break the CLI
        pass
    return found


def _usage(table: Dict[str, Tuple[str, str]]) -> str:
    width = max(len(n) for n in table)
    lines = ['usage: knit COMMAND [options]   (knit COMMAND --help for details)', '', 'commands:']
    lines += [f'  {name:<{width}}  {text}' for name, (_, text) in sorted(table.items())]
    return '\n'.join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    table = commands()
    if not argv or argv[0] in ('-h', '--help'):
        print(_usage(table))
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in table:
        print(f"knit: unknown command '{name}'\n\n{_usage(table)}", file=sys.stderr)
        return 2
    target, text = table[name]
    module_name, _, function = target.partition(':')
    try:
        module = importlib.import_module(module_name)
        entry = getattr(module, function) if function else None
    except Exception as exc:
        print(f"knit: command '{name}' is unavailable: cannot load {target} "
              f'({type(exc).__name__}: {exc})', file=sys.stderr)
        return 2
    try:
        if entry is not None:
            return int(entry(rest) or 0)
        parser = argparse.ArgumentParser(prog=f'knit {name}', description=text)
        module.add_arguments(parser)
        return int(module.run(parser.parse_args(rest)) or 0)
    except KeyboardInterrupt:  # Ctrl-C before a command installed its own handling
        return 130


if __name__ == '__main__':
    sys.exit(main())
