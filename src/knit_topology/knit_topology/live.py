"""Live pattern source: the last good topology and the file it watches. Pure (no ROS)."""
from __future__ import annotations

import hashlib
import os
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
    """Cheap change detection by (mtime_ns, size, inode): a stat per poll, no extra dependency."""

    def __init__(self, path: str):
        self.path = path
        self._sig = None

    def changed(self) -> bool:
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            sig = None
        else:
            sig = (st.st_mtime_ns, st.st_size, st.st_ino)
        if sig == self._sig:
            return False
        self._sig = sig
        return sig is not None
