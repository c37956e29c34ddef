"""ROS 2 message definitions for MCAP schemas (ros2msg) and type hashes. No rclpy.

rosbag2 stores the complete definition of a type as its schema: the root .msg text, then for every
nested type (depth-first, each once) ``"\\n" + "=" * 80 + "\\n" + "MSG: pkg/Type\\n" + text``.
The .msg/.json files are found under ``<prefix>/share/<pkg>/msg/`` for each ament prefix, the prefix
the package's Python module was installed into, and sys.prefix.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import sys
from functools import lru_cache
from pathlib import Path

PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration',
})
SEPARATOR = '\n' + '=' * 80 + '\n'


def split_type(type_name: str) -> tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a ROS message type name: {type_name!r} (want 'pkg/msg/Type')")


def _prefixes(pkg: str) -> list[Path]:
    out = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    try:
        spec = importlib.util.find_spec(pkg)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/<pkg>/__init__.py
        out.append(Path(spec.origin).resolve().parents[4])
        out.append(Path(spec.origin).parents[4])
    out.append(Path(sys.prefix))
    return out


@lru_cache(maxsize=None)
def find_interface_file(pkg: str, name: str, suffix: str) -> Path:
    """Path of <prefix>/share/<pkg>/msg/<name><suffix> (suffix '.msg' or '.json')."""
    tried = []
    for prefix in _prefixes(pkg):
        p = prefix / 'share' / pkg / 'msg' / f'{name}{suffix}'
        if p.is_file():
            return p
        tried.append(str(p))
    raise FileNotFoundError(f'message definition {pkg}/msg/{name}{suffix} not found; tried {tried}')


def msg_text(type_name: str) -> str:
    pkg, name = split_type(type_name)
    return find_interface_file(pkg, name, '.msg').read_text()


_FIELD_TYPE = re.compile(r'^\s*([A-Za-z][\w/]*)')


def nested_types(text: str, pkg: str) -> list[str]:
    """Nested message types used by the fields of a .msg text, as 'pkg/Type', in order of appearance."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            continue
        rest = line.split(None, 1)[1]
        if '=' in rest and rest.split('=', 1)[0].strip().isidentifier():  # constant "TYPE NAME=value"
            continue
        m = _FIELD_TYPE.match(tokens[0])
        if not m:
            continue
        base = re.split(r'[\[<]', m.group(1))[0]
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            out.append('std_msgs/Header')
        elif '/' in base:
            p, n = split_type(base)
            out.append(f'{p}/{n}')
        else:
            out.append(f'{pkg}/{base}')
    return out


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The rosbag2 'ros2msg' schema text of a type: root text plus every dependency once."""
    pkg, name = split_type(type_name)
    root = msg_text(f'{pkg}/{name}')
    seen: set[str] = {f'{pkg}/{name}'}
    parts = [root]

    def visit(text: str, owner_pkg: str) -> None:
        for dep in nested_types(text, owner_pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dtext = msg_text(dep)
            parts.append(SEPARATOR + f'MSG: {dep}\n' + dtext)
            visit(dtext, split_type(dep)[0])

    visit(root, pkg)
    return ''.join(parts)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01_... hash of a type from its .json type description ('' if unavailable)."""
    pkg, name = split_type(type_name)
    try:
        data = json.loads(find_interface_file(pkg, name, '.json').read_text())
    except (FileNotFoundError, ValueError):
        return ''
    want = f'{pkg}/msg/{name}'
    for h in data.get('type_hashes', []):
        if h.get('type_name') == want:
            return h.get('hash_string', '')
    return ''


def normalize_type(type_name: str) -> str:
    """Any accepted spelling -> 'pkg/msg/Type'."""
    pkg, name = split_type(type_name)
    return f'{pkg}/msg/{name}'
