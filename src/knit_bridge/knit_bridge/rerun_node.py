"""Rerun bridge node: topology, rest state, yarn states, diagnostics and status -> Rerun.

    python -m knit_bridge.rerun_node --ros-args -p viewer:=auto -p rrd_path:=out.rrd
        -p color_mode:=yarn|strain -p show_bindings:=true -p per_segment:=6 -p strain_range:=0.05
        -p grpc_port:=9876 -p web_port:=9090

viewer: auto (spawn if $DISPLAY else serve on 127.0.0.1 and print the URL), spawn, serve, none.
rrd_path: '' = no file. The .rrd gets its footer on SIGINT/SIGTERM (flush + disconnect in finally).
Drawing is rrd_build.SceneLogger, the same code bag2rrd uses. Bad input is logged, shown in the
viewer's status log and published on /knit/status; the node keeps running.
"""
from __future__ import annotations


from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from knit_ros.node import run

from . import rrd_build, rrd_sinks
from .msgtypes import message_class

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
TOPIC_QOS = {rrd_build.TOPIC_TOPOLOGY: LATCHED, rrd_build.TOPIC_REST: LATCHED,
             rrd_build.TOPIC_STATUS: LATCHED, rrd_build.TOPIC_YARN: STREAM,
             rrd_build.TOPIC_DIAG: STREAM}
TOPIC_QOS.update({t: STREAM for t in rrd_build.MACHINE_TOPICS})  # machine events (knit_machine): volatile
NODE_NAME = 'knit_rerun_bridge'


class RerunBridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        d = self.declare_parameter
        d('viewer', 'auto')
        d('rrd_path', '')
        d('color_mode', 'yarn')
        d('show_bindings', True)
        d('per_segment', 6)
        d('strain_range', 0.05)
        d('grpc_port', 9876)
        d('web_port', 9090)
        v = {n: self.get_parameter(n).value for n in
             ('viewer', 'rrd_path', 'color_mode', 'show_bindings', 'per_segment', 'strain_range',
              'grpc_port', 'web_port')}
        self.rec = rrd_sinks.new_recording()
        self.logger = rrd_build.SceneLogger(self.rec, color_mode=v['color_mode'],
                                            show_bindings=v['show_bindings'],
                                            per_segment=int(v['per_segment']),
                                            strain_range=float(v['strain_range']))
        self.sinks = rrd_sinks.Sinks(self.rec, viewer=v['viewer'], rrd_path=v['rrd_path'],
                                     grpc_port=int(v['grpc_port']), web_port=int(v['web_port']),
                                     log=self.get_logger().info)
        status_cls = message_class('knit_interfaces/msg/Status')
        self._status_cls = status_cls
        self.status_pub = self.create_publisher(status_cls, rrd_build.TOPIC_STATUS, LATCHED)
        self.subs = [
            self.create_subscription(message_class(rrd_build.TOPIC_TYPES[t]), t,
                                     lambda msg, t=t: self.on_message(t, msg), TOPIC_QOS[t])
            for t in rrd_build.VISUAL_TOPICS]
        self.get_logger().info(f"rerun bridge: viewer={self.sinks.mode} rrd_path={v['rrd_path'] or '-'} "
                               f"color_mode={v['color_mode']}")

    def on_message(self, topic, msg):
        if topic == rrd_build.TOPIC_STATUS and msg.node == self.get_name():
            return  # our own verdicts are already in the viewer's status log
        try:
            self.logger.log(topic, msg)
        except Exception as e:  # noqa: BLE001 - bad input must never kill the bridge
            code = 'bad_input' if isinstance(e, rrd_build.InputError) else 'internal_error'
            self.get_logger().error(f'{topic}: {e}')
            if topic != rrd_build.TOPIC_STATUS:
                st = self._status_cls()
                st.header.stamp = self.get_clock().now().to_msg()
                st.node = self.get_name()
                st.level = st.ERROR
                st.code = code
                st.message = str(e)
                st.source = topic
                self.status_pub.publish(st)

    def close(self):
        self.sinks.close()


def main(argv=None):
    return run(RerunBridgeNode, argv)


if __name__ == '__main__':
    main()
