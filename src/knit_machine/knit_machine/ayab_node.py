"""AYAB adapter node: a Brother KH-9xx with the AYAB shield on a serial port -> the machine messages.

    python -m knit_machine.ayab_node --ros-args -p port:=/dev/ttyACM0 -p machine:=KH910 -p tying:=jersey

Speaks the AYAB serial protocol (API v6, 115200 baud; knit_machine.ayab) through pyserial: handshake, then each
line the firmware requests is answered with the next pattern row's needle selection, and the carriage's reports
become passes, needle operations and rows done, as the virtual machine publishes them. Services: ~/pause (holds
the next line), ~/resume, ~/set_next_row (SetNextRow). Same topics as virtual_machine_node, plus
/knit/machine/row_request and /knit/machine/row_command (the reqLine / cnfLine pair).
"""
from __future__ import annotations

import time

from rclpy.node import Node
from std_srvs.srv import Trigger

from knit_interfaces.srv import SetNextRow
from knit_ros.node import StatusReporter, run

from . import program as prog_mod
from .ayab_host import JOB_DEFAULTS, NODE_PARAMETERS, build_host
from .ayab_link import AyabLink
from .events import DONE, JobClock
from .nodeutil import EventPublisher


class AyabNode(Node):
    def __init__(self):
        super().__init__("ayab")
        g = {n: self.declare_parameter(n, v).value for n, v in NODE_PARAMETERS.items()}
        self.status = StatusReporter(self)
        self.out = EventPublisher(self, self.status)
        self.link, self._done = None, False
        try:
            path = g["pattern_file"]
            program = prog_mod.load_file(path) if path else prog_mod.load_named(g["tying"])
            host, summary = build_host(program, **{n: g[n] for n in JOB_DEFAULTS})
        except (ValueError, OSError, KeyError) as exc:
            self.status.error(getattr(exc, "code", "bad_job"), f"no job: {exc}", source=g["pattern_file"] or g["tying"])
            return
        self.link = AyabLink(g["port"], host)
        self._job = f"{g['machine']} on {g['port']}: {summary}"
        self._job_clock = JobClock(time.monotonic())
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_service(SetNextRow, "~/set_next_row", self._srv_next_row)
        self.create_timer(1.0 / float(g["poll_rate"]), self._poll)
        self.create_timer(1.0 / float(g["state_rate"]), self._state)
        self.create_timer(1.0, lambda: self.out.heartbeat(self.link.host.state_sample(), self.link.host.fault_message))

    def _poll(self):
        if self.link is None:
            return
        if not self._job_clock.started:  # open the device once the twin listens
            p = self.get_parameter
            if self._job_clock.step(time.monotonic(), self.out.listeners(), int(p("min_subscribers").value),
                                float(p("start_timeout").value))[0] is None:
                return
            self.out.publish(self.link.open())
            if not self.link.error:
                self.status.ok(f"{self._job}; waiting for the firmware", source=self.link.port)
        if self.link.serial is None:
            return
        self.out.publish(self.link.poll(time.monotonic()))
        if self.link.host.state == DONE and not self._done:
            self._done = True
            self.status.ok(f"job done: {self.link.host.rows_done} rows knitted")

    def _state(self):
        if self.link is not None:
            self.out.state(self.link.host.state_sample())

    def _srv_pause(self, _req, resp):
        resp.success = self.link is not None
        resp.message = self.link.host.pause() if self.link else "no device"
        return resp

    def _srv_resume(self, _req, resp):
        if self.link is None:
            resp.success, resp.message = False, "no device"
            return resp
        data, events = self.link.host.resume(time.monotonic())
        self.link.write(data)
        self.out.publish(events)
        resp.success, resp.message = True, "resumed"
        return resp

    def _srv_next_row(self, req, resp):
        err = self.link.host.set_next_row(int(req.pattern_row)) if self.link else "no device"
        resp.success, resp.message = not err, err or f"pattern row {req.pattern_row} next"
        resp.row = self.link.host.rows_done if self.link else 0
        return resp

    def close(self):
        if self.link is not None:
            self.link.close()


def main(argv=None):
    return run(AyabNode, argv)


if __name__ == "__main__":
    main()
