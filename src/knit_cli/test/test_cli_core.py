"""Pure tests of knit_cli (no processes, no ROS): graph files, argv building, parameter checks, dispatch."""
import pytest

from knit_cli import graph, main


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_graph_file_resolves_scripts_relative_to_itself(tmp_path):
    g = write(tmp_path, 'g.yaml', 'nodes:\n  - {name: a, script: tools/a.py, args: [-v, 2], oneshot: true}\n'
                                  '  - {name: b, module: pkg.b_node}\n')
    a, b = graph.load_graph_file(g)
    assert a == graph.GraphNode('a', script=str(tmp_path / 'tools/a.py'), args=('-v', '2'), oneshot=True)
    assert b.module == 'pkg.b_node' and not b.oneshot


@pytest.mark.parametrize('text, message', [
    ('nodes: []\n', "non-empty list 'nodes'"),
    ('nodes:\n  - {name: a}\n', "exactly one of 'module' or 'script'"),
    ('nodes:\n  - {name: a, module: m, script: s}\n', "exactly one of 'module' or 'script'"),
    ('nodes:\n  - {name: a, module: m, colour: red}\n', "unknown keys ['colour']"),
    ('nodes:\n  - {name: a, module: m}\n  - {name: a, module: n}\n', 'duplicate node names'),
    ('nodes: [\n', 'cannot read graph file'),
])
def test_bad_graph_files_say_what_is_wrong(tmp_path, text, message):
    with pytest.raises(graph.GraphError, match=None) as info:
        graph.load_graph_file(write(tmp_path, 'g.yaml', text))
    assert message in str(info.value)


def test_select_keeps_graph_order_and_rejects_unknown_names():
    assert [n.name for n in graph.select(graph.DEFAULT_GRAPH, ['sim', 'pattern'])] == ['pattern', 'sim']
    with pytest.raises(graph.GraphError, match='unknown node'):
        graph.select(graph.DEFAULT_GRAPH, ['pattern', 'simulator'])


def test_only_may_name_machine_nodes_under_any_scene():
    names = [n.name for n in graph.select(graph.selectable(graph.DEFAULT_GRAPH), ['virtual_machine', 'pattern'])]
    assert names == ['pattern', 'virtual_machine']
    machine = [n.name for n in graph.selectable(graph.machine_graph('virtual'))]
    assert machine[:6] == ['virtual_machine', 'machine_twin', 'rest_state', 'sim', 'rerun', 'recorder']
    assert sorted(machine) == sorted(set(machine)) and {'pattern', 'thin', 'ayab'} <= set(machine)


def test_params_file_check(tmp_path):
    graph.check_params_file(write(tmp_path, 'ok.yaml', 'pattern:\n  ros__parameters:\n    pattern_file: my.knit\n'
                                                      '/**:\n  ros__parameters:\n    use_sim_time: false\n'))
    with pytest.raises(graph.GraphError, match="entry 'pattern' needs a 'ros__parameters'"):
        graph.check_params_file(write(tmp_path, 'bad.yaml', 'pattern:\n  pattern_file: my.knit\n'))
    with pytest.raises(graph.GraphError, match='cannot read'):
        graph.check_params_file(str(tmp_path / 'missing.yaml'))


def test_scene_values_stay_strings_for_rcl():
    assert graph.ros_string('jersey_10x10') == 'jersey_10x10'
    assert graph.ros_string('/a/b c.yaml') == '/a/b c.yaml'
    assert graph.ros_string('12') == "'12'" and graph.ros_string('true') == "'true'"
    assert graph.ros_string("it's: odd") == "'it''s: odd'"


def test_module_node_argv_and_runner_contract():
    node = graph.GraphNode('sim', module='knit_sim.sim_node', args=('--x',))
    argv = graph.node_argv(node, ['/p.yaml'], 'jersey', python='/py')
    assert argv == ['/py', '-c', graph.RUNNER, 'knit_sim.sim_node', '--x', '--ros-args', '-r', '__node:=sim',
                    '--params-file', '/p.yaml', '-p', 'scene:=jersey']
    assert graph.node_argv(node, python='/py')[-1] == '__node:=sim'  # no scene, no params: nothing added


def test_runner_calls_main_with_ros_args_in_sys_argv(tmp_path, monkeypatch):
    (tmp_path / 'fake_node.py').write_text('import sys\ndef main():\n    return 0 if sys.argv[1:] == ["--ros-args"] else 5\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr('sys.argv', ['-c', 'fake_node', '--ros-args'])
    with pytest.raises(SystemExit) as info:
        exec(graph.RUNNER, {})
    assert info.value.code == 0


def test_default_env_respects_the_user_choice():
    assert graph.default_env({})['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert graph.default_env({'ROS_AUTOMATIC_DISCOVERY_RANGE': ''})['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert graph.default_env({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'})['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_a_broken_command_does_not_break_the_others(monkeypatch, capsys):
    monkeypatch.setattr(main, 'COMMANDS', dict(main.COMMANDS, broken=('knit_no_such_module', 'broken')))
    assert main.main(['broken']) == 2
    assert "command 'broken' is unavailable" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main.main(['up', '--help'])
    assert info.value.code == 0
    assert 'ros__parameters' in capsys.readouterr().out
    assert main.main(['nope']) == 2
    assert main.main([]) == 2 and 'commands:' in capsys.readouterr().out


def test_argv_style_command_gets_the_remaining_arguments(tmp_path, monkeypatch):
    (tmp_path / 'fake_cmd.py').write_text('def cli(argv):\n    return 40 + len(argv)\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(main, 'COMMANDS', {'fake': ('fake_cmd:cli', 'a fake command')})
    assert main.main(['fake', 'a', '--b']) == 42
