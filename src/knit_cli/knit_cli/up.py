"""start the node graph, one process per node (Ctrl-C stops it)"""
from __future__ import annotations

import argparse
import os
import sys

from . import graph
from .launcher import Supervisor

DESCRIPTION = """\
Start the knit twin node graph as separate processes, one per node. Each output line is prefixed
with [node]. Ctrl-C or SIGTERM shuts the graph down: SIGINT, then SIGTERM, then SIGKILL to each node
that is still running after the timeouts. If a node dies on its own, knit up names it, stops the
others and exits with status 1. Children never outlive knit up, even if it is SIGKILLed.

Default graph: pattern, rest_state, sim, rerun, recorder. A scene with a `machine:` section
(follow_machine) runs virtual_machine (or ayab), machine_twin, rest_state, sim, rerun, recorder
instead. Started only when named in --only, under any scene: thin (float32, decimated
/knit/yarn_state_thin for viewers on slow links) and the machine nodes (virtual_machine, ayab,
machine_twin; a virtual machine beside the pattern node knits the scene's pattern). A node whose module is not installed stops knit up before anything starts;
use --only to run the rest.
"""

EPILOG = """\
parameter files (--params-file, ROS 2 parameter-file format, given to every node):
  Top-level keys are node names (or /** for every node), each with a ros__parameters mapping.
  A node-named entry overrides /**, and also overrides the scene given on the command line.

    pattern:
      ros__parameters:
        pattern_file: my.knit
    /**:
      ros__parameters:
        use_sim_time: false

graph files (--graph, to run another set of nodes):

    nodes:
      - {name: talker, module: my_pkg.talker_node}           # module with a main()
      - {name: tool, script: tools/tool.py, args: [--fast], oneshot: true}

  script paths are relative to the graph file; oneshot nodes may exit 0 without stopping the graph.

viewer ports:
  The rerun bridge's viewer listens on 127.0.0.1, gRPC port 9876 + ROS_DOMAIN_ID and web port
  9090 + ROS_DOMAIN_ID, or free ports when those are taken, so graphs on different domains each get
  their own viewer; knit up prints which. A parameter file may set them (rerun: grpc_port, web_port):
  a port given there that is in use stops knit up before anything starts.

environment:
  ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST (set it to SUBNET to talk to other hosts,
  or set ROS_STATIC_PEERS to their addresses); ROS_DOMAIN_ID is passed through unchanged.
  Split over hosts: e.g. `knit up --only pattern,virtual_machine` on the machine side and
  `knit up --only rest_state,sim,recorder` on the workstation (README "Across hosts").

exit status: 0 after a requested shutdown or --duration; 1 if a node died or could not start;
  2 for bad arguments, files or unavailable node modules.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = DESCRIPTION
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument('scene', nargs='?', metavar='SCENE',
                        help='scene YAML file or built-in scene name; given to every node as parameter "scene"')
    parser.add_argument('--params-file', action='append', default=[], metavar='FILE',
                        help='ROS 2 parameter file given to every node (repeatable; later files win)')
    parser.add_argument('--graph', metavar='FILE', help='graph YAML file to run instead of the default graph')
    parser.add_argument('--only', metavar='A,B', help='comma-separated node names: start only these')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='shut down cleanly after S seconds and exit 0 (demos, tests)')
    parser.add_argument('--sigint-timeout', type=float, default=5.0, metavar='S',
                        help='seconds to wait after SIGINT before SIGTERM (default 5)')
    parser.add_argument('--sigterm-timeout', type=float, default=5.0, metavar='S',
                        help='seconds to wait after SIGTERM before SIGKILL (default 5)')


def run(args: argparse.Namespace) -> int:
    try:
        nodes = graph.load_graph_file(args.graph) if args.graph else _product_graph(args.scene)
        if not args.graph and args.only is not None:
            nodes = graph.selectable(nodes)
        nodes = graph.select(nodes, None if args.only is None else args.only.split(','))
        params_files = [os.path.abspath(f) for f in args.params_file]
        for f in params_files:
            graph.check_params_file(f)
    except graph.GraphError as exc:
        print(f'knit up: {exc}', file=sys.stderr)
        return 2
    if not nodes:
        print('knit up: no nodes selected', file=sys.stderr)
        return 2
    problems = graph.unavailable(nodes)
    if problems:
        print('knit up: cannot start, some nodes are unavailable:', file=sys.stderr)
        for p in problems:
            print(f'  {p}', file=sys.stderr)
        print('  (build and source the workspace, or leave them out with --only)', file=sys.stderr)
        return 2
    scene = args.scene
    if scene is not None and os.path.exists(scene):
        scene = os.path.abspath(scene)  # nodes may run with another working directory later
    scene_params = None
    if not args.graph:
        # The product graph: the scene (or the embedded default) becomes each node's parameters, given first
        # so that the user's parameter files win.
        try:
            scene_params = _scene_params_file(scene)
        except ValueError as exc:
            print(f'knit up: {exc}', file=sys.stderr)
            return 2
        try:
            ports_params = _viewer_ports_file(nodes, params_files)
        except ValueError as exc:
            print(f'knit up: {exc}', file=sys.stderr)
            os.unlink(scene_params)
            return 2
        params_files = [scene_params] + ([ports_params] if ports_params else []) + params_files
        scene = None
    else:
        ports_params = None
    specs = graph.build_specs(nodes, params_files, scene)
    supervisor = Supervisor(specs, sigint_timeout=args.sigint_timeout, sigterm_timeout=args.sigterm_timeout,
                            duration=args.duration)
    try:
        return supervisor.run()
    finally:
        for f in (scene_params, ports_params):
            if f:
                os.unlink(f)


def _given_parameters(params_files, node: str) -> dict:
    """What the parameter files set for ``node`` ('/**' first, the node's own entry wins; later files win)."""
    import yaml

    out = {}
    for path in params_files:
        with open(path) as f:
            doc = yaml.safe_load(f) or {}
        for key in ('/**', node, '/' + node):
            out.update((doc.get(key) or {}).get('ros__parameters') or {})
    return out


def _viewer_ports_file(nodes, params_files):
    """Pick the rerun viewer's ports for this graph (see --help); a parameter file with them; None without rerun."""
    import tempfile

    import yaml
    from knit_bridge import ports

    if 'rerun' not in {n.name for n in nodes}:
        return None
    given = _given_parameters(params_files, 'rerun')
    domain = int(os.environ.get('ROS_DOMAIN_ID') or 0)
    grpc, web = ports.pick_ports(domain)
    chosen = {}
    for name, picked in (('grpc_port', grpc), ('web_port', web)):
        if name in given and int(given[name]) != 0:
            if given[name] != 0 and not ports.port_free(int(given[name])) and given.get('viewer', 'auto') != 'none':
                raise ValueError(f'rerun viewer port {ports.HOST}:{given[name]} ({name} in a parameter file) is in '
                                 f'use, probably by another graph\'s viewer; choose another port or leave {name} '
                                 f'out and knit up picks a free one')
            chosen[name] = int(given[name])
        else:
            chosen[name] = picked
    if given.get('viewer', 'auto') != 'none':
        print(f"knit up: rerun viewer ports on {ports.HOST}: gRPC {chosen['grpc_port']}, web {chosen['web_port']} "
              f'(ROS_DOMAIN_ID {domain})', flush=True)
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', prefix='knit-ports-', delete=False) as f:
        yaml.safe_dump({'rerun': {'ros__parameters': {k: v for k, v in chosen.items() if k not in given
                                                      or int(given[k]) != 0}}}, f)
    return f.name


def _product_graph(scene):
    """The default graph, or the machine graph for a scene that follows a machine (an unreadable scene is
    reported later, where its parameters are written)."""
    try:
        from knit_sim.scene import load_scene
        machine = load_scene(scene).machine
    except (ImportError, ValueError, OSError):
        machine = {}
    if machine:
        return graph.machine_graph(machine.get('source', 'virtual'))
    return list(graph.DEFAULT_GRAPH)


def _scene_params_file(scene):
    """Write the scene's per-node parameters as a ROS 2 parameter file; returns its path."""
    import tempfile

    import yaml
    from knit_sim.scene import load_scene, node_parameters

    loaded = load_scene(scene)
    print(f'knit up: scene {loaded.name} ({loaded.source})', flush=True)
    with tempfile.NamedTemporaryFile('w', suffix='.yaml', prefix='knit-scene-', delete=False) as f:
        yaml.safe_dump(node_parameters(loaded), f)
    return f.name
