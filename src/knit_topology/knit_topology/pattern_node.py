"""Pattern node: pattern file or named tying -> latched knit topology; live edits; errors on /knit/status."""
from __future__ import annotations

import os

from rclpy.node import Node
from std_msgs.msg import String

from knit_interfaces.msg import Status
from knit_interfaces.msg import Topology as TopologyMsg
from knit_interfaces.srv import LoadPattern
from knit_ros.msgconv import fill
from knit_ros.node import StatusReporter, run
from knit_ros.qos import LATCHED, PATTERN_TEXT, TOPOLOGY, leased

from . import convert, load_named, node_options, parse
from .errors import PatternError
from .live import FileWatch, PatternSource


class PatternNode(Node):
    def __init__(self):
        super().__init__("pattern")
        self.declare_parameter("pattern_file", "")
        self.declare_parameter("tying", "jersey20")   # named tying used when no file is given
        self.declare_parameter("poll_period", 0.02)   # s; file changes are seen within this period
        node_options.declare(self)   # machine, empty_transfer and the parse budgets (README "Limits")
        self.status = StatusReporter(self)
        self.pub = self.create_publisher(TopologyMsg, TOPOLOGY, leased(LATCHED))
        self.source = PatternSource(lambda raw, fmt, src: parse(raw, format=fmt, source=src,
                                                                       **node_options.read(self)))
        self.create_subscription(String, PATTERN_TEXT, self._on_text, 10)
        self.create_service(LoadPattern, "~/load_pattern", self._on_service)

        path = self.get_parameter("pattern_file").value
        self.watch = FileWatch(path) if path else None
        if self.watch:
            self.create_timer(float(self.get_parameter("poll_period").value), self._poll)
            self._poll()
        else:
            name = self.get_parameter("tying").value
            try:
                self._publish(load_named(name), f"<tying:{name}>", _named_text(name))
            except (PatternError, KeyError, ValueError) as exc:
                self.status.error(getattr(exc, "code", "unknown_tying"), str(exc), source=name)

    def _poll(self):
        if not self.watch.changed():
            return
        path = self.watch.path
        try:
            size = os.path.getsize(path)
            max_bytes = node_options.read(self)["max_bytes"]
            if size > max_bytes:
                raise PatternError(f"{path}: file is {size} bytes, over the limit max_bytes={max_bytes} (raise it "
                                   f"with the ROS parameter max_bytes)", code="file_too_large", source=path)
            with open(path, "rb") as f:
                data = f.read()
        except PatternError as exc:
            self._report(exc, path)
            return
        except OSError as exc:
            self.status.error("file_unreadable", f"{path}: {exc}", source=path, generation=self.source.generation)
            return
        fmt = "knitout" if path.endswith(".k") else ("alphabet" if path.endswith(".knit") else None)
        self._handle(self.source.load(data, path, fmt), path)

    def _on_text(self, msg: String):
        self._handle(self.source.load(msg.data, PATTERN_TEXT), PATTERN_TEXT)

    def _on_service(self, req, resp):
        outcome = self.source.load(req.text, "<service>", req.format or None, force=True)
        self._handle(outcome, "<service>")
        resp.success = outcome.ok
        resp.message = "ok" if outcome.ok else str(outcome.error)
        resp.generation = self.source.generation
        return resp

    def _handle(self, outcome, source):
        if outcome is None:
            return
        if outcome.ok:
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


def _named_text(name: str) -> str:
    from . import named_text  # the library ships the pattern files; publish their text for replays
    return named_text(name)


def main(argv=None):
    return run(PatternNode, argv)


if __name__ == "__main__":
    main()
