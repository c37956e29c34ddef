"""An AyabHost on a serial port (pyserial): the adapter node's whole I/O, usable without ROS.

    link = AyabLink("/dev/ttyACM0", host)      # a real Arduino running the AYAB firmware
    link.open(); events = link.poll(now)         # call poll often (the node: every 10 ms)
"""
from __future__ import annotations

import time

from .ayab import BAUD
from .ayab_host import AyabHost
from .events import CRITICAL, Event


class AyabLink:
    def __init__(self, port: str, host: AyabHost, baud: int = BAUD):
        self.port, self.host, self.baud = port, host, baud
        self.serial = None
        self.error = ""

    def open(self) -> list[Event]:
        import serial  # pyserial

        try:
            # Opening an Arduino's port resets it; AYAB desktop waits for the boot loader the same way.
            self.serial = serial.Serial(self.port, self.baud, timeout=0, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            self.error = f"cannot open {self.port}: {exc}"
            return [self.host._fault(time.monotonic(), CRITICAL, "DEVICE", self.error)]
        self.serial.write(self.host.connect())
        return []

    def poll(self, now: float | None = None) -> list[Event]:
        """Read what arrived, answer it, return the machine events. A lost device is one CRITICAL fault."""
        if self.serial is None:
            return []
        now = time.monotonic() if now is None else now
        try:
            n = self.serial.in_waiting
            data = self.serial.read(n) if n else b""
        except OSError as exc:
            return self._lost(now, exc)
        if not data:
            return []
        out, events = self.host.feed(data, now)
        if out:
            self.write(out)
        return events

    def write(self, data: bytes) -> None:
        if self.serial is not None and data:
            self.serial.write(data)

    def _lost(self, now, exc) -> list[Event]:
        self.close()
        self.error = f"{self.port}: device lost ({exc})"
        return [self.host._fault(now, CRITICAL, "DEVICE", self.error)]

    def close(self) -> None:
        if self.serial is not None:
            try:
                self.serial.close()
            except OSError:
                pass
            self.serial = None
