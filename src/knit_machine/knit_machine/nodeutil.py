"""What the machine nodes share: publishers for every event kind, status and diagnostics of faults."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from knit_ros.qos import EVENTS, LATCHED, STREAM

from . import ros_io
from .events import SEQUENCED, SEVERITY_NAMES, STATE_NAMES, WARNING, Event

def qos_for(kind: str):
    return LATCHED if kind == "info" else (STREAM if kind == "state" else EVENTS)


class EventPublisher:
    """One publisher per machine topic; faults also go to /knit/status and /diagnostics."""

    def __init__(self, node, status):
        self.node, self.status = node, status
        self.pubs = {k: node.create_publisher(ros_io.message_class(k), ros_io.topic(k), qos_for(k))
                     for k in ros_io.KINDS}
        self.diag = node.create_publisher(DiagnosticArray, "/diagnostics", 10)

    def listeners(self) -> int:
        """Subscribers of the least-heard sequenced event topic (events are not latched: a job waits for them)."""
        return min(self.pubs[k].get_subscription_count() for k in SEQUENCED)

    def publish(self, events: list[Event]) -> None:
        stamp = self.node.get_clock().now().to_msg()
        for ev in events:
            try:
                msg = ros_io.to_msg(ev, stamp)
            except (ValueError, TypeError, AssertionError) as exc:  # never publish a malformed event
                self.status.error("bad_event", f"{ev.kind} event not published: {exc}")
                continue
            self.pubs[ev.kind].publish(msg)
            if ev.kind == "fault":
                self.fault(ev)

    def fault(self, ev: Event) -> None:
        d = ev.data
        where = f"row {d['row']}" + (f", needle {'fb'[d['bed']]}{d['needle']}" if d["has_needle"] else "")
        text = f"{SEVERITY_NAMES[d['severity']]} {d['code']} at {where}: {d['message']}"
        from knit_interfaces.msg import Status
        self.status.report(Status.WARN if d["severity"] == WARNING else Status.ERROR, d["code"].lower(), text,
                           source=self.node.get_name())
        self.diagnostics(DiagnosticStatus.WARN if d["severity"] == WARNING else DiagnosticStatus.ERROR, text,
                         {"code": d["code"], "row": d["row"], "needle": d["needle"] if d["has_needle"] else ""})

    def diagnostics(self, level, message: str, values: dict) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [DiagnosticStatus(level=level, name=f"knit_machine: {self.node.get_name()}",
                                       message=message, hardware_id=self.node.get_name(),
                                       values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])]
        self.diag.publish(arr)

    def heartbeat(self, sample: dict, fault_message: str = "") -> None:
        """1 Hz machine summary on /diagnostics (what diagnostic aggregators and rqt_robot_monitor expect)."""
        s = int(sample["state"])
        level = DiagnosticStatus.ERROR if s == 5 else (DiagnosticStatus.WARN if s in (0, 4) else DiagnosticStatus.OK)
        self.diagnostics(level, fault_message or state_name(s),
                         {"state": state_name(s), "row": sample["row"], "pass": sample["pass_id"],
                          "carriage_position_m": f"{sample['carriage_position']:.4f}",
                          "racking": sample["racking"]})

    def state(self, sample: dict) -> None:
        self.pubs["state"].publish(ros_io.to_msg(Event("state", sample), self.node.get_clock().now().to_msg()))


def state_name(s: int) -> str:
    return STATE_NAMES[s] if 0 <= s < len(STATE_NAMES) else str(s)
