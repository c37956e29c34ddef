"""Helpers for graph tests: a synthetic publisher node, subprocess runners, polling with deadlines."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

import synth
from knit_interfaces.msg import RestState, SimDiagnostics, Status, Topology, YarnState
from rosgraph_msgs.msg import Clock

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# /knit/status keeps a history: a burst of verdicts (an error and a warning in one tick) never squeezes one out.
STATUS_QOS = QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
TOPICS = {  # topic: (class, qos)
    '/knit/topology': (Topology, LATCHED),
    '/knit/rest_state': (RestState, LATCHED),
    '/knit/status': (Status, STATUS_QOS),
    '/knit/yarn_state': (YarnState, STREAM),
    '/knit/sim_diagnostics': (SimDiagnostics, STREAM),
    '/clock': (Clock, STREAM),
}


def poll(predicate, timeout: float, what: str, step: float = 0.05, spin=None):
    """Wait until predicate() is truthy; spin(step) (e.g. executor.spin_once) or sleep between tries."""
    deadline = time.monotonic() + timeout
    while True:
        v = predicate()
        if v:
            return v
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s waiting for {what}')
        if spin is not None:
            spin(step)
        else:
            time.sleep(step)


class SyntheticGraph(Node):
    """Publishes the knit graph's topics like the real pattern / rest-state / sim nodes would."""

    def __init__(self, context=None):
        super().__init__('synthetic_graph', context=context)
        self.pubs = {t: self.create_publisher(c, t, q) for t, (c, q) in TOPICS.items()}
        self.sent = {t: 0 for t in TOPICS}

    def publish(self, topic, msg):
        self.pubs[topic].publish(msg)
        self.sent[topic] += 1

    def subscribers(self, topic) -> int:
        return self.pubs[topic].get_subscription_count()


def env(domain_id: int) -> dict:
    e = dict(os.environ)
    e['ROS_DOMAIN_ID'] = str(domain_id)
    e['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    e['RERUN_ANALYTICS'] = '0'
    return e


def start(module: str, args: list[str], domain_id: int, log: Path) -> subprocess.Popen:
    f = open(log, 'wb')
    return subprocess.Popen([sys.executable, '-m', module] + args, env=env(domain_id),
                            stdout=f, stderr=subprocess.STDOUT)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout: float = 20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        raise AssertionError(f'{proc.args} did not exit within {timeout} s of {sig!r}')
