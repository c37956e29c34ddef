"""Rerun bridge node: topology, rest state, yarn states, diagnostics and status -> Rerun.

    python -m knit_bridge.rerun_node --ros-args -p viewer:=auto -p rrd_path:=out.rrd
        -p color_mode:=yarn|strain -p show_bindings:=true -p per_segment:=6 -p strain_range:=0.05
        -p grpc_port:=9876 -p web_port:=9090 -p viewer_memory_limit:=256MiB -p max_yarn_rate:=0.0
        -p rrd_max_size:=268435456 -p rrd_max_duration:=0.0
        -p max_control_points:=500000 -p max_yarns:=20000 -p max_bonding_points:=2000000

viewer: auto (spawn if $DISPLAY else serve on 127.0.0.1 and print the URL), spawn, serve, none.
grpc_port / web_port: 0 picks a free port; a port in use is an ERROR on /knit/status and the bridge then
streams to no live viewer (the .rrd is still written), never into another graph's viewer.
rrd_path: '' = no file. The .rrd gets its footer on SIGINT/SIGTERM (flush + disconnect in finally).
rrd_max_size (bytes) / rrd_max_duration (s): continue in <stem>_1.rrd, <stem>_2.rrd, ... once the current file
is that big or old (0 = never), as the recorder splits bags; it keeps the bridge's memory bounded (rrd_sinks).
max_yarn_rate: at most this many yarn states per simulated second are stored (0 = all): thins the .rrd and
the viewer's memory. Drawing is rrd_build.SceneLogger, the same code bag2rrd uses. Bad or oversized input is
logged, shown in the viewer's status log and published on /knit/status; the node keeps running.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.serialization import deserialize_message

from knit_ros import limits
from knit_ros.node import StatusReporter, run
from knit_ros.qos import STREAM, for_topic

from . import rrd_build, rrd_sinks
from .msgtypes import message_class

NODE_NAME = 'knit_rerun_bridge'
PARAMETERS = {'viewer': 'auto', 'rrd_path': '', 'color_mode': 'yarn', 'show_bindings': True, 'per_segment': 6,
              'strain_range': 0.05, 'grpc_port': rrd_sinks.BASE_GRPC_PORT, 'web_port': rrd_sinks.BASE_WEB_PORT,
              'viewer_memory_limit': '256MiB',  # the live viewer drops its oldest data beyond this ('' = rerun's)
              'max_yarn_rate': 0.0,             # 1/s of simulated time; 0 = store every yarn state
              'rrd_max_size': 256 * 1024 * 1024,  # bytes per .rrd file, 0 = one file
              'rrd_max_duration': 0.0}          # s of wall time per .rrd file, 0 = no limit


class RerunBridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        v = {n: self.declare_parameter(n, default).value for n, default in PARAMETERS.items()}
        limits.declare(self, limits.BRIDGE)
        self.status = StatusReporter(self)
        self.rec = rrd_sinks.new_recording()
        self.logger = rrd_build.SceneLogger(self.rec, color_mode=v['color_mode'],
                                            show_bindings=v['show_bindings'],
                                            per_segment=int(v['per_segment']),
                                            strain_range=float(v['strain_range']),
                                            max_yarn_rate=float(v['max_yarn_rate']),
                                            limits=limits.values(self, limits.BRIDGE), node=self.get_name())
        split = {'max_size': int(v['rrd_max_size']), 'max_duration': float(v['rrd_max_duration'])}
        try:
            self.sinks = rrd_sinks.Sinks(self.rec, viewer=v['viewer'], rrd_path=v['rrd_path'],
                                         grpc_port=int(v['grpc_port']), web_port=int(v['web_port']),
                                         memory_limit=v['viewer_memory_limit'], log=self.get_logger().info,
                                         **split)
        except rrd_sinks.PortError as exc:
            self.status.error(exc.code, f'{exc}; no live viewer, recording only to '
                                        f"{v['rrd_path'] or 'nothing (rrd_path is empty)'}")
            self.sinks = rrd_sinks.Sinks(self.rec, viewer='none', rrd_path=v['rrd_path'], **split)
        self.create_timer(1.0, self._split)
        self._limits = limits.values(self, limits.BRIDGE)
        # Raw subscriptions: a message's serialized size is checked before it is deserialized.
        self.subs = [
            self.create_subscription(message_class(rrd_build.TOPIC_TYPES[t]), t,
                                     lambda data, t=t: self.on_raw(t, data),
                                     for_topic(t, STREAM), raw=True)  # machine events: a volatile stream
            for t in rrd_build.VISUAL_TOPICS]
        ports = (f' grpc 127.0.0.1:{self.sinks.grpc_port}' + (f' web 127.0.0.1:{self.sinks.web_port}'
                                                               if self.sinks.mode == 'serve' else '')
                 if self.sinks.mode != 'none' else '')
        self.get_logger().info(f"rerun bridge: viewer={self.sinks.mode}{ports} rrd_path={v['rrd_path'] or '-'} "
                               f"color_mode={v['color_mode']}")

    def on_raw(self, topic, data: bytes):
        try:
            limits.check_bytes(data, limits.BRIDGE, self._limits, node=self.get_name(), where=topic)
            msg = deserialize_message(data, message_class(rrd_build.TOPIC_TYPES[topic]))
        except Exception as exc:  # noqa: BLE001 - over budget, or bytes that are no such message
            self.logger.log_error(f'{topic}: {exc}')
            self.status.error(getattr(exc, 'code', 'bad_input'), str(exc), source=topic)
            return
        self.on_message(topic, msg)

    def on_message(self, topic, msg):
        if topic == rrd_build.TOPIC_STATUS and msg.node == self.get_name():
            return  # our own verdicts are already in the viewer's status log
        try:
            self.logger.log(topic, msg)
        except Exception as e:  # noqa: BLE001 - bad input must never kill the bridge
            code = getattr(e, 'code', 'bad_input') if isinstance(e, rrd_build.InputError) else 'internal_error'
            if topic != rrd_build.TOPIC_STATUS:
                self.status.error(code, str(e), source=topic)
            else:
                self.get_logger().error(f'{topic}: {e}')

    def _split(self):
        part = self.sinks.maybe_split()
        if part is not None:
            self.logger.new_part()
            self.get_logger().info(f'rrd continues in {part}')

    def close(self):
        self.sinks.close()


def main(argv=None):
    return run(RerunBridgeNode, argv)


if __name__ == '__main__':
    main()
