"""Test helpers for node tests: a probe node that collects messages in its own context and thread."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


class Probe:
    """Own rclpy context (so each test's ROS_DOMAIN_ID applies), spun in a daemon thread."""

    def __init__(self, name: str = "probe"):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list] = {}
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        _spin(self.context, self.executor)

    def subscribe(self, msg_type, topic: str, qos, raw: bool = False):
        self.received.setdefault(topic, [])

        def cb(msg, topic=topic):
            with self._lock:
                self.received[topic].append(msg)
        self.node.create_subscription(msg_type, topic, cb, qos, raw=raw)

    def messages(self, topic: str) -> list:
        with self._lock:
            return list(self.received.get(topic, []))

    def wait_for(self, predicate, timeout: float, what: str = "condition"):
        """Poll predicate() until it returns a truthy value; AssertionError naming `what` after timeout s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(0.01)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def close(self):
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)
            self._thread.join(timeout=2.0)


def _spin(context, executor):
    while context.ok():
        try:
            executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - context shut down under us
            break


class InProcessNode:
    """One of our node classes run in this process, in its own context, spun by its own executor thread, so a
    test can reach into it (hold a parse on an Event, count calls). ``params``: parameter overrides."""

    def __init__(self, node_class, **params):
        from rclpy.parameter import Parameter

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = node_class(context=self.context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=_spin, args=(self.context, self.executor), daemon=True)
        self._thread.start()

    def close(self):
        close = getattr(self.node, "close", None)
        if close:
            close()
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)


def start_node(module: str, *ros_args: str, env=None) -> subprocess.Popen:
    """Run `python -m module --ros-args ...` as its own process (as `knit up` does)."""
    cmd = [sys.executable, "-m", module, "--ros-args", *ros_args]
    return subprocess.Popen(cmd, env=env or dict(os.environ, PYTHONUNBUFFERED="1"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_node(proc: subprocess.Popen, timeout: float = 10.0) -> str:
    """SIGINT, wait, then kill; returns the node's output."""
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            out, _ = proc.communicate(timeout=timeout)
            return out
        except subprocess.TimeoutExpired:
            proc.kill()
    out, _ = proc.communicate(timeout=timeout)
    return out
