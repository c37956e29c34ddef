"""Node helpers: status reports and the init/spin/shutdown main of every knit node."""
from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from knit_interfaces.msg import Status

from .qos import STATUS, STATUS_QOS


class StatusReporter:
    """Publishes a node's verdicts on the shared status topic (latched with a history) and logs them.

    Thread-safe: a node's worker thread may report while its executor does too."""

    def __init__(self, node):
        self._node = node
        self._pub = node.create_publisher(Status, STATUS, STATUS_QOS)
        self.last: Status | None = None

    def report(self, level: int, code: str, message: str, *, source: str = "", line: int = 0, column: int = 0,
               generation: int = 0) -> Status:
        msg = Status(node=self._node.get_name(), level=level, code=code, message=message, source=source,
                     line=int(line), column=int(column), generation=int(generation))
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)
        # rclpy refuses two severities from one call site, hence one call per level.
        logger, text = self._node.get_logger(), f"[{code}] {message}"
        if level == Status.OK:
            logger.info(text)
        elif level == Status.WARN:
            logger.warning(text)
        else:
            logger.error(text)
        self.last = msg
        return msg

    def ok(self, message: str, **kw):
        return self.report(Status.OK, "ok", message, **kw)

    def error(self, code: str, message: str, **kw):
        return self.report(Status.ERROR, code, message, **kw)


def run(node_class, argv=None):
    """demo_nodes_py-style main: init, spin, shutdown. Returns an exit code."""
    rclpy.init(args=sys.argv if argv is None else argv)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close:
                close()  # finalize files; the context may be down, so no publishing here
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
