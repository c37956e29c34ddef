"""Pattern node: pattern file or named tying -> latched knit topology; live edits; errors on /knit/status.

Parsing runs on a worker thread (knit_ros.latest): callbacks return at once, and a newer input (file save,
text message, service call) supersedes one still waiting, so a flood of edits queues no work.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from knit_interfaces.msg import Topology as TopologyMsg
from knit_interfaces.srv import LoadPattern
from knit_ros.latest import LatestWorker
from knit_ros.msgconv import fill
from knit_ros.node import StatusReporter, run
from knit_ros.qos import LATCHED, PATTERN_TEXT, TOPOLOGY, leased

from . import convert, load_file, load_named, named_text, node_options, parse
from .live import FileEvents, FileWatch, PatternSource, reply


class PatternNode(Node):
    def __init__(self, **kwargs):  # kwargs: rclpy Node options (context=... in tests)
        super().__init__("pattern", **kwargs)
        node_options.declare(self)   # source, machine, empty_transfer and the parse budgets (README "Limits")
        self.status = StatusReporter(self)
        self.pub = self.create_publisher(TopologyMsg, TOPOLOGY, leased(LATCHED))
        self.source = PatternSource(lambda raw, fmt, src: parse(raw, format=fmt, source=src,
                                                                       **node_options.read(self)))
        # The only thread that touches self.source; a job only parses, its done() commits what is published.
        self.worker = LatestWorker("pattern-parse")
        self.create_subscription(String, PATTERN_TEXT, self._on_text, 10)
        self.create_service(LoadPattern, "~/load_pattern", self._on_service)
        path = self.get_parameter("pattern_file").value
        self.watch = FileWatch(path) if path else None
        self.events = None
        if self.watch:
            self.events = FileEvents(path, self._poll)   # a save is seen at once; the poll is the fallback
            self.create_timer(float(self.get_parameter("poll_period").value), self._poll)
            self._poll()
        else:
            name, opts = self.get_parameter("tying").value, node_options.read(self)
            self.worker.submit(lambda: (load_named(name, **opts), named_text(name)),  # the text, for replays
                               lambda res, exc: self._named_done(name, res, exc))

    # -- callbacks: submit and return ---------------------------------------------------------------------------
    def _poll(self):
        if self.watch.changed():
            path = self.watch.path
            opts = node_options.read(self)
            self.worker.submit(lambda: self.source.load_file(path, lambda p: load_file(p, **opts), commit=False),
                               lambda out, exc: self._handle(self.source.commit(out), path, exc))

    def _on_text(self, msg: String):
        data = msg.data
        self.worker.submit(lambda: self.source.load(data, PATTERN_TEXT, commit=False),
                           lambda out, exc: self._handle(self.source.commit(out), PATTERN_TEXT, exc))

    async def _on_service(self, req, resp):
        # The executor serves other callbacks while the worker parses; the reply awaits this request's result.
        done = Future(executor=self.executor)
        done.add_done_callback(lambda _f: None)  # set_result (worker thread) then wakes the executor to resume us
        text, fmt = req.text, req.format or None

        def finish(out, exc):
            self._handle(self.source.commit(out), "<service>", exc)
            done.set_result((out, exc))

        self.worker.submit(lambda: self.source.load(text, "<service>", fmt, force=True, commit=False), finish,
                           dropped=lambda: done.set_result((None, None)))
        resp.success, resp.message = reply(*await done)
        resp.generation = self.source.generation
        return resp

    # -- results (worker thread) ---------------------------------------------------------------------------------
    def _named_done(self, name, res, exc):
        if exc is not None:
            return self.status.error(getattr(exc, "code", "unknown_tying"), str(exc), source=name)
        self.source.generation += 1   # a named tying bypasses the source: count it here
        self._publish(*res, f"<tying:{name}>")

    def _handle(self, outcome, source, exc=None):
        exc = exc or (outcome is not None and not outcome.ok and outcome.error)
        if exc:
            self.status.error(getattr(exc, "code", "parse_error"), str(exc), source=source,
                              line=getattr(exc, "line", 0) or 0, column=getattr(exc, "column", 0) or 0,
                              generation=self.source.generation)
        elif outcome is not None:
            self._publish(outcome.topology, outcome.text, source)

    def _publish(self, topo, text, source):
        msg = fill(TopologyMsg(), convert.to_fields(topo))
        msg.generation, msg.source, msg.pattern_text = self.source.generation, source, text
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.status.ok(node_options.summary(topo, msg.generation, source), source=source, generation=msg.generation)
        report = node_options.warning_report(topo, msg.generation)   # one WARN after the OK, listing them
        if report:
            code, text, line, column = report
            self.status.warn(code, text, source=source, line=line, column=column, generation=msg.generation)

    def close(self):
        if self.events is not None:
            self.events.close()
        self.worker.close()


def main(argv=None):
    return run(PatternNode, argv)


if __name__ == "__main__":
    main()
