"""The node graph: which node runs which Python entry point, and how its command line is built.

Pure (no rclpy). A node is started as its own interpreter: ``python -c RUNNER <module> --ros-args
-r __node:=<name> [--params-file F ...] [-p scene:=S]``; RUNNER imports the module and calls its ``main()``,
so node modules need no ``if __name__ == '__main__'`` guard.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import os
import sys
from typing import Iterable, List, Mapping, MutableMapping, Optional, Sequence

import yaml

from .launcher import NodeSpec

# sys.argv[1] is the module; after the pop, main() (and rclpy.init(args=None)) sees only the ROS args.
RUNNER = ('import importlib, sys; m = sys.argv.pop(1); sys.argv[0] = m; '
          'sys.exit(importlib.import_module(m).main())')


@dataclasses.dataclass(frozen=True)
class GraphNode:
    name: str
    module: Optional[str] = None  # Python module with main(); exactly one of module / script
    script: Optional[str] = None  # path to a Python script (tests, user graphs)
    args: Sequence[str] = ()      # extra arguments, placed before --ros-args
    oneshot: bool = False         # allowed to exit 0 on its own


# The product's default graph, in start order.
DEFAULT_GRAPH: List[GraphNode] = [
    GraphNode('pattern', module='knit_topology.pattern_node'),
    GraphNode('rest_state', module='knit_geometry.rest_state_node'),
    GraphNode('sim', module='knit_sim.sim_node'),
    GraphNode('rerun', module='knit_bridge.rerun_node'),
    GraphNode('recorder', module='knit_bridge.recorder_node'),
]

# Nodes that only start when named with --only (deployment helpers, e.g. for a graph split over hosts).
OPTIONAL_NODES: List[GraphNode] = [
    GraphNode('thin', module='knit_bridge.thin_node'),  # /knit/yarn_state_thin for viewers on slow links
]


# A scene with a `machine:` section follows a knitting machine: the machine node and the twin take the pattern
# node's place (knit_machine); the rest of the graph is the same.
MACHINE_NODES = {
    'virtual': GraphNode('virtual_machine', module='knit_machine.virtual_machine_node'),
    'ayab': GraphNode('ayab', module='knit_machine.ayab_node'),
}


MACHINE_TWIN = GraphNode('machine_twin', module='knit_machine.machine_twin_node')


def machine_graph(source: str = 'virtual') -> List[GraphNode]:
    return [MACHINE_NODES[source], MACHINE_TWIN] + [n for n in DEFAULT_GRAPH if n.name != 'pattern']


def selectable(nodes: Sequence[GraphNode]) -> List[GraphNode]:
    """What --only may name: the scene's graph, then every other node the product has (the deployment helpers,
    and the machine nodes under any scene, e.g. a virtual machine beside the pattern node on a machine-side host)."""
    out = list(nodes)
    for n in OPTIONAL_NODES + list(MACHINE_NODES.values()) + [MACHINE_TWIN] + DEFAULT_GRAPH:
        if n.name not in {m.name for m in out}:
            out.append(n)
    return out


class GraphError(ValueError):
    """A graph or parameter file the user gave is not usable; the message says why."""


def load_graph_file(path: str) -> List[GraphNode]:
    """Read ``nodes: [{name, module | script, args, oneshot}]``; scripts are relative to the file."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f'cannot read graph file {path}: {exc}') from exc
    if not isinstance(doc, dict) or not isinstance(doc.get('nodes'), list) or not doc['nodes']:
        raise GraphError(f"graph file {path}: expected a mapping with a non-empty list 'nodes'")
    base = os.path.dirname(os.path.abspath(path))
    nodes = []
    for i, entry in enumerate(doc['nodes']):
        where = f'graph file {path}, nodes[{i}]'
        if not isinstance(entry, dict) or not isinstance(entry.get('name'), str):
            raise GraphError(f"{where}: expected a mapping with a string 'name'")
        unknown = set(entry) - {'name', 'module', 'script', 'args', 'oneshot'}
        if unknown:
            raise GraphError(f'{where}: unknown keys {sorted(unknown)}')
        if ('module' in entry) == ('script' in entry):
            raise GraphError(f"{where}: give exactly one of 'module' or 'script'")
        args = entry.get('args', [])
        if not isinstance(args, list):
            raise GraphError(f"{where}: 'args' must be a list")
        script = entry.get('script')
        if script is not None:
            script = os.path.join(base, script)
        nodes.append(GraphNode(entry['name'], module=entry.get('module'), script=script,
                               args=tuple(str(a) for a in args), oneshot=bool(entry.get('oneshot', False))))
    names = [n.name for n in nodes]
    if len(set(names)) != len(names):
        raise GraphError(f'graph file {path}: duplicate node names {names}')
    return nodes


def select(nodes: Sequence[GraphNode], only: Optional[Iterable[str]]) -> List[GraphNode]:
    """Keep the nodes named in ``only`` (graph order); None keeps all."""
    if only is None:
        return list(nodes)
    wanted = [n for n in only if n]
    known = {n.name for n in nodes}
    unknown = [n for n in wanted if n not in known]
    if unknown:
        raise GraphError(f"unknown node(s) {', '.join(unknown)}; the graph has: {', '.join(sorted(known))}")
    return [n for n in nodes if n.name in wanted]


def unavailable(nodes: Sequence[GraphNode]) -> List[str]:
    """One line per node whose module or script cannot be found (checked in this interpreter)."""
    problems = []
    for n in nodes:
        if n.script is not None:
            if not os.path.isfile(n.script):
                problems.append(f"node '{n.name}': script {n.script} does not exist")
            continue
        try:
            found = importlib.util.find_spec(n.module) is not None
            reason = 'not found'
        except (ImportError, ValueError) as exc:  # a missing parent package raises
            found, reason = False, str(exc)
        except Exception as exc:  # the parent package's __init__ itself is broken
            found, reason = False, f'{type(exc).__name__}: {exc}'
        if not found:
            problems.append(f"node '{n.name}': module {n.module} is not importable ({reason})")
    return problems


def check_params_file(path: str) -> None:
    """Fail early with a clear message instead of letting every node die in rcl's YAML parser."""
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise GraphError(f'cannot read parameter file {path}: {exc}') from exc
    if not isinstance(doc, dict):
        raise GraphError(f'parameter file {path}: expected a mapping of node name -> ros__parameters')
    for key, value in doc.items():
        if not isinstance(value, dict) or 'ros__parameters' not in value:
            raise GraphError(f"parameter file {path}: entry '{key}' needs a 'ros__parameters' mapping "
                             f'(see knit up --help)')


def default_env(environ: Mapping[str, str]) -> dict:
    """The children's environment: the caller's, with safe defaults where the user set nothing."""
    env = dict(environ)
    if not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # nothing leaves the machine unless asked
    env.setdefault('PYTHONUNBUFFERED', '1')  # lines reach the prefixer as they are printed
    return env


def ros_string(value: str) -> str:
    """Quote a ``-p`` value when needed: rcl parses it as YAML, and a scene named '1' must stay a string."""
    try:
        plain = isinstance(yaml.safe_load(value), str)
    except yaml.YAMLError:
        plain = False
    return value if plain else "'" + value.replace("'", "''") + "'"


def node_argv(node: GraphNode, params_files: Sequence[str] = (), scene: Optional[str] = None,
              python: str = sys.executable) -> List[str]:
    if node.script is not None:
        argv = [python, node.script]
    else:
        argv = [python, '-c', RUNNER, node.module]
    argv += list(node.args)
    argv += ['--ros-args', '-r', f'__node:={node.name}']
    for f in params_files:
        argv += ['--params-file', f]
    if scene is not None:
        argv += ['-p', f'scene:={ros_string(scene)}']
    return argv


def build_specs(nodes: Sequence[GraphNode], params_files: Sequence[str] = (), scene: Optional[str] = None,
                env: Optional[MutableMapping[str, str]] = None, python: str = sys.executable) -> List[NodeSpec]:
    env = default_env(os.environ if env is None else env)
    return [NodeSpec(n.name, node_argv(n, params_files, scene, python), env=env, oneshot=n.oneshot)
            for n in nodes]
