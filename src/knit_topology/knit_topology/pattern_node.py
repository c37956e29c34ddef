"""Pattern node: pattern file or named tying -> latched knit topology; live edits; errors on /knit/status.

Parsing runs on a worker thread (knit_ros.latest): callbacks return at once, and a newer input (file save,
text message, service call) supersedes one still waiting, so a flood of edits queues no work.
"""
from __future__ import annotations

from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String

from knit_interfaces.msg import Status
from knit_interfaces.msg import Topology as TopologyMsg
from knit_interfaces.srv import LoadPattern
from knit_ros.latest import LatestWorker
from knit_ros.msgconv import fill
from knit_ros.node import StatusReporter, run
from knit_ros.qos import LATCHED, PATTERN_TEXT, TOPOLOGY, leased

from . import convert, load_file, load_named, node_options, parse
from .errors import PatternError
from .live import FileWatch, PatternSource


class PatternNode(Node):
    def __init__(self, **kwargs):  # kwargs: rclpy Node options (context=... in tests)
        super().__init__("pattern", **kwargs)
        self.declare_parameter("pattern_file", "")
        self.declare_parameter("tying", "jersey20")   # named tying used when no file is given
        self.declare_parameter("poll_period", 0.02)   # s; file changes are seen within this period
        node_options.declare(self)   # machine, empty_transfer and the parse budgets (README "Limits")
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
        if self.watch:
            self.create_timer(float(self.get_parameter("poll_period").value), self._poll)
            self._poll()
        else:
            name = self.get_parameter("tying").value
            self.worker.submit(lambda: (load_named(name), _named_text(name)),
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
        out, exc = await done
        if out is None and exc is None:
            resp.success, resp.message = False, "superseded by a newer pattern before it was published"
        else:
            resp.success = bool(exc is None and out.ok)
            resp.message = "ok" if resp.success else str(exc or out.error)
        resp.generation = self.source.generation
        return resp

    # -- results (worker thread) ---------------------------------------------------------------------------------
    def _named_done(self, name, res, exc):
        if exc is not None:
            self.status.error(getattr(exc, "code", "unknown_tying"), str(exc), source=name)
            return
        topo, text = res
        self._publish(topo, f"<tying:{name}>", text)

    def _handle(self, outcome, source, exc=None):
        if exc is not None:
            self._report(exc, source)
        elif outcome is None:
            return
        elif outcome.ok:
            self._publish(outcome.topology, source, outcome.text, counted=True)
        else:
            self._report(outcome.error, source)

    def _report(self, exc, source):
        self.status.error(getattr(exc, "code", "parse_error"), str(exc), source=source,
                          line=getattr(exc, "line", 0) or 0, column=getattr(exc, "column", 0) or 0,
                          generation=self.source.generation)

    def _publish(self, topo, source, text, counted=False):
        if not counted:
            self.source.generation += 1
        msg = fill(TopologyMsg(), convert.to_fields(topo))
        msg.generation = self.source.generation
        msg.source = source
        msg.pattern_text = text
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.status.ok(f"topology {msg.generation}: {len(topo.loops)} loops, {len(topo.rows)} rows from {source}"
                       f" (machine {topo.profile}, {len(topo.warnings)} warnings)", source=source,
                       generation=msg.generation)
        report = node_options.warning_report(topo, msg.generation)   # one WARN after the OK, listing them
        if report:
            code, text, line, column = report
            self.status.report(Status.WARN, code, text, source=source, line=line, column=column,
                               generation=msg.generation)

    def close(self):
        self.worker.close()


def _named_text(name: str) -> str:
    from . import named_text  # the library ships the pattern files; publish their text for replays
    return named_text(name)


def main(argv=None):
    return run(PatternNode, argv)


if __name__ == "__main__":
    main()
