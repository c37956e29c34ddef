"""Oversized inputs against the graph's budgets: time from publish to the ERROR on /knit/status, and the
node's peak memory (VmHWM). Each node runs as its own process, as under `knit up`.

    tools/run.sh python bench/bench_limits.py [--points 10000000]

Prints one line per case: node, input, how long publish() took (serializing and handing the message to DDS,
in this process), seconds from its return to the verdict, node RSS before and peak (MB), the verdict.
"""
from __future__ import annotations

import argparse
import array
import os
import time

import numpy as np

from knit_interfaces.msg import RestState, Status, YarnState
from knit_ros.qos import LATCHED, REST_STATE, STATUS, STATUS_QOS, STREAM, YARN_STATE
from knit_ros.testing import Probe, start_node, stop_node


def _mem(pid, key):
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(key + ":")) / 1024


def _yarns(target, n):
    target.point_offsets = array.array("I", [0, n])
    target.points = array.array("d", bytes(24 * n))
    target.tension = array.array("d", [0.5])
    target.radius = array.array("d", [1e-4])
    target.linear_density = array.array("d", [1e-5])


def case(module, name, msg_type, topic, qos, n, extra=()):
    node = start_node(module, "-r", f"__node:={name}", *extra)
    probe = Probe(f"bench_{name}")
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(msg_type, topic, qos)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 60, f"{name} subscribing {topic}")
        time.sleep(2.0)  # let the node finish starting
        before = _mem(node.pid, "VmRSS")
        msg = msg_type()
        _yarns(msg.yarns, n)
        t0 = time.perf_counter()
        pub.publish(msg)
        t_pub = time.perf_counter() - t0  # serializing and handing 240 MB to DDS, in this process
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.node == name and s.level == Status.ERROR],
                             120, "verdict")[-1]
        dt = time.perf_counter() - t0
        peak = _mem(node.pid, "VmHWM")
        print(f"{name:6s} {topic:18s} {n:>11,} points: publish() {t_pub:.2f} s, verdict {dt - t_pub:.2f} s after it "
              f"returned, RSS {before:.0f} MB -> peak "
              f"{peak:.0f} MB; [{err.code}] {err.message[:150]}", flush=True)
    finally:
        probe.close()
        stop_node(node)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=10_000_000)
    a = ap.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", "97")
    case("knit_sim.sim_node", "sim", RestState, REST_STATE, LATCHED, a.points)
    case("knit_bridge.rerun_node", "rerun", YarnState, YARN_STATE, STREAM, a.points, ("-p", "viewer:=none"))


if __name__ == "__main__":
    main()
