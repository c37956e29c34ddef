"""Latest-wins work off the executor. Pure (threading only, no rclpy).

A node's callback ``submit()``s a job and returns at once; one worker thread runs jobs one at a time. A job
submitted while another is waiting replaces it (the waiting one is dropped, never run), and the result of a
job that was overtaken while it ran is dropped too, so a flood of inputs costs at most the job that is
running plus the newest one, and only the newest input's result is published.
"""
from __future__ import annotations

import threading
from typing import Any, Callable, Optional


class LatestWorker:
    """``submit(job, done, dropped=None)``: run ``job()`` on the worker thread, then ``done(result, error)``
    there too, unless a newer job was submitted meanwhile: then ``done`` is not called (the newer input wins)
    and ``dropped()`` is, if given (e.g. to answer a service request)."""

    def __init__(self, name: str = "worker"):
        self._cv = threading.Condition()
        self._pending: Optional[tuple] = None
        self._seq = 0            # id of the newest submitted job
        self._stopped = False
        self.busy = False
        self.dropped = 0          # jobs replaced before they ran, or whose result was overtaken
        self.completed = 0        # jobs whose done() was called
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: Callable[[], Any], done: Callable[[Any, Optional[BaseException]], None],
               dropped: Optional[Callable[[], None]] = None) -> int:
        with self._cv:
            replaced = self._pending
            if replaced is not None:
                self.dropped += 1
            self._seq += 1
            self._pending = (self._seq, job, done, dropped)
            self._cv.notify_all()  # the worker, and not only a wait_idle() caller
            seq = self._seq
        if replaced is not None and replaced[3] is not None:
            replaced[3]()
        return seq

    def idle(self) -> bool:
        with self._cv:
            return self._pending is None and not self.busy

    def wait_idle(self, timeout: float) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: self._pending is None and not self.busy, timeout)

    def _loop(self):
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._pending is not None or self._stopped)
                if self._stopped:
                    return
                seq, job, done, dropped = self._pending
                self._pending, self.busy = None, True
            result, error = None, None
            try:
                result = job()
            except BaseException as exc:  # noqa: BLE001 - handed to done(); the worker must survive
                error = exc
            with self._cv:
                stale = seq != self._seq
                if stale:
                    self.dropped += 1
            try:
                if not stale:
                    done(result, error)
                    self.completed += 1
                elif dropped is not None:
                    dropped()
            finally:
                with self._cv:
                    self.busy = False
                    self._cv.notify_all()

    def close(self, timeout: float = 2.0):
        with self._cv:
            self._stopped = True
            self._pending = None
            self._cv.notify_all()
        self._thread.join(timeout)
