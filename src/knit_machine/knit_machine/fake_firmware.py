"""A small fake AYAB firmware (API v6) for tests and demos without hardware.

``FakeFirmware`` is pure: ``receive(bytes)`` takes what the host wrote, ``tick(dt)`` moves the simulated carriage
and ``take_output()`` returns the bytes the firmware sends. It answers reqInfo, reqInit, reqStart, reqTest and
cnfLine like the firmware does (a bad CRC on reqInit/reqStart gets checksum_error, a cnfLine with a bad CRC or the
wrong line number is ignored and the line requested again), then requests lines (reqLine) each time its carriage
has crossed the working needles plus the end-of-line offset, reporting indState while it moves.

``serve_pty()`` runs it on a pseudo-terminal and returns the slave's path for a serial client:

    python -m knit_machine.fake_firmware [--speed NEEDLES_PER_S]    # prints the device path, Ctrl-C stops
"""
from __future__ import annotations

import os
import select
import threading
import time

from . import ayab
from .ayab import ProtocolError, frame

WAIT, INIT, READY, KNIT, TEST, ERROR = range(6)


class FakeFirmware:
    def __init__(self, speed: float = 2000.0, report_every: int = 4, suffix: str = "knit-twin-fake",
                 version=(1, 0, 0)):
        self.speed = float(speed)            # carriage speed, needles/s
        self.report_every = int(report_every)
        self.suffix, self.version = suffix, version
        self.state = WAIT
        self.machine = None
        self.start = self.stop = 0
        self.continuous = False
        self._dec = ayab.SlipDecoder()
        self._out = bytearray()
        self.requested: int | None = None    # line number (mod 256) asked for and not yet answered
        self.line: bytes | None = None       # bitmap being knitted
        self.last = False
        self.position = 0.0                  # carriage centre, needles
        self.direction = ayab.RIGHT
        self._target = 0.0
        self._since_report = 0.0
        self.lines_knitted = 0
        self.received: list[str] = []        # names of the messages received (tests)
        self.errors: list[str] = []

    # -- host -> firmware ----------------------------------------------------------------------------------------
    def receive(self, data: bytes) -> None:
        try:
            frames = self._dec.feed(data)
        except ProtocolError as exc:
            self.errors.append(str(exc))
            return
        for f in frames:
            try:
                self._handle(ayab.decode(f))
            except ProtocolError as exc:
                self.errors.append(str(exc))
                if f and f[0] == 0x01:
                    self._send("cnfStart", error=0x04 if exc.code == "checksum" else 0x01)
                elif f and f[0] == 0x05:
                    self._send("cnfInit", error=0x04 if exc.code == "checksum" else 0x01)
                elif f and f[0] == 0x42 and self.requested is not None:
                    self._send("reqLine", line=self.requested, error=0x04 if exc.code == "checksum" else 0x01)

    def _handle(self, m: ayab.Msg) -> None:
        self.received.append(m.name)
        if m.name == "reqInfo":
            self._send("cnfInfo", api=ayab.API_VERSION, major=self.version[0], minor=self.version[1],
                       patch=self.version[2], suffix=self.suffix)
        elif m.name == "reqInit":
            if m["machine"] not in ayab.NUM_NEEDLES:
                self._send("cnfInit", error=0x10)
                return
            self.machine = m["machine"]
            self.state = INIT
            self._send("cnfInit", error=0)
            # the carriage passes a turn mark: the firmware is ready and says so
            self.state = READY
            self._state_report()
        elif m.name == "reqStart":
            if self.state != READY:
                self._send("cnfStart", error=0xE0 if self.state == INIT else 0xEF)
                return
            n = ayab.NUM_NEEDLES[self.machine]
            if not (m["start_needle"] <= m["stop_needle"] < n):
                self._send("cnfStart", error=0x11)
                return
            self.start, self.stop = m["start_needle"], m["stop_needle"]
            self.continuous = bool(m["flags"] & 1)
            self.state = KNIT
            self.position = self.start - ayab.END_OF_LINE_OFFSET[self.machine]
            self.direction = ayab.RIGHT
            self._send("cnfStart", error=0)
            self._request(0)
        elif m.name == "cnfLine":
            if self.state != KNIT or self.requested is None or m["line"] != self.requested \
                    or len(m["bitmap"]) != ayab.LINE_BYTES[self.machine]:
                return  # the firmware ignores a line it did not ask for
            self.requested = None
            self.line = m["bitmap"]
            self.last = bool(m["flags"] & 1)
            eol = ayab.END_OF_LINE_OFFSET[self.machine]
            self._target = self.stop + eol if self.direction == ayab.RIGHT else self.start - eol
        elif m.name == "reqTest":
            self.state = TEST
            self._send("cnfTest", error=0)

    # -- firmware -> host ----------------------------------------------------------------------------------------
    def _send(self, name, **fields):
        self._out += frame(name, **fields)

    def _request(self, line: int):
        self.requested = line % 256
        self._send("reqLine", line=self.requested, error=0)

    def _state_report(self):
        m = self.machine if self.machine is not None else 0
        pos = int(round(self.position)) + ayab.END_OFFSET[m]
        self._send("indState", error=0, state=self.state, hall_left=512, hall_right=512, carriage=0,
                   position=max(0, min(255, pos)), direction=self.direction)

    def take_output(self) -> bytes:
        out, self._out = bytes(self._out), bytearray()
        return out

    def tick(self, dt: float) -> None:
        if self.state != KNIT or self.line is None:
            return
        step = self.speed * dt
        sign = 1 if self.direction == ayab.RIGHT else -1
        remaining = (self._target - self.position) * sign
        move = min(step, max(remaining, 0.0))
        self.position += sign * move
        self._since_report += move
        if self.continuous and self._since_report >= self.report_every:
            self._since_report = 0.0
            self._state_report()
        if move >= remaining:  # the line is knitted: the carriage turns
            self.lines_knitted += 1
            self.line = None
            self.direction = ayab.LEFT if self.direction == ayab.RIGHT else ayab.RIGHT
            if self.continuous:
                self._state_report()
            if self.last:
                self.state = READY
                self._state_report()
            else:
                self._request(self.lines_knitted)


def serve_pty(fw: FakeFirmware | None = None, period: float = 0.002):
    """Run a firmware on a new pseudo-terminal in a daemon thread. Returns (slave path, firmware, stop())."""
    import tty

    fw = fw or FakeFirmware()
    master, slave = os.openpty()
    tty.setraw(slave)  # bytes through unchanged, no echo
    path = os.ttyname(slave)
    stop_flag = threading.Event()

    def loop():
        last = time.monotonic()
        while not stop_flag.is_set():
            r, _, _ = select.select([master], [], [], period)
            if r:
                try:
                    data = os.read(master, 4096)
                except OSError:
                    break
                fw.receive(data)
            now = time.monotonic()
            fw.tick(now - last)
            last = now
            out = fw.take_output()
            if out:
                try:
                    os.write(master, out)
                except OSError:
                    break

    th = threading.Thread(target=loop, name="fake-ayab", daemon=True)
    th.start()

    def stop():
        stop_flag.set()
        th.join(timeout=2.0)
        for fd in (master, slave):
            try:
                os.close(fd)
            except OSError:
                pass
    return path, fw, stop


def main(argv=None):
    import argparse
    import signal

    ap = argparse.ArgumentParser(prog="fake_ayab", description="A fake AYAB firmware on a pseudo-terminal.")
    ap.add_argument("--speed", type=float, default=200.0, help="carriage speed, needles/s (default 200)")
    args = ap.parse_args(argv)
    path, fw, stop = serve_pty(FakeFirmware(speed=args.speed))
    print(path, flush=True)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        done.wait()
    except KeyboardInterrupt:
        pass
    stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
