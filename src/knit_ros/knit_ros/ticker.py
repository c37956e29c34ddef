"""Periodic work off the executor. Pure (threading only, no rclpy).

A node's timer calls ``kick()``; one thread runs ``fn()`` once per kick, and kicks that arrive while it runs
coalesce into one more run (no backlog). The executor stays free for the node's other callbacks meanwhile: the
sim node takes a new rest state, a service call or a parameter while a step is still factorizing.
"""
from __future__ import annotations

import threading
from typing import Callable, Optional


class Ticker:
    """``Ticker(fn, on_error)``: run ``fn()`` on a thread of its own after each ``kick()``; an exception out of
    ``fn`` goes to ``on_error(exc)`` and the thread goes on with the next kick."""

    def __init__(self, fn: Callable[[], None], on_error: Callable[[BaseException], None],
                 name: str = "ticker"):
        self._fn, self._on_error = fn, on_error
        self._kicked = threading.Event()
        self._stopped = False
        self.runs = 0
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def kick(self) -> None:
        self._kicked.set()

    def _loop(self):
        while True:
            self._kicked.wait()
            self._kicked.clear()
            if self._stopped:
                return
            try:
                self._fn()
            except Exception as exc:  # noqa: BLE001 - the node reports it and keeps ticking
                try:
                    self._on_error(exc)
                except Exception:  # noqa: BLE001 - e.g. reporting during shutdown: the thread must go on
                    pass
            self.runs += 1

    def close(self, timeout: Optional[float] = 10.0) -> bool:
        """Stop after the run in progress; True when the thread has ended within timeout."""
        self._stopped = True
        self._kicked.set()
        self._thread.join(timeout)
        return not self._thread.is_alive()
