"""/knit/status keeps every node's verdicts for a late subscriber (latched with a history, knit_ros.topics)."""
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from knit_interfaces.msg import Status
from knit_ros import topics
from knit_ros.node import StatusReporter
from knit_ros.qos import STATUS, STATUS_QOS
from knit_ros.testing import Probe


def test_two_nodes_report_at_once_and_a_late_subscriber_sees_both(ros):
    ctx = Context()
    rclpy.init(context=ctx)
    a, b = Node("node_a", context=ctx), Node("node_b", context=ctx)
    try:
        ra, rb = StatusReporter(a), StatusReporter(b)
        # Both answer the same input at once; node_a even twice (a verdict, then a second one).
        ra.error("limit_exceeded", "first verdict of a")
        rb.ok("verdict of b")
        ra.ok("second verdict of a")
        late = Probe("late")
        try:
            late.subscribe(Status, STATUS, STATUS_QOS)
            got = late.wait_for(lambda: len(late.messages(STATUS)) >= 3 and late.messages(STATUS), 30,
                                "every verdict")
            seen = sorted((m.node, m.message) for m in got)
            assert seen == [("node_a", "first verdict of a"), ("node_a", "second verdict of a"),
                            ("node_b", "verdict of b")]
        finally:
            late.close()
    finally:
        a.destroy_node()
        b.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_topics_module_is_plain_data_that_the_qos_module_builds_on():
    import subprocess
    import sys
    code = ("import sys, knit_ros.topics as t; assert 'rclpy' not in sys.modules, 'topics imported rclpy'; "
            "print(t.STATUS, t.QOS[t.STATUS]['depth'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [STATUS, str(topics.STATUS_HISTORY)]
    assert STATUS_QOS.depth == topics.STATUS_HISTORY >= 5  # at least the default graph's five nodes
    assert STATUS_QOS.durability.name == "TRANSIENT_LOCAL"
