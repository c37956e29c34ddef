"""The card's graph end to end: `knit up SCENE` starts pattern, rest-state and sim nodes as separate processes;
editing the pattern file while they run yields yarn states of the new pattern, with finite energies."""
import signal

import numpy as np

from knit_interfaces.msg import SimDiagnostics, YarnState
from knit_ros.qos import SIM_DIAGNOSTICS, STREAM, YARN_STATE
from knit_ros.testing import Probe

SCENE = """
name: e2e
pattern: {{file: {pattern}}}
geometry: {{yarn_mode: continuous}}
material: {{EA: 20.0, EI: 5.0e-8}}
effects:
  - gravity: {{g: [0.0, -9.81, 0.0]}}
  - stretching
  - bending
  - damping: {{relaxation_time: 1.0e-3}}
  - bindings
  - pins: {{select: top_row}}
integrator: {{name: implicit_euler, dt: 0.01}}
run: {{duration: 0, output_rate: 20.0, real_time_factor: 0}}
"""


def test_edit_pattern_while_the_graph_runs(tmp_path, knit_up):
    pattern = tmp_path / "swatch.knit"
    pattern.write_text("gggg\n" * 4)
    scene = tmp_path / "e2e.yaml"
    scene.write_text(SCENE.format(pattern=pattern.name))
    graph = knit_up(str(scene), "--only", "pattern,rest_state,sim")
    probe = Probe()
    try:
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        probe.subscribe(SimDiagnostics, SIM_DIAGNOSTICS, STREAM)
        first = probe.wait_for(lambda: probe.messages(YARN_STATE), 90, "first yarn state")[-1]
        n_first = len(first.yarns.points) // 3
        gen = first.rest_generation

        tmp = pattern.with_suffix(".tmp")
        tmp.write_text("ggggg\n" * 6)
        tmp.replace(pattern)
        new = probe.wait_for(lambda: [m for m in probe.messages(YARN_STATE) if m.rest_generation > gen], 60,
                             "yarn states of the edited pattern")
        n_new = len(new[-1].yarns.points) // 3
        assert n_new > n_first  # 5 x 6 stitches instead of 4 x 4
        probe.wait_for(lambda: len([m for m in probe.messages(YARN_STATE) if m.rest_generation > gen]) >= 3, 60,
                       "the new fabric simulating")
        for m in probe.messages(YARN_STATE):
            assert np.isfinite(np.frombuffer(m.yarns.points, np.float64)).all()
        diags = probe.messages(SIM_DIAGNOSTICS)
        assert diags and all(np.isfinite(d.effect_energy).all() and np.isfinite(d.kinetic_energy) for d in diags)
        assert graph.proc.poll() is None, "\n".join(graph.seen)
    finally:
        probe.close()
    graph.proc.send_signal(signal.SIGINT)
    rc, out = graph.finish()
    assert rc == 0, out
    assert "[sim]" in out and "[pattern]" in out and "[rest_state]" in out


def test_record_the_whole_graph(tmp_path, knit_up):
    """The product graph records itself: a bag others can read and an .rrd that verifies."""
    import subprocess
    import sys

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    pattern = tmp_path / "swatch.knit"
    pattern.write_text("gggg\n" * 4)
    scene = tmp_path / "e2e.yaml"
    scene.write_text(SCENE.format(pattern=pattern.name))
    bag, rrd = tmp_path / "bag", tmp_path / "run.rrd"
    params = tmp_path / "params.yaml"
    params.write_text(f"rerun:\n  ros__parameters:\n    viewer: none\n    rrd_path: {rrd}\n"
                      f"recorder:\n  ros__parameters:\n    bag_dir: {bag}\n")
    graph = knit_up(str(scene), "--params-file", str(params))
    graph.wait_for(1, "recording /knit/yarn_state", timeout=90)
    # latched: recorded once the recorder subscribes (it looks every 0.25 s; CI once stopped first); /clock: the
    # count below needs the recorder on it before the probe counts yarn states (a loaded CI once had 8 of 10)
    for topic in ("/knit/topology", "/knit/rest_state", "/clock"):
        graph.wait_for(1, f"recording {topic} ", timeout=90)
    graph.wait_for(1, "[sim] ", timeout=90)
    probe = Probe()
    try:  # wait until yarn states flow, then let a few more be recorded
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        probe.wait_for(lambda: len(probe.messages(YARN_STATE)) >= 10, 90, "10 yarn states")
    finally:
        probe.close()
    graph.proc.send_signal(signal.SIGINT)
    rc, out = graph.finish(timeout=60)
    assert rc == 0, out

    counts, states = {}, []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        for conn, _, raw in reader.messages():
            if conn.topic == "/knit/yarn_state":
                states.append(reader.deserialize(raw, conn.msgtype))
            elif conn.topic == "/knit/topology":
                topo = reader.deserialize(raw, conn.msgtype)
    assert counts["/knit/topology"] == 1 and counts["/knit/rest_state"] == 1 and counts["/clock"] >= 10
    assert len(states) >= 10 and all(np.isfinite(s.yarns.points).all() for s in states)
    assert [s.sim_time for s in states] == sorted(s.sim_time for s in states)
    assert topo.pattern_text == "gggg\n" * 4 and len(topo.loop_row) == 16
    rerun = str(__import__("pathlib").Path(sys.executable).with_name("rerun"))
    verify = subprocess.run([rerun, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stdout + verify.stderr
