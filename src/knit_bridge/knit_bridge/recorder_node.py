"""Recorder node: raw (serialized) subscriptions -> rosbag2-compatible MCAP bag.

    python -m knit_bridge.recorder_node --ros-args -p bag_dir:=bags/run1 [-p topics:="['/knit/yarn_state']"]
        [-p topic_regex:='^/knit/'] [-p flush_period:=1.0] [-p chunk_size:=262144]
        [-p max_bag_size:=0] [-p max_bag_duration:=0.0] [-p max_message_bytes:=268435456]

Topics are discovered every ``discovery_period`` s; a topic is subscribed once it has a publisher,
with the QoS rosbag2 would request (reliable / transient_local only if every publisher offers it),
so latched topics published before the recorder started are still recorded. SIGINT/SIGTERM close
the bag (summary, footer, metadata.yaml). See bag_writer.py for the flush policy and
bag_recover.py for recovering a SIGKILLed bag. max_bag_size (bytes) / max_bag_duration (s) split the bag
into several files as `ros2 bag record` does (0 = one file); a message over max_message_bytes is not
written and gets an ERROR on /knit/status (at most one per topic per second).
"""
from __future__ import annotations

import re
import time
from datetime import datetime, timezone

from rclpy.node import Node

from knit_ros import limits
from knit_ros.node import StatusReporter, run
from knit_ros.qos import profile

from . import bagformat, msgdefs
from .bag_writer import BagWriter
from .msgtypes import message_class


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__('knit_recorder', **kwargs)
        stamp = datetime.now(timezone.utc).strftime('%Y_%m_%d-%H_%M_%S')
        # max_bag_size (bytes) / max_bag_duration (s) per file before a split; 0 = no split
        for name, default in {'bag_dir': f'bags/rosbag2_{stamp}', 'topics': [''], 'topic_regex': '',
                              'flush_period': 1.0, 'chunk_size': 256 * 1024, 'discovery_period': 0.25,
                              'qos_depth': 100, 'max_bag_size': 0, 'max_bag_duration': 0.0}.items():
            self.declare_parameter(name, default)
        limits.declare(self, limits.RECORDER)
        self.status = StatusReporter(self)
        self._max_bytes = limits.values(self, limits.RECORDER)
        self._refused: dict[str, float] = {}
        p = self.get_parameter
        self.topics = [t for t in p('topics').value if t]
        self.regex = p('topic_regex').value
        if self.regex:
            re.compile(self.regex)
        self.depth = int(p('qos_depth').value)
        self.writer = BagWriter(p('bag_dir').value, chunk_size=int(p('chunk_size').value),
                                max_bag_size=int(p('max_bag_size').value),
                                max_bag_duration=float(p('max_bag_duration').value))
        self.subs = {}
        self._skipped = set()
        self.create_timer(float(p('discovery_period').value), self.discover)
        self.create_timer(float(p('flush_period').value), self.writer.flush)
        self.get_logger().info(f'recording to {self.writer.path}')
        self.discover()

    def discover(self):
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or name in self._skipped:
                continue
            plan = bagformat.plan_topic(name, types, self.get_publishers_info_by_topic(name), self.topics,
                                        self.regex, self.depth, message_class, msgdefs.normalize_type,
                                        msgdefs.type_hash)
            if isinstance(plan, str):
                self._skipped.add(name)
                self.get_logger().warning(f'not recording {name}: {plan}')
            elif plan is not None:
                self.writer.add_topic(name, plan.type_name, plan.offers, type_hash=plan.type_hash)
                self.subs[name] = self.create_subscription(
                    message_class(plan.type_name), name, lambda data, info, t=name: self.on_message(t, data, info),
                    profile(plan.request), raw=True)
                self.get_logger().info(f'recording {name} [{plan.type_name}] {plan.request}')

    def on_message(self, topic, data, info):
        recv = int(info.get('received_timestamp', 0)) if isinstance(info, dict) else 0
        sent = int(info.get('source_timestamp', 0)) if isinstance(info, dict) else 0
        recv = recv or time.time_ns()
        try:
            limits.RECORDER['bytes'].check(len(data), self._max_bytes['max_message_bytes'], node=self.get_name(),
                                           where=f'{topic}: message')
        except limits.LimitExceeded as exc:
            now = time.monotonic()
            if now - self._refused.get(topic, -1e9) >= 1.0:
                self._refused[topic] = now
                self.status.error(exc.code, f'not recorded: {exc}', source=topic)
            return
        self.writer.write(topic, data, recv, sent or recv)

    def close(self):
        self.writer.close()


def main(argv=None):
    return run(RecorderNode, argv)


if __name__ == '__main__':
    main()
