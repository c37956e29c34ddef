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
from .ayab_host import AyabHost, rows_from_program
from .ayab_link import AyabLink
from .events import DONE, SEQUENCED
from .nodeutil import EventPublisher


class AyabNode(Node):
    def __init__(self):
        super().__init__("ayab")
        d = self.declare_parameter
        d("port", "/dev/ttyACM0")       # serial device of the AYAB Arduino
        d("machine", "KH910")           # KH910, KH930 or KH270
        d("pattern_file", "")           # alphabet .knit with front stitches (g), tucks (v) or misses (-)
        d("tying", "jersey")
        d("start_needle", -1)           # leftmost needle of the work (0 = leftmost of the bed); -1 = centred
        d("rows", 0)                    # rows to knit (0 = the pattern's rows once)
        d("cam", "")                    # knit / tuck / slip; "" = what the pattern needs
        d("gauge", 4.5)                 # needles per inch (KH9xx standard gauge: 4.5 mm pitch)
        d("poll_rate", 200.0)           # Hz of serial polling
        d("state_rate", 20.0)           # Hz of MachineState samples
        d("min_subscribers", 1)         # machine events are not latched: open the device once this many listen on
        d("start_timeout", 10.0)        # every event topic (twin, recorder, rerun), or after this long (s)
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        self.status = StatusReporter(self)
        self.out = EventPublisher(self, self.status)
        self.link = None
        self._done = False
        try:
            path = g("pattern_file")
            program = prog_mod.load_file(path) if path else prog_mod.load_named(g("tying"))
            rows, cam, width = rows_from_program(program, g("cam") or None)
            host = AyabHost(rows, width, machine=g("machine"), start_needle=None if g("start_needle") < 0
                            else int(g("start_needle")), cam=cam, n_rows=int(g("rows")) or None,
                            gauge=float(g("gauge")))
        except (ValueError, OSError, KeyError) as exc:
            self.status.error(getattr(exc, "code", "bad_job"), f"no job: {exc}", source=g("pattern_file") or g("tying"))
            return
        self.link = AyabLink(g("port"), host)
        self._job = (f"{g('machine')} on {g('port')}: {len(rows)} pattern rows, needles {host.start}..{host.stop}, "
                     f"{cam} cam")
        self._opened = False
        self._since = time.monotonic()
        self.create_service(Trigger, "~/pause", self._srv_pause)
        self.create_service(Trigger, "~/resume", self._srv_resume)
        self.create_service(SetNextRow, "~/set_next_row", self._srv_next_row)
        self.create_timer(1.0 / float(g("poll_rate")), self._poll)
        self.create_timer(1.0 / float(g("state_rate")), self._state)
        self.create_timer(1.0, lambda: self.out.heartbeat(self.link.host.state_sample(), self.link.host.fault_message))

    def _open(self):
        want = int(self.get_parameter("min_subscribers").value)
        have = min(self.out.pubs[k].get_subscription_count() for k in SEQUENCED)
        if have < want and time.monotonic() - self._since < float(self.get_parameter("start_timeout").value):
            return
        self._opened = True
        self.out.publish(self.link.open())
        if not self.link.error:
            self.status.ok(f"{self._job}; waiting for the firmware", source=self.link.port)

    def _poll(self):
        if self.link is not None and not self._opened:
            self._open()
        if self.link is None or self.link.serial is None:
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
