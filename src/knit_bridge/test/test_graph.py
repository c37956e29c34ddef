"""Graph tests: record a synthetic run with the recorder and the Rerun bridge (subprocesses, stopped by
SIGTERM / SIGINT), replay it and compare every message byte for byte, read it with independent
readers, convert it with bag2rrd, recover a SIGKILLed bag, render the .rrd under Xvfb."""
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from bridge_testutil import rerun_cli
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rerun.chunk import RrdReader

import graphutil as gu
import synth
from knit_bridge.bag_reader import BagReader
from knit_bridge.bag_recover import salvage

N_YARNS, N_PTS = 20, [163, 163, 163, 20, 163]   # a 20x20 jersey swatch size (ragged on purpose)
N_FRAMES = 30
RATE_HZ = 30.0


class Ros:
    """An rclpy context of our own on a given domain, with an executor to spin test nodes."""

    def __init__(self, domain):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.nodes = []

    def add(self, node):
        self.ex.add_node(node)
        self.nodes.append(node)
        return node

    def spin(self, t):
        self.ex.spin_once(timeout_sec=t)

    def close(self):
        for n in self.nodes:
            self.ex.remove_node(n)
            n.destroy_node()
        self.ex.shutdown()
        rclpy.shutdown(context=self.ctx)


def _domain(k):
    return 20 + (os.getpid() * 7 + 40 + k) % 80


def rrd_rows(path):
    """{entity: non-static rows} of an .rrd (also readable while still being written)."""
    out = {}
    try:
        for c in RrdReader(str(path)).stream():
            if not c.is_static:
                out[str(c.entity_path)] = out.get(str(c.entity_path), 0) + c.num_rows
    except Exception:  # noqa: BLE001 - a file being written may end in a torn chunk
        pass
    return out


def bag_counts(mcap):
    if not Path(mcap).exists():
        return {}
    defs, msgs, _ = salvage(mcap)
    topic = {d.id: d.topic for d in defs if hasattr(d, 'topic')}
    out = {}
    for m in msgs:
        out[topic[m.channel_id]] = out.get(topic[m.channel_id], 0) + 1
    return out


@pytest.fixture(scope='module')
def live_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('live')
    domain = _domain(0)
    ros = Ros(domain)
    g = ros.add(gu.SyntheticGraph(ros.ctx))
    sent = {t: [] for t in gu.TOPICS}

    def pub(topic, msg):
        g.publish(topic, msg)
        sent[topic].append(msg)

    # latched topology published BEFORE the recorder and the bridge exist
    pub('/knit/topology', synth.topology())
    bag = tmp / 'bag'
    rrd = tmp / 'live.rrd'
    rec = gu.start('knit_bridge.recorder_node', ['--ros-args', '-p', f'bag_dir:={bag}',
                                                  '-p', 'flush_period:=0.2'], domain, tmp / 'rec.log')
    br = gu.start('knit_bridge.rerun_node', ['--ros-args', '-p', 'viewer:=none', '-p', f'rrd_path:={rrd}'],
                  domain, tmp / 'bridge.log')
    try:
        gu.poll(lambda: all(g.subscribers(t) >= (1 if t == '/clock' else 2) for t in gu.TOPICS),
                60, 'recorder and bridge subscriptions', spin=ros.spin)
        pub('/knit/rest_state', synth.rest_state(N_YARNS, N_PTS))
        pub('/knit/status', synth.status(message='pattern ok'))
        # topics are independent streams: let the rest state arrive before the first frame, as the
        # real graph does (the sim starts from it)
        gu.poll(lambda: rrd_rows(rrd).get('/world/rest/bonding_points') == 1, 60, 'rest state in the bridge',
                step=0.1, spin=ros.spin)
        for i in range(N_FRAMES):
            t = i / RATE_HZ
            pub('/clock', synth.clock(t))
            pub('/knit/yarn_state', synth.yarn_state(N_YARNS, N_PTS, t))
            pub('/knit/sim_diagnostics', synth.diagnostics(t, i))
            if i == N_FRAMES // 2:
                pub('/knit/status', synth.status(node='sim', level=1, message='slow', code='rtf'))
            ros.spin(1.0 / RATE_HZ)   # paces the output like the sim's output rate
        want = {t: len(v) for t, v in sent.items()}
        mcap = bag / 'bag_0.mcap'
        gu.poll(lambda: bag_counts(mcap) == want, 60, f'recorder to flush {want}', step=0.2)
        gu.poll(lambda: rrd_rows(rrd).get('/world/yarns') == N_FRAMES, 60, 'bridge to log all frames',
                step=0.2)
    finally:
        rc_rec = gu.stop(rec, signal.SIGTERM)
        rc_br = gu.stop(br, signal.SIGINT)
        ros.close()
    return {'tmp': tmp, 'bag': bag, 'rrd': rrd, 'sent': sent, 'rc': (rc_rec, rc_br),
            'logs': [(tmp / 'rec.log').read_text(), (tmp / 'bridge.log').read_text()]}


def test_recording_is_finalized_and_holds_every_message(live_run):
    assert live_run['rc'] == (0, 0), live_run['logs']
    bag, sent = live_run['bag'], live_run['sent']
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in meta['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in sent.items()}
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles'][0]
           for t in meta['topics_with_message_count']}
    assert qos['/knit/topology']['durability'] == 'transient_local'
    assert qos['/knit/yarn_state']['durability'] == 'volatile'
    assert qos['/knit/yarn_state']['reliability'] == 'reliable'
    from knit_bridge.msgtypes import deserialize
    with BagReader(bag) as r:
        got = {t: [] for t in sent}
        for m in r.messages():
            got[m.topic].append(deserialize(m.data, m.type))
            assert m.publish_time <= m.log_time
    # every published message (the latched one from before the recorder started included), in order
    assert got == sent


def recorded(bag):
    with BagReader(bag) as r:
        out = {t: [] for t in r.topics}
        for m in r.messages():
            out[m.topic].append(m.data)
    return out


def test_independent_readers_agree(live_run):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    bag, sent = live_run['bag'], live_run['sent']
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as ar:
        assert {c.topic: c.msgcount for c in ar.connections} == {t: len(v) for t, v in sent.items()}
        states, diags, clocks = [], [], []
        for c, _, raw in ar.messages():
            m = ar.deserialize(raw, c.msgtype)
            {'/knit/yarn_state': states, '/knit/sim_diagnostics': diags, '/clock': clocks}.get(
                c.topic, []).append(m)
    ref = synth.yarn_state(N_YARNS, N_PTS, 7 / RATE_HZ)
    np.testing.assert_array_equal(states[7].yarns.points, np.asarray(ref.yarns.points))
    np.testing.assert_array_equal(states[7].yarns.point_offsets, np.asarray(ref.yarns.point_offsets))
    assert states[7].sim_time == pytest.approx(7 / RATE_HZ)
    assert list(diags[3].effect_names) == synth.EFFECTS
    assert clocks[-1].clock.nanosec == synth.clock((N_FRAMES - 1) / RATE_HZ).clock.nanosec
    res = rerun_cli('mcap', 'check', '--full', bag / 'bag_0.mcap')
    assert res.returncode == 0, res.stdout + res.stderr
    for topic in sent:
        assert topic in res.stdout


def test_live_rrd_is_complete_with_expected_entities(live_run):
    res = rerun_cli('rrd', 'verify', live_run['rrd'])
    assert res.returncode == 0, res.stderr
    rows = rrd_rows(live_run['rrd'])
    assert rows['/world/yarns'] == N_FRAMES
    assert rows['/world/contacts'] == N_FRAMES
    assert rows['/stats/energy/stretch'] == N_FRAMES
    assert rows['/stats/residual/constraint'] == N_FRAMES
    assert rows['/world/rest/bonding_points'] == 1
    assert rows['/status'] == 2
    assert rows['/topology'] == 1


class Collector(Node):
    def __init__(self, ctx, topics):
        super().__init__('replay_checker', context=ctx)
        self.got = {t: [] for t in topics}
        self.subs = [self.create_subscription(c, t, lambda d, t=t: self.got[t].append(d), q, raw=True)
                     for t, (c, q) in gu.TOPICS.items() if t in topics]


def test_replay_republishes_every_message_byte_for_byte(live_run, tmp_path):
    domain = _domain(1)
    sent = recorded(live_run['bag'])
    ros = Ros(domain)
    col = ros.add(Collector(ros.ctx, list(sent)))
    player = gu.start('knit_bridge.replay', [str(live_run['bag']), '--rate', '3',
                                              '--wait-for-subscribers', '30'], domain, tmp_path / 'play.log')
    try:
        want = {t: len(v) for t, v in sent.items()}
        gu.poll(lambda: {t: len(v) for t, v in col.got.items()} == want, 60,
                f'replayed messages {want}', spin=ros.spin)
        assert player.wait(30) == 0, (tmp_path / 'play.log').read_text()
        for t in sent:
            assert [bytes(b) for b in col.got[t]] == sent[t], t
    finally:
        gu.stop(player)
        ros.close()


def test_replay_filter_offset_and_synthesized_clock(live_run, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    domain = _domain(2)
    sent = recorded(live_run['bag'])
    ros = Ros(domain)
    col = ros.add(Collector(ros.ctx, ['/knit/yarn_state', '/knit/topology']))
    clocks = []
    col.create_subscription(Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    with BagReader(live_run['bag']) as r:
        start, end = r.start_ns, r.end_ns
        ys = [m for m in r.messages(topics=['/knit/yarn_state'])]
    # start between two yarn states at least 20 us apart (two can reach the recorder within microseconds)
    k = next(i for i in range(10, len(ys)) if ys[i].log_time - ys[i - 1].log_time >= 20_000)
    offset = ((ys[k - 1].log_time + ys[k].log_time) / 2 - start) / 1e9
    player = gu.start('knit_bridge.replay', [str(live_run['bag']), '--topics', '/knit/yarn_state',
                                              '/knit/topology', '--start-offset', f'{offset:.6f}',
                                              '--clock', 'synth', '--wait-for-subscribers', '30'],
                      domain, tmp_path / 'play.log')
    try:
        gu.poll(lambda: player.poll() is not None, 60, 'player to finish', spin=ros.spin)
        assert player.returncode == 0, (tmp_path / 'play.log').read_text()
        gu.poll(lambda: len(col.got['/knit/yarn_state']) >= len(ys) - k, 20, 'yarn states', spin=ros.spin)
        assert [bytes(b) for b in col.got['/knit/yarn_state']] == sent['/knit/yarn_state'][k:]
        # the latched topology was before the offset and is still delivered (last earlier message)
        assert [bytes(b) for b in col.got['/knit/topology']] == sent['/knit/topology']
        assert clocks and all(start <= c <= end for c in clocks) and clocks == sorted(clocks)
        assert clocks[-1] == end
    finally:
        gu.stop(player)
        ros.close()


def test_bag2rrd_gives_the_same_visual_result(live_run, tmp_path):
    from knit_bridge import bag2rrd
    out = tmp_path / 'offline.rrd'
    assert bag2rrd.cli([str(live_run['bag']), '-o', str(out)]) == 0
    assert rerun_cli('rrd', 'verify', out).returncode == 0
    live, off = rrd_rows(live_run['rrd']), rrd_rows(out)
    assert live == off

    def strips(path):
        """{frame: (strips, radii, colors)} of /world/yarns, however the rows were chunked."""
        rows = {}
        for c in RrdReader(str(path)).stream():
            if str(c.entity_path) == '/world/yarns' and not c.is_static:
                b = c.to_record_batch()
                cols = {n.split(':')[-1]: b.column(n).to_pylist() for n in b.schema.names
                        if 'LineStrips3D:' in n}
                for i, f in enumerate(b.column('frame').to_pylist()):
                    rows[f] = tuple(cols[k][i] for k in ('strips', 'radii', 'colors'))
        return rows
    offline = strips(out)
    assert sorted(offline) == list(range(N_FRAMES))
    assert offline == strips(live_run['rrd'])
    shutil.copy(out, live_run['tmp'] / 'offline.rrd')


def test_screenshot_shows_yarns(live_run, tmp_path):
    if shutil.which('xvfb-run') is None:
        pytest.fail('xvfb-run is required for the screenshot test (Debian package xvfb)')
    from PIL import Image
    shot = tmp_path / 'shot.png'
    exe = str(Path(sys.executable).with_name('rerun'))
    # own viewer (--port auto: never stream into a viewer someone else runs), loopback only
    res = subprocess.run(['xvfb-run', '-a', exe, str(live_run['rrd']), '--port', 'auto', '--bind', '127.0.0.1',
                          '--screenshot-to', str(shot), '--window-size', '1024x700'],
                         capture_output=True, text=True, timeout=180)
    assert shot.exists(), res.stdout + res.stderr
    img = np.asarray(Image.open(shot).convert('RGB')).astype(int)
    h, w, _ = img.shape
    view = img[int(0.1 * h):int(0.7 * h), int(0.2 * w):int(0.5 * w)]   # the blueprint's 3D view
    sat = view.max(axis=2) - view.min(axis=2)
    colourful = int((sat > 60).sum())   # the viewer UI is grey; the yarns are coloured
    assert colourful > 0.02 * sat.size, f'only {colourful} coloured pixels in the 3D view of {shot}'
    keep = os.environ.get('KNIT_SCREENSHOT_DIR')
    if keep:
        shutil.copy(shot, Path(keep) / 'knit_bridge_screenshot.png')


def test_recorder_sigkill_leaves_recoverable_bag(tmp_path):
    from knit_bridge import bag_recover
    from knit_bridge.msgtypes import deserialize
    domain = _domain(3)
    ros = Ros(domain)
    g = ros.add(gu.SyntheticGraph(ros.ctx))
    bag = tmp_path / 'killed'
    rec = gu.start('knit_bridge.recorder_node', ['--ros-args', '-p', f'bag_dir:={bag}',
                                                  '-p', 'flush_period:=0.2', '-p', 'topics:=[/knit/yarn_state]'],
                   domain, tmp_path / 'rec.log')
    try:
        gu.poll(lambda: g.subscribers('/knit/yarn_state') >= 1, 60, 'recorder subscription', spin=ros.spin)
        sent = []
        for i in range(10):
            m = synth.yarn_state(4, 40, i * 0.1)
            g.publish('/knit/yarn_state', m)
            sent.append(m)
            ros.spin(0.02)
        mcap = bag / 'killed_0.mcap'
        gu.poll(lambda: bag_counts(mcap).get('/knit/yarn_state') == 10, 30, 'flushed messages', step=0.1)
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        gu.stop(rec)
        ros.close()
    assert not (bag / 'metadata.yaml').exists()
    assert rerun_cli('mcap', 'check', mcap).returncode != 0
    assert bag_recover.cli([str(bag)]) == 0
    with BagReader(bag) as r:
        assert list(r.topics) == ['/knit/yarn_state']
        assert [deserialize(m.data, m.type) for m in r.messages()] == sent
    assert rerun_cli('mcap', 'check', mcap).returncode == 0


def test_bridge_reports_bad_input_and_keeps_running(tmp_path):
    from rclpy.parameter import Parameter
    from knit_bridge.rerun_node import RerunBridgeNode
    from knit_interfaces.msg import Status
    domain = _domain(4)
    ros = Ros(domain)
    bridge = ros.add(RerunBridgeNode(context=ros.ctx, parameter_overrides=[
        Parameter('viewer', value='none'), Parameter('rrd_path', value=str(tmp_path / 'b.rrd'))]))
    g = ros.add(gu.SyntheticGraph(ros.ctx))
    verdicts = []
    g.create_subscription(Status, '/knit/status', lambda m: verdicts.append(m), gu.LATCHED)
    try:
        gu.poll(lambda: g.subscribers('/knit/yarn_state') >= 1, 30, 'bridge subscription', spin=ros.spin)
        bad = synth.yarn_state(3, 20, 0.0)
        pts = list(bad.yarns.points)
        pts[31] = float('nan')
        bad.yarns.points = pts
        g.publish('/knit/yarn_state', bad)
        gu.poll(lambda: any(v.node == bridge.get_name() for v in verdicts), 20, 'error status', spin=ros.spin)
        v = [v for v in verdicts if v.node == bridge.get_name()][-1]
        assert v.level == Status.ERROR and v.code == 'bad_input' and v.source == '/knit/yarn_state'
        assert 'non-finite control point 10 (yarn 0' in v.message
        g.publish('/knit/yarn_state', synth.yarn_state(3, 20, 0.1))
        gu.poll(lambda: bridge.logger.counts.get('/knit/yarn_state') == 1, 20, 'good frame logged',
                spin=ros.spin)
    finally:
        bridge.close()
        ros.close()
    assert rerun_cli('rrd', 'verify', tmp_path / 'b.rrd').returncode == 0
