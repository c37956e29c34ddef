"""Split bags (rosbag2's max_bag_size / max_bag_duration): every file finalized, metadata.yaml lists them all,
our reader and rosbags read the whole session."""
import pytest
import yaml
from rclpy.serialization import serialize_message

import synth
from knit_bridge import bagformat
from knit_bridge.bag_reader import BagReader
from knit_bridge.bag_writer import BagWriter

LATCHED = bagformat.qos_dict(depth=1, durability='transient_local')
STREAM = bagformat.qos_dict(depth=10)


def _write(path, n, **split):
    w = BagWriter(path, chunk_size=16 * 1024, **split)
    w.add_topic('/knit/rest_state', 'knit_interfaces/msg/RestState', [LATCHED])
    w.add_topic('/knit/yarn_state', 'knit_interfaces/msg/YarnState', [STREAM])
    data = [('/knit/rest_state', serialize_message(synth.rest_state(3, [20, 40, 30])))]
    data += [('/knit/yarn_state', serialize_message(synth.yarn_state(3, [20, 40, 30], 0.1 * i))) for i in range(n)]
    for i, (t, b) in enumerate(data):
        w.write(t, b, 1_000_000_000 + i * 10_000_000)
    w.close()
    return data


def _meta(bag):
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_split_by_size(tmp_path):
    bag = tmp_path / 'big'
    one = len(serialize_message(synth.yarn_state(3, [20, 40, 30], 0.0)))
    data = _write(bag, 40, max_bag_size=10 * one)
    meta = _meta(bag)
    files = sorted(p.name for p in bag.glob('*.mcap'))
    assert len(files) >= 4 and meta['relative_file_paths'] == [f'big_{i}.mcap' for i in range(len(files))]
    assert [f['path'] for f in meta['files']] == meta['relative_file_paths']
    assert sum(f['message_count'] for f in meta['files']) == meta['message_count'] == len(data)
    for f in meta['files'][:-1]:
        assert (bag / f['path']).stat().st_size < 10 * one + 16 * 1024 + 4096  # the limit + a chunk + summary
        assert f['message_count'] <= 10
    with BagReader(bag) as r:
        assert [(m.topic, m.data) for m in r.messages()] == data
        assert r.topics['/knit/yarn_state'].message_count == 40
        assert r.end_ns - r.start_ns == 40 * 10_000_000
    for f in meta['relative_file_paths']:  # each file is a finalized bag of its own
        with BagReader(bag / f) as r:
            assert sum(t.message_count for t in r.topics.values()) >= 1

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        got = [(c.topic, bytes(raw)) for c, _, raw in ar.messages()]
    assert got == data


def test_split_by_duration(tmp_path):
    bag = tmp_path / 'long'
    data = _write(bag, 29, max_bag_duration=0.05)  # a message every 10 ms: 5 per file
    meta = _meta(bag)
    assert [f['message_count'] for f in meta['files']] == [5] * 6
    assert all(f['duration']['nanoseconds'] == 40_000_000 for f in meta['files'])
    with BagReader(bag) as r:
        assert [m.data for m in r.messages(topics=['/knit/yarn_state'])] == [b for _, b in data[1:]]


def test_split_options_are_checked(tmp_path):
    with pytest.raises(ValueError, match='max_bag_size'):
        BagWriter(tmp_path / 'x', max_bag_size=-1)


def test_recover_a_split_bag_whose_recorder_was_killed(tmp_path):
    from knit_bridge.bag_recover import recover
    bag = tmp_path / 'killed'
    w = BagWriter(bag, chunk_size=4 * 1024, max_bag_duration=0.05)
    w.add_topic('/knit/yarn_state', 'knit_interfaces/msg/YarnState', [STREAM])
    data = [serialize_message(synth.yarn_state(1, [20], 0.1 * i)) for i in range(12)]
    for i, b in enumerate(data):
        w.write('/knit/yarn_state', b, 1_000_000_000 + i * 10_000_000)
    w.flush()  # then SIGKILL: the last file has no summary, there is no metadata.yaml
    assert len(list(bag.glob('*.mcap'))) == 3 and not (bag / 'metadata.yaml').exists()
    r = recover(bag)
    assert r['messages'] == 12
    with BagReader(bag) as rd:
        assert [m.data for m in rd.messages()] == data
