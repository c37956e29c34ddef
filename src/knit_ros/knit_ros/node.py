"""Node helpers: status reports and the init/spin/shutdown main of every knit node."""
from __future__ import annotations

import sys

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException

from knit_interfaces.msg import Status

from .qos import STATUS, STATUS_QOS, WATCH, WATCH_LEASE, leased

_LEVELS = {"ok": Status.OK, "warn": Status.WARN, "error": Status.ERROR}


class StatusReporter:
    """Publishes a node's verdicts on the shared status topic (latched with a history) and logs them.

    Thread-safe: a node's worker thread may report while its executor does too."""

    def __init__(self, node):
        self._node = node
        self._pub = node.create_publisher(Status, STATUS, leased(STATUS_QOS))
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

    def verdict(self, v) -> Status | None:
        """Report a library's verdict (level 'ok' / 'warn' / 'error', code, text, source, generation; duck-typed,
        e.g. knit_sim.live.Verdict); None reports nothing."""
        if v is None:
            return None
        return self.report(_LEVELS[v.level], v.code, v.text, source=v.source, generation=v.generation)

    def ok(self, message: str, **kw):
        return self.report(Status.OK, "ok", message, **kw)

    def warn(self, code: str, message: str, **kw):
        return self.report(Status.WARN, code, message, **kw)

    def error(self, code: str, message: str, **kw):
        return self.report(Status.ERROR, code, message, **kw)


class PublisherWatch:
    """Reports on /knit/status when a topic's publishers stop being alive (their host is down or the link to it
    is cut: no data and no liveliness heartbeat for WATCH_LEASE s) and when they are back.

        PublisherWatch(node, status, TopologyMsg, TOPOLOGY)

    It has a side subscription of its own (raw, best effort, depth 1, data dropped) that requests the lease, so the
    node's data subscription keeps matching every publisher. Only publishers that offer a lease of at most
    WATCH_LEASE (knit_ros.qos.leased) are watched, from their first liveliness assertion on (DDS counts a writer
    alive once it has heard from it: one that goes silent within about a lease of being discovered is not reported).
    """

    def __init__(self, node, status: StatusReporter, msg_type, topic: str, generation=lambda: 0):
        self._node, self._status, self._topic, self._generation = node, status, topic, generation
        self.lost = 0        # publishers of the topic currently not alive
        self._names = set()  # publishing nodes seen alive: named when they are lost
        # A publisher offering no lease (a bag replay, `ros2 topic pub`) does not match the side subscription: it is
        # simply not watched (silenced here; that publisher's own node still logs one incompatible-QoS warning).
        self.subscription = node.create_subscription(
            msg_type, topic, lambda _data: None, WATCH, raw=True,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_liveliness,
                                                       incompatible_qos=lambda _event: None))

    def _publishers(self) -> set:
        try:
            infos = self._node.get_publishers_info_by_topic(self._topic)
        except Exception:  # noqa: BLE001 - graph query during shutdown
            return set()
        # A node's name reaches the graph a little after its endpoints do: skip the placeholder until then.
        return {(i.node_namespace.rstrip("/") + "/" + i.node_name) for i in infos
                if "_UNKNOWN_" not in i.node_name}

    def _on_liveliness(self, info):
        # The graph keeps a silent publisher until its participant's lease (20 s) ends: ask it now too.
        self._names |= self._publishers()
        if info.not_alive_count_change > 0:
            self.lost = info.not_alive_count
            names = ", ".join(sorted(self._names)) or "unknown node"
            self._status.report(Status.WARN, "publisher_lost",
                                f"{self._topic}: {info.not_alive_count} publisher(s) not alive for "
                                f"{WATCH_LEASE:g} s (publishing node(s) seen: {names}); their host is down "
                                f"or the network link to it is cut; keeping the last good input",
                                source=self._topic, generation=self._generation())
        elif info.alive_count_change > 0 and not self.lost:
            # Armed: from now on this publisher going silent is reported (tests wait for this line).
            self._node.get_logger().info(f"watching {self._topic}: {info.alive_count} publisher(s) alive "
                                         f"({', '.join(sorted(self._names)) or 'unknown node'}); one unheard "
                                         f"for {WATCH_LEASE:g} s is reported lost")
        elif info.alive_count_change > 0 and self.lost:
            self.lost = info.not_alive_count
            self._status.report(Status.OK, "publisher_back",
                                f"{self._topic}: publisher(s) alive again ({', '.join(sorted(self._names))}); "
                                f"{info.alive_count} alive, {info.not_alive_count} not alive",
                                source=self._topic, generation=self._generation())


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
