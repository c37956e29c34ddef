"""Machine twin node: machine events -> the grown knit topology on /knit/topology (latched), one per row done.

    python -m knit_machine.machine_twin_node

It takes the place of the pattern node when the graph follows a machine (virtual, AYAB, or a replayed bag):
rest_state -> sim -> rerun/recorder then grow the fabric row by row. Events are applied in the machine's seq
order; a gap (a lost event, or a twin started mid-session) is waited for ``gap_timeout`` s, then skipped and
reported. Faults go to /knit/status and /diagnostics; the twin keeps the last good topology.
"""
from __future__ import annotations

import time

from rclpy.node import Node

from knit_interfaces.msg import Topology as TopologyMsg
from knit_ros.msgconv import fill
from knit_ros.node import StatusReporter, run
from knit_ros.qos import LATCHED, TOPOLOGY
from knit_topology import convert

from . import ros_io
from .events import SEQUENCED
from .growth import Twin
from .nodeutil import qos_for


class MachineTwinNode(Node):
    def __init__(self):
        super().__init__("machine_twin")
        self.declare_parameter("gap_timeout", 2.0)   # s to wait for a missing event before skipping it
        # The cast-on row alone has no pull-through (nothing binds it, the sim refuses it): publish from this row on.
        self.declare_parameter("min_rows", 2)
        self.status = StatusReporter(self)
        self.twin = Twin()
        self.generation = 0
        self.model = "machine"
        self.pub = self.create_publisher(TopologyMsg, TOPOLOGY, LATCHED)
        self.subs = [self.create_subscription(ros_io.message_class(k), ros_io.topic(k),
                                              lambda msg, k=k: self._on_event(k, msg), qos_for(k))
                     for k in ("info",) + SEQUENCED]
        self._stalled_since = None
        self.create_timer(0.2, self._check_gap)
        self.status.ok("waiting for machine events")

    def _on_event(self, kind, msg):
        try:
            ev = ros_io.from_msg(kind, msg)
            if kind == "info":  # a new job (or machine): the twin starts over, generations go on counting
                self.model = ev.data.get("model") or "machine"
            self._handle(self.twin.feed(ev))
        except Exception as exc:  # noqa: BLE001 - a bad event never stops the twin
            self.status.error("bad_event", f"{kind} event refused: {exc}", source=ros_io.topic(kind),
                              generation=self.generation)
        self._stalled_since = (self._stalled_since or time.monotonic()) if self.twin.pending else None

    def _check_gap(self):
        if self._stalled_since is None or not self.twin.pending:
            return
        if time.monotonic() - self._stalled_since < float(self.get_parameter("gap_timeout").value):
            return
        self._handle(self.twin.skip_gap())
        self._stalled_since = None

    def _handle(self, verdicts):
        for v in verdicts:
            if v.kind == "row":
                if len(v.topology.rows) >= int(self.get_parameter("min_rows").value):
                    self._publish(v)
            elif v.kind == "fault":
                d = v.data
                where = f"row {d['row']}" + (f", needle {'fb'[d['bed']]}{d['needle']}" if d["has_needle"] else "")
                self.status.report(1, "machine_fault", f"{d['code']} at {where}; twin keeps {self.twin.rows_done} "
                                   f"row(s) of good topology", generation=self.generation)
            else:
                self.status.report(1 if v.kind == "gap" else 2, "twin_" + v.kind, v.message, generation=self.generation)

    def _publish(self, v):
        topo = v.topology
        msg = fill(TopologyMsg(), convert.to_fields(topo))
        self.generation += 1
        msg.generation = self.generation
        msg.source = f"machine:{self.model}"
        msg.format = "knitout"
        msg.pattern_text = self.twin.knitout()
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.status.ok(f"topology {self.generation}: {v.message}", source=msg.source, generation=self.generation)


def main(argv=None):
    return run(MachineTwinNode, argv)


if __name__ == "__main__":
    main()
