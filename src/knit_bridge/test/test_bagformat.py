"""Pure tests (no ROS graph): message definitions, QoS/metadata YAML, bag write/read/recover."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from bridge_testutil import rerun_cli
from rclpy.serialization import serialize_message

import synth
from knit_bridge import bagformat, msgdefs
from knit_bridge.bag_reader import BagReader
from knit_bridge.bag_recover import recover, salvage
from knit_bridge.bag_writer import BagWriter

LATCHED = bagformat.qos_dict(history='keep_last', depth=1, reliability='reliable',
                             durability='transient_local')
STREAM = bagformat.qos_dict(history='keep_last', depth=10, reliability='reliable', durability='volatile')


def test_full_definition_has_every_dependency_once_root_first():
    text = msgdefs.full_definition('knit_interfaces/msg/YarnState')
    assert text.startswith(msgdefs.msg_text('knit_interfaces/msg/YarnState'))
    names = re.findall(r'^MSG: (\S+)$', text, flags=re.M)
    assert sorted(names) == sorted({'std_msgs/Header', 'builtin_interfaces/Time', 'knit_interfaces/YarnArray'})
    assert text.count('=' * 80) == 3
    rest = msgdefs.full_definition('knit_interfaces/RestState')
    assert set(re.findall(r'^MSG: (\S+)$', rest, flags=re.M)) == {
        'std_msgs/Header', 'builtin_interfaces/Time', 'knit_interfaces/YarnArray', 'knit_interfaces/Bindings'}


def test_nested_types_ignores_constants_and_primitives():
    text = 'uint8 OK=0\nstring node  # c\nHeader header\nfoo/Bar[] bars\nBaz[<=3] b\nfloat64[3] v\n'
    assert msgdefs.nested_types(text, 'pkg') == ['std_msgs/Header', 'foo/Bar', 'pkg/Baz']


def test_type_hash_from_json():
    h = msgdefs.type_hash('knit_interfaces/msg/Status')
    assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', h)
    assert h != msgdefs.type_hash('knit_interfaces/msg/Topology')
    with pytest.raises(FileNotFoundError):
        msgdefs.full_definition('knit_interfaces/msg/NoSuchType')


def test_qos_yaml_round_trip_and_enums():
    q = bagformat.qos_dict(history=1, depth=0, reliability=1, durability=1, deadline=(0, 0))
    assert q['history'] == 'keep_last' and q['reliability'] == 'reliable'
    assert q['durability'] == 'transient_local' and q['deadline'] == bagformat.INFINITE
    text = bagformat.qos_yaml([q, STREAM])
    assert isinstance(yaml.safe_load(text), list)
    assert bagformat.parse_qos(text) == [q, STREAM]
    assert bagformat.parse_qos(yaml.safe_load(text)) == [q, STREAM]


def test_adapt_request_and_offer_follow_rosbag2_rules():
    be = bagformat.qos_dict(reliability='best_effort', durability='transient_local')
    assert bagformat.adapt_request([LATCHED]) == {'reliability': 'reliable', 'durability': 'transient_local'}
    assert bagformat.adapt_request([LATCHED, be]) == {'reliability': 'best_effort',
                                                      'durability': 'transient_local'}
    assert bagformat.adapt_request([LATCHED, STREAM])['durability'] == 'volatile'
    o = bagformat.adapt_offer([bagformat.qos_dict(history='unknown', depth=0, durability='transient_local')])
    assert (o['history'], o['depth'], o['durability']) == ('keep_last', 1, 'transient_local')
    assert bagformat.adapt_offer([bagformat.qos_dict(depth=0)])['depth'] == 10


def test_plan_topic_waits_for_a_publisher_skips_what_it_cannot_record_and_asks_rosbag2s_qos():
    from types import SimpleNamespace as NS

    from knit_bridge.msgtypes import message_class
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    def plan(name, types, pubs, topics=(), regex=''):
        return bagformat.plan_topic(name, types, pubs, list(topics), regex, 7, message_class,
                                    msgdefs.normalize_type, msgdefs.type_hash)
    qos = QoSProfile(depth=3, reliability=ReliabilityPolicy.BEST_EFFORT)
    qos.liveliness_lease_duration = Duration(seconds=1)
    pub = NS(qos_profile=qos, topic_type_hash='')
    assert plan('/other', ['std_msgs/msg/String'], [pub]) is None            # not selected
    assert plan('/knit/status', ['knit_interfaces/msg/Status'], []) is None  # no publisher yet: QoS unknown
    assert 'has 2 types' in plan('/knit/x', ['std_msgs/msg/String', 'std_msgs/msg/Bool'], [pub])
    assert 'not importable' in plan('/knit/x', ['no_such_pkg/msg/Thing'], [pub])
    p = plan('/mine', ['std_msgs/String'], [pub], topics=['/mine'])
    assert p.type_name == 'std_msgs/msg/String' and p.offers[0]['reliability'] == 'best_effort'
    assert p.request == {'history': 'keep_last', 'depth': 7, 'reliability': 'best_effort', 'durability': 'volatile'}


def _write_bag(path: Path, n_frames=5):
    msgs = [('/knit/topology', synth.topology()), ('/knit/rest_state', synth.rest_state(3, [20, 40, 30]))]
    msgs += [('/knit/yarn_state', synth.yarn_state(3, [20, 40, 30], 0.1 * i)) for i in range(n_frames)]
    w = BagWriter(path, chunk_size=64 * 1024)
    w.add_topic('/knit/topology', 'knit_interfaces/msg/Topology', [LATCHED])
    w.add_topic('/knit/rest_state', 'knit_interfaces/msg/RestState', [LATCHED])
    w.add_topic('/knit/yarn_state', 'knit_interfaces/msg/YarnState', [STREAM])
    data = []
    for i, (t, m) in enumerate(msgs):
        b = serialize_message(m)
        w.write(t, b, 1_000_000_000 + i * 10_000_000, 1_000_000_000 + i * 10_000_000 - 1000)
        data.append((t, b))
    return w, data


def test_bag_round_trip_metadata_and_independent_readers(tmp_path):
    bag = tmp_path / 'b1'
    w, data = _write_bag(bag)
    w.close()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == len(data) and meta['relative_file_paths'] == ['b1_0.mcap']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts == {'/knit/topology': 1, '/knit/rest_state': 1, '/knit/yarn_state': 5}
    assert meta['duration']['nanoseconds'] == (len(data) - 1) * 10_000_000

    with BagReader(bag) as r:
        assert r.header.profile == 'ros2'
        assert r.topics['/knit/yarn_state'].offered_qos == [STREAM]
        assert r.topics['/knit/topology'].type_hash == msgdefs.type_hash('knit_interfaces/msg/Topology')
        got = [(m.topic, m.data) for m in r.messages()]
        assert got == data
        assert r.schema_text('knit_interfaces/msg/YarnState') == msgdefs.full_definition('knit_interfaces/msg/YarnState')

    # rosbags (independent pure-Python reader), directory mode: types from the schema text, QoS match
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        assert {c.topic: c.msgcount for c in ar.connections} == counts
        states = [ar.deserialize(raw, c.msgtype) for c, _, raw in ar.messages()
                  if c.topic == '/knit/yarn_state']
    assert len(states) == 5
    ref = synth.yarn_state(3, [20, 40, 30], 0.4)
    assert states[4].sim_time == pytest.approx(0.4)
    np.testing.assert_array_equal(states[4].yarns.points, np.asarray(ref.yarns.points))
    np.testing.assert_array_equal(states[4].yarns.point_offsets, [0, 20, 60, 90])

    # rerun's Rust MCAP reader
    res = rerun_cli('mcap', 'check', bag / 'b1_0.mcap')
    assert res.returncode == 0, res.stdout + res.stderr


def test_recover_after_kill_keeps_flushed_messages(tmp_path):
    bag = tmp_path / 'killed'
    w, data = _write_bag(bag, n_frames=6)
    w.flush()
    size_flushed = w.path.stat().st_size
    # simulate SIGKILL: copy the bytes on disk now (no summary, no footer, no metadata.yaml) plus a
    # torn partial record, as a half-written chunk would leave
    crashed = tmp_path / 'crashed'
    crashed.mkdir()
    raw = w.path.read_bytes()[:size_flushed]
    (crashed / 'crashed_0.mcap').write_bytes(raw + b'\x06' + b'\xff' * 20)
    w.close()
    with pytest.raises(ValueError, match='knit bag-recover'):
        BagReader(crashed)
    assert rerun_cli('mcap', 'check', crashed / 'crashed_0.mcap').returncode != 0
    _, msgs, complete = salvage(crashed / 'crashed_0.mcap')
    assert not complete and len(msgs) == len(data)
    r = recover(crashed)
    assert r['messages'] == len(data) and r['truncated']
    assert (crashed / 'crashed_0.mcap.broken').exists()
    with BagReader(crashed) as rd:
        assert [(m.topic, m.data) for m in rd.messages()] == data
    meta = yaml.safe_load((crashed / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['crashed_0.mcap'] and meta['message_count'] == len(data)
    assert rerun_cli('mcap', 'check', crashed / 'crashed_0.mcap').returncode == 0
    # to a new directory, leaving the original alone
    again = tmp_path / 'copy'
    shutil.copytree(crashed, again)
    out = recover(again / 'crashed_0.mcap', tmp_path / 'fixed')
    assert out['messages'] == len(data) and not out['truncated']


def test_writer_refuses_non_empty_dir_and_unknown_topic(tmp_path):
    (tmp_path / 'x').mkdir()
    (tmp_path / 'x' / 'f').write_text('')
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / 'x')
    w = BagWriter(tmp_path / 'y')
    with pytest.raises(KeyError):
        w.write('/nope', b'\x00\x01\x00\x00', 1)
    w.close()


def test_recorder_and_player_topic_selection():
    from knit_bridge.bagformat import select_topic
    from knit_bridge.replay import build_parser, select_topics
    assert select_topic('/knit/yarn_state', [], '') and select_topic('/clock', [], '')
    assert not select_topic('/rosout', [], '') and not select_topic('/parameter_events', [], '')
    assert select_topic('/a', ['/a'], '') and not select_topic('/knit/x', ['/a'], '')
    assert select_topic('/knit/x', ['/a'], '^/knit/') and not select_topic('/clockwork', [], '')
    names = ['/clock', '/knit/topology', '/knit/yarn_state']
    assert select_topics(names, ['/clock', '/knit/yarn_state'], '', 'clock') == ['/knit/yarn_state']
    assert select_topics(names, None, 'topo') == ['/knit/topology']
    a = build_parser().parse_args(['bag', '-r', '2', '--loop', '--start-offset', '1.5'])
    assert (a.rate, a.loop, a.start_offset, a.clock) == (2.0, True, 1.5, 'auto')


def test_recorder_requests_what_every_publisher_offers():
    from knit_bridge.bagformat import request_profile
    latched = bagformat.qos_dict(durability='transient_local')
    stream = bagformat.qos_dict(reliability='best_effort')
    assert request_profile([latched], 100) == {'history': 'keep_last', 'depth': 100, 'reliability': 'reliable',
                                               'durability': 'transient_local'}
    assert request_profile([latched, stream], 5) == {'history': 'keep_last', 'depth': 5,
                                                     'reliability': 'best_effort', 'durability': 'volatile'}


def test_cli_help_and_errors(tmp_path, capsys):
    from knit_bridge import bag2rrd, bag_recover, replay
    for cli in (bag2rrd.cli, replay.cli, bag_recover.cli):
        with pytest.raises(SystemExit) as e:
            cli(['--help'])
        assert e.value.code == 0
    assert 'knit bag2rrd' in capsys.readouterr().out
    assert bag2rrd.cli([str(tmp_path / 'missing'), '-o', str(tmp_path / 'o.rrd')]) == 1
    assert 'no bag at' in capsys.readouterr().err
