"""Every Python package's manifest (src/<pkg>/package.xml) declares exactly what its code imports.

The imports are read from the source (AST, function-level imports included), never by importing it:
- a package's modules (src/<pkg>/<pkg>/) give its run-time needs, which must equal its exec_depend + depend;
- its tests (src/<pkg>/test/) may also use test_depend entries, and every test_depend must be used by them.
An import name maps to a manifest key: a ROS package (rclpy, *_msgs, *_srvs, *_interfaces, knit_*) is its own
name; a Python library is its rosdep key in PYTHON_KEYS (Debian's python3-<name> where Debian packages it, the
rosdep pip convention python3-<pypi name>-pip where only PyPI has it). A string 'knit_x.module[:function]' in a
package's code, knit_x a package of src/, is a module it loads by name (importlib): an import of knit_x.
"""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'

PYTHON_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'serial': 'python3-serial',
    'PIL': 'python3-pil',
    'pytest': 'python3-pytest',
    'pyarrow': 'python3-pyarrow-pip',
    'mcap': 'python3-mcap-pip',
    'rerun': 'python3-rerun-sdk-pip',
    'rerun_cli': 'python3-rerun-sdk-pip',   # the viewer binary shipped in the rerun-sdk wheel
    'rosbags': 'python3-rosbags-pip',
}
ROS_NAME = re.compile(r'^(rclpy|rcl_interfaces|builtin_interfaces|knit_\w+|\w+_msgs|\w+_srvs)$')
MODULE_BY_NAME = re.compile(r'^(knit_[a-z_]+)\.[a-z_.]+(:\w+)?$')
# Message packages a package loads by type name ('pkg/msg/Type' -> importlib), not by an import statement.
LOADED_BY_TYPE_NAME = {
    # msgtypes.message_class: the recorded topics' types (knit_ros.topics.TYPES: MarkerArray, String), and
    # std_msgs/Header inside every knit_interfaces message it (de)serializes
    'knit_bridge': {'std_msgs', 'visualization_msgs'},
}


def python_packages():
    return sorted(p.parent.name for p in SRC.glob('*/setup.py'))


def imported_names(folder: Path) -> set:
    """Top-level names imported (absolute imports) or loaded by module-name strings in folder/**/*.py."""
    names = set()
    for f in sorted(folder.rglob('*.py')):
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names.add(node.module.split('.')[0])
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                m = MODULE_BY_NAME.match(node.value)
                if m and (SRC / m.group(1) / m.group(1)).is_dir():
                    names.add(m.group(1))
    return names


def manifest_keys(names: set, local: set, where: str) -> set:
    keys = set()
    for n in sorted(names - local):
        if n in sys.stdlib_module_names:
            continue
        if n in PYTHON_KEYS:
            keys.add(PYTHON_KEYS[n])
        elif ROS_NAME.match(n):
            keys.add(n)
        else:
            pytest.fail(f'{where} imports {n!r}: not stdlib, not a ROS package name; add its rosdep key to '
                        f'PYTHON_KEYS in {Path(__file__).name}')
    return keys


def declared(pkg: str) -> dict:
    root = ET.parse(SRC / pkg / 'package.xml').getroot()
    assert root.findtext('name') == pkg, f'src/{pkg}/package.xml names package {root.findtext("name")!r}'
    return {tag: {e.text.strip() for e in root.findall(tag)} for tag in ('depend', 'exec_depend', 'test_depend')}


@pytest.mark.parametrize('pkg', python_packages())
def test_exec_depends_are_exactly_what_the_package_imports(pkg):
    code = SRC / pkg / pkg
    uses = manifest_keys(imported_names(code), {pkg}, f'src/{pkg}/{pkg}') | LOADED_BY_TYPE_NAME.get(pkg, set())
    d = declared(pkg)
    have = d['depend'] | d['exec_depend']
    assert sorted(uses - have) == [], f'src/{pkg}/package.xml misses run-time dependencies'
    assert sorted(have - uses) == [], f'src/{pkg}/package.xml declares dependencies its code never imports'


@pytest.mark.parametrize('pkg', [p for p in python_packages() if (SRC / p / 'test').is_dir()])
def test_test_depends_cover_what_the_tests_import_and_nothing_more(pkg):
    tests = SRC / pkg / 'test'
    helpers = {f.stem for f in tests.rglob('*.py')}      # the tests' own modules (conftest, synth, ...)
    uses = manifest_keys(imported_names(tests), {pkg} | helpers, f'src/{pkg}/test')
    d = declared(pkg)
    run = d['depend'] | d['exec_depend']
    assert sorted(uses - run - d['test_depend']) == [], f'src/{pkg}/package.xml misses test dependencies'
    assert sorted(d['test_depend'] - uses) == [], f'src/{pkg}/package.xml declares test dependencies no test uses'
    assert sorted(d['test_depend'] & run) == [], f'src/{pkg}/package.xml declares these twice (exec and test)'


def test_every_package_without_tests_declares_no_test_dependencies():
    for pkg in python_packages():
        if not (SRC / pkg / 'test').is_dir():
            assert declared(pkg)['test_depend'] == set(), f'src/{pkg} has no test/ but declares test_depend'


def test_an_undeclared_import_is_reported(tmp_path):
    # the scan itself: an import inside a function and a module loaded by name both count
    (tmp_path / 'm.py').write_text("def f():\n    import scipy.sparse\n    return 'knit_sim.sim_node:main'\n")
    assert imported_names(tmp_path) == {'scipy', 'knit_sim'}
    assert manifest_keys({'scipy', 'knit_sim', 'os'}, set(), 'x') == {'python3-scipy', 'knit_sim'}
    with pytest.raises(pytest.fail.Exception, match="imports 'nonesuch'"):
        manifest_keys({'nonesuch'}, set(), 'x')


def test_package_graph_has_no_cycle_and_the_spline_leaf_stays_a_leaf():
    deps = {p: {d for d in declared(p)['depend'] | declared(p)['exec_depend'] if d.startswith('knit_')}
            for p in python_packages()}
    assert deps['knit_spline'] == set()
    assert 'knit_sim' not in deps['knit_geometry']        # building geometry does not load the simulator
    done, path = set(), []

    def visit(p):
        assert p not in path, f'package cycle: {" -> ".join(path[path.index(p):] + [p])}'
        if p in done:
            return
        path.append(p)
        for d in sorted(deps.get(p, ())):
            visit(d)
        path.pop()
        done.add(p)

    for p in sorted(deps):
        visit(p)
