"""Live pattern source: the last good topology and the file it watches. Pure (no ROS)."""
from __future__ import annotations

import ctypes
import hashlib
import os
import select
import struct
import sys
import threading
from dataclasses import dataclass

from .model import Topology


@dataclass(frozen=True)
class Outcome:
    ok: bool
    topology: Topology | None      # the new topology when ok
    error: Exception | None        # the parse error when not ok
    text: str = ""
    digest: str | None = None      # of the input, for PatternSource.commit


class PatternSource:
    """Parses edits; keeps the last good topology and its generation when an edit is bad."""

    def __init__(self, parse):
        self._parse = parse  # (text, format, source) -> Topology, raises PatternError
        self.topology: Topology | None = None
        self.text: str = ""
        self.generation = 0
        self._digest = None

    def load(self, data: str | bytes, source: str, fmt: str | None = None, *, force: bool = False,
             commit: bool = True) -> Outcome | None:
        """Parse data; None when it is byte-identical to the last good input (nothing to republish).
        commit=False leaves this source unchanged until ``commit(outcome)`` (a worker whose result may be
        overtaken by a newer input commits only the result it publishes)."""
        raw = data.encode() if isinstance(data, str) else bytes(data)
        digest = hashlib.sha256(raw + (fmt or "").encode()).hexdigest()
        if digest == self._digest and not force:
            return None
        try:
            topo = self._parse(raw, fmt or None, source)
        except Exception as exc:  # noqa: BLE001 - typed PatternError expected; anything else is a bug we report
            out = Outcome(False, None, exc, digest=digest)
        else:
            out = Outcome(True, topo, None, raw.decode("utf-8"), digest=digest)
        return self.commit(out) if commit else out

    def load_file(self, path: str, load_file, *, force: bool = False, commit: bool = True) -> Outcome | None:
        """Parse a pattern file with ``load_file(path)`` (knit_topology.library.load_file: its size limit and
        extension map); None when the file's bytes equal the last good input's."""
        try:
            topo = load_file(path)
            with open(path, "rb") as f:  # the text the message carries; load_file bounded its size
                raw = f.read()
        except Exception as exc:  # noqa: BLE001 - as in load()
            out = Outcome(False, None, exc, digest=None)
        else:
            digest = hashlib.sha256(raw).hexdigest()
            if digest == self._digest and not force:
                return None
            out = Outcome(True, topo, None, raw.decode("utf-8", errors="replace"), digest=digest)
        return self.commit(out) if commit else out

    def commit(self, out: Outcome | None) -> Outcome | None:
        """Make ``out`` this source's state: the last input seen and, when ok, the new good topology."""
        if out is None:
            return None
        self._digest = out.digest
        if out.ok:
            self.topology = out.topology
            self.text = out.text
            self.generation += 1
        return out


def reply(out: Outcome | None, exc: BaseException | None) -> tuple[bool, str]:
    """(success, message) of a load request whose parse ended with (out, exc); (None, None) = superseded."""
    if out is None and exc is None:
        return False, "superseded by a newer pattern before it was published"
    ok = bool(exc is None and out.ok)
    return ok, "ok" if ok else str(exc or out.error)


class FileWatch:
    """Cheap change detection by (mtime_ns, size, inode): a stat per poll, no extra dependency. Thread-safe: the
    poll timer and FileEvents may both ask."""

    def __init__(self, path: str):
        self.path = path
        self._sig = None
        self._lock = threading.Lock()

    def changed(self) -> bool:
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            sig = None
        else:
            sig = (st.st_mtime_ns, st.st_size, st.st_ino)
        with self._lock:
            if sig == self._sig:
                return False
            self._sig = sig
        return sig is not None


_IN_CLOSE_WRITE, _IN_MOVED_TO = 0x008, 0x080
_EVENT = struct.Struct("iIII")   # struct inotify_event: wd, mask, cookie, len (then len bytes of name)


class FileEvents:
    """Calls `callback()` on a thread of its own as soon as `path` is written and closed or renamed into place
    (an editor's save), by Linux inotify through libc: a save is seen at once rather than at the next poll.
    Where inotify is not to be had (not Linux, no watches left) `active` is False and the poll alone sees
    changes. The directory is watched, not the file: an atomic save replaces the file's inode."""

    def __init__(self, path: str, callback):
        self.active, self._fd, self._thread = False, -1, None
        self._name = os.fsencode(os.path.basename(path))
        if not sys.platform.startswith("linux"):
            return
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            fd = libc.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
        except (OSError, AttributeError):
            return
        if fd < 0:
            return
        if libc.inotify_add_watch(fd, os.fsencode(os.path.dirname(os.path.abspath(path))),
                                  _IN_CLOSE_WRITE | _IN_MOVED_TO) < 0:
            os.close(fd)
            return
        self._fd, self._callback = fd, callback
        self._wake_r, self._wake_w = os.pipe()
        self._thread = threading.Thread(target=self._run, name="pattern-file-events", daemon=True)
        self.active = True
        self._thread.start()

    def _ours(self, buf: bytes) -> bool:
        at = 0
        while at + _EVENT.size <= len(buf):
            _, _, _, n = _EVENT.unpack_from(buf, at)
            name = buf[at + _EVENT.size: at + _EVENT.size + n].rstrip(b"\0")
            if name == self._name:
                return True
            at += _EVENT.size + n
        return False

    def _run(self):
        while True:
            ready, _, _ = select.select([self._fd, self._wake_r], [], [])
            if self._wake_r in ready:
                return
            try:
                buf = os.read(self._fd, 64 * 1024)
            except BlockingIOError:
                continue
            if self._ours(buf):
                try:
                    self._callback()
                except Exception:  # noqa: BLE001 - the poll still sees the change; this thread must not die
                    pass

    def close(self):
        if self._thread is not None:
            os.write(self._wake_w, b"x")
            self._thread.join(5.0)
            for fd in (self._fd, self._wake_r, self._wake_w):
                os.close(fd)
            self._thread = None
