"""Pattern edit -> first new topology / rest state / yarn state, through the live graph (3 processes).

Usage: tools/run.sh python bench/bench_edit_latency.py [--edits 4] [--size 20]
Prints per-stage latencies (median over edits) and their ratio to the in-process library time of the same work
(parse + rest state + model build), measured in the same run as the baseline.
"""
import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import knit_geometry as kg
import knit_topology as kt
from knit_interfaces.msg import RestState, Topology, YarnState
from knit_ros.qos import LATCHED, REST_STATE, STREAM, TOPOLOGY, YARN_STATE
from knit_ros.testing import Probe
from knit_sim.rest_input import RestInput, build_model
from knit_sim.scene import load_scene, parse_scene


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--edits", type=int, default=4)
    ap.add_argument("--size", type=int, default=20, help="swatch is SIZE needles x SIZE (or SIZE+1) rows")
    args = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    tmp = tempfile.mkdtemp(prefix="knit-bench-")
    pattern = os.path.join(tmp, "swatch.knit")
    texts = [("g" * args.size + "\n") * (args.size + k % 2) for k in range(args.edits + 1)]
    with open(pattern, "w") as f:
        f.write(texts[0])
    base = open(load_scene("hanging_swatch").source).read()
    scene_text = base.replace("tying: jersey20", f"file: {pattern}")
    scene_path = os.path.join(tmp, "scene.yaml")
    with open(scene_path, "w") as f:
        f.write(scene_text)

    # Baseline: the same work in-process.
    scene = parse_scene(scene_text)
    t0 = time.perf_counter()
    topo = kt.parse(texts[1])
    rest = kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry))
    build_model(RestInput.from_fields(kg.to_fields(rest)), scene)
    baseline = time.perf_counter() - t0

    graph = subprocess.Popen([sys.executable, "-m", "knit_cli", "up", scene_path, "--only", "pattern,rest_state,sim"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    probe = Probe("bench")
    stages = {"topology": [], "rest_state": [], "yarn_state": []}
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.subscribe(RestState, REST_STATE, LATCHED)
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        probe.wait_for(lambda: probe.messages(YARN_STATE) and probe.messages(REST_STATE) and probe.messages(TOPOLOGY),
                       120, "first topology, rest state and yarn state")
        arrival = {}
        for topic in (TOPOLOGY, REST_STATE, YARN_STATE):  # record arrival times of every message
            probe.node.create_subscription({TOPOLOGY: Topology, REST_STATE: RestState, YARN_STATE: YarnState}[topic],
                                           topic, lambda m, t=topic: arrival.setdefault((t, _gen(t, m)),
                                                                                        time.perf_counter()),
                                           LATCHED if topic != YARN_STATE else STREAM)
        for k in range(1, args.edits + 1):
            gen_topo = max(m.generation for m in probe.messages(TOPOLOGY)) + 1
            gen_rest = max(m.generation for m in probe.messages(REST_STATE)) + 1
            tmpf = pattern + ".tmp"
            with open(tmpf, "w") as f:
                f.write(texts[k])
            t_save = time.perf_counter()
            os.replace(tmpf, pattern)
            probe.wait_for(lambda: (YARN_STATE, gen_rest) in arrival, 120, f"yarn state of edit {k}")
            stages["topology"].append(arrival[(TOPOLOGY, gen_topo)] - t_save)
            stages["rest_state"].append(arrival[(REST_STATE, gen_rest)] - t_save)
            stages["yarn_state"].append(arrival[(YARN_STATE, gen_rest)] - t_save)
            print(f"edit {k}: " + ", ".join(f"{s} {v[-1] * 1e3:.0f} ms" for s, v in stages.items()), flush=True)
    finally:
        probe.close()
        graph.send_signal(signal.SIGINT)
        graph.wait(60)
    print(f"\n{args.size}x{args.size} jersey, {args.edits} edits (median); baseline = in-process parse + rest state "
          f"+ model build = {baseline * 1e3:.0f} ms")
    for s, v in stages.items():
        med = statistics.median(v)
        print(f"  save -> first new {s:<10} {med * 1e3:7.0f} ms   ({med / baseline:.2f} x baseline)")


def _gen(topic, msg):
    return msg.rest_generation if topic == YARN_STATE else msg.generation


if __name__ == "__main__":
    main()
