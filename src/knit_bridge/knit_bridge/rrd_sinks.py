"""Where the bridge's Rerun data goes: live viewer and/or .rrd file. No rclpy.

viewer modes
    auto   spawn a native viewer if $DISPLAY (or $WAYLAND_DISPLAY) is set, else serve
    spawn  start `rerun --bind 127.0.0.1 --port P` (detached, it outlives the bridge) and stream to it
    serve  start `rerun --serve-web --bind 127.0.0.1 --port P --web-viewer-port W` (the SDK's own
           serve_grpc binds 0.0.0.0, so it is not used) and print the web and gRPC URLs
    none   no live viewer
``rrd_path`` non-empty adds a FileSink. close() flushes and disconnects, which writes the .rrd footer.

Split .rrd: a FileSink holds an index entry for everything it has written until its footer is written, so one
endless file grows the bridge's memory without bound (about 300 MB in the 1-hour soak). With ``max_size``
(bytes) or ``max_duration`` (s of wall time) set, ``maybe_split()`` closes the current file and continues in
``<stem>_1.rrd``, ``<stem>_2.rrd``, ... (the same recording: ``rerun <stem>*.rrd`` opens them as one; the blueprint is in the first).

Ports: a port something else listens on (another graph's viewer) is a PortError, never a connection to that
viewer; port 0 picks a free one. The viewer runs in its own process group (a Ctrl-C to the graph reaches the
bridge only, which flushes, disconnects and then stops its viewer: no transport errors) and dies with the
bridge (PR_SET_PDEATHSIG) unless it is a detached `spawn` viewer.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rerun as rr

from . import rrd_build
from .ports import BASE_GRPC_PORT, BASE_WEB_PORT, HOST, PortError, any_free_port, listening, port_free  # noqa: F401

VIEWER_MODES = ('auto', 'spawn', 'serve', 'none')


def part_path(first, k: int) -> Path:
    """Part k of a split .rrd: the first part is the path itself, then <stem>_1.rrd, <stem>_2.rrd, ..."""
    first = Path(first)
    return first if k == 0 else first.with_name(f'{first.stem}_{k}{first.suffix}')


def parts_on_disk(first) -> list[Path]:
    """The parts of a (possibly split) .rrd that exist, in order."""
    out = []
    while part_path(first, len(out)).is_file():
        out.append(part_path(first, len(out)))
    return out


def _die_with_parent():
    libc = ctypes.CDLL(None, use_errno=True)
    parent = os.getpid()

    def preexec():
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
        if os.getppid() != parent:
            os._exit(1)
    return preexec


def rerun_executable() -> str:
    """The viewer binary itself (not the bin/rerun Python wrapper, which would not pass on signals)."""
    try:
        import rerun_cli
        binary = Path(rerun_cli.__file__).with_name('rerun')
        if binary.is_file():
            return str(binary)
    except ImportError:
        pass
    cand = Path(sys.executable).with_name('rerun')
    if cand.exists():
        return str(cand)
    return shutil.which('rerun') or 'rerun'


def resolve_mode(viewer: str, env=None) -> str:
    env = os.environ if env is None else env
    if viewer not in VIEWER_MODES:
        raise ValueError(f'viewer must be one of {VIEWER_MODES}, got {viewer!r}')
    if viewer == 'auto':
        return 'spawn' if (env.get('DISPLAY') or env.get('WAYLAND_DISPLAY')) else 'serve'
    return viewer


def grpc_url(port: int) -> str:
    return f'rerun+http://127.0.0.1:{int(port)}/proxy'


def viewer_command(mode: str, grpc_port: int, web_port: int) -> list[str]:
    exe = rerun_executable()
    if mode == 'spawn':
        return [exe, '--bind', '127.0.0.1', '--port', str(grpc_port), '--expect-data-soon']
    if mode == 'serve':
        return [exe, '--serve-web', '--bind', '127.0.0.1', '--port', str(grpc_port),
                '--web-viewer-port', str(web_port)]
    raise ValueError(mode)


class Sinks:
    """Opens a RecordingStream's sinks; ``urls`` lists what a user can connect to."""

    def __init__(self, rec: rr.RecordingStream, viewer: str = 'auto', rrd_path: str = '',
                 grpc_port: int = BASE_GRPC_PORT, web_port: int = BASE_WEB_PORT, log=print,
                 memory_limit: str = '', start_timeout: float = 20.0, max_size: int = 0,
                 max_duration: float = 0.0):
        if not (max_size >= 0 and max_duration >= 0):
            raise ValueError(f'rrd split limits must be >= 0 (0 = never), got max_size={max_size!r} bytes, '
                             f'max_duration={max_duration!r} s')
        self.rec = rec
        self.max_size, self.max_duration = int(max_size), float(max_duration)
        self.mode = resolve_mode(viewer)
        self.rrd_path = str(rrd_path or '')
        self.server: subprocess.Popen | None = None
        self.urls: list[str] = []
        self.grpc_port, self.web_port = int(grpc_port), int(web_port)
        self.parts: list[Path] = [Path(self.rrd_path)] if self.rrd_path else []
        self._url = ''
        if self.mode in ('spawn', 'serve'):
            self._start_viewer(memory_limit, start_timeout, log)  # raises PortError before any sink is set
            url = self._url = grpc_url(self.grpc_port)
            if self.mode == 'serve':
                self.urls = [f'http://{HOST}:{self.web_port}/?url={url}', url]
                log(f'Rerun web viewer: http://{HOST}:{self.web_port}/?url={url}  '
                    f'(native viewer: rerun {url})')
            else:
                self.urls = [url]
        if self.rrd_path:
            Path(self.rrd_path).parent.mkdir(parents=True, exist_ok=True)
        self._set_sinks(with_blueprint=True)

    def _set_sinks(self, with_blueprint: bool) -> None:
        sinks = ([rr.FileSink(str(self.parts[-1]))] if self.parts else []) + ([rr.GrpcSink(self._url)]
                                                                               if self._url else [])
        self._part_started = time.monotonic()
        if sinks and with_blueprint:
            self.rec.set_sinks(*sinks, default_blueprint=rrd_build.blueprint())
        elif sinks:  # each blueprint sent stays in the SDK (~0.9 MB, measured): later parts use the first's
            self.rec.set_sinks(*sinks)
        else:
            self.rec.set_sinks()  # drop everything (no buffering in memory)

    def maybe_split(self) -> Path | None:
        """Start the next .rrd part when the current one is over max_size or max_duration; returns its path."""
        if not self.parts or not (self.max_size or self.max_duration):
            return None
        current = self.parts[-1]
        size = current.stat().st_size if current.exists() else 0
        if not ((self.max_size and size >= self.max_size) or
                (self.max_duration and time.monotonic() - self._part_started >= self.max_duration)):
            return None
        self.parts.append(part_path(self.parts[0], len(self.parts)))
        try:
            self.rec.flush(timeout_sec=10.0)
        except Exception:  # noqa: BLE001 - a lagging viewer must not stop the split (as in close())
            pass
        self._set_sinks(with_blueprint=False)  # the old FileSink is dropped: its footer written, its index freed
        return self.parts[-1]

    def _start_viewer(self, memory_limit: str, start_timeout: float, log) -> None:
        ports = [('grpc_port', self.grpc_port)] + ([('web_port', self.web_port)] if self.mode == 'serve' else [])
        for name, port in ports:
            if port == 0:
                port = any_free_port(avoid=(self.grpc_port, self.web_port))
                setattr(self, name, port)
            if not port_free(port):
                raise PortError(f'viewer port {HOST}:{port} is in use (another graph\'s viewer?): not '
                                f'streaming there. Set the bridge parameter `{name}` to a free port, or 0 to '
                                f'pick one (knit up picks free ports unless a parameter file sets them)')
        cmd = viewer_command(self.mode, self.grpc_port, self.web_port)
        if memory_limit:
            cmd += ['--server-memory-limit' if self.mode == 'serve' else '--memory-limit', str(memory_limit)]
        env = dict(os.environ)
        env.setdefault('RERUN_ANALYTICS', '0')
        # Own process group: a Ctrl-C to the graph reaches the bridge, which stops the viewer after its last
        # flush. serve: dies with the bridge; spawn: detached, the window stays open after the bridge stops.
        self.server = subprocess.Popen(
            cmd, env=env, stdin=subprocess.DEVNULL, start_new_session=True,
            preexec_fn=_die_with_parent() if self.mode == 'serve' else None,
            stdout=subprocess.DEVNULL if self.mode == 'spawn' else None)
        deadline = time.monotonic() + start_timeout
        while not listening(self.grpc_port):
            if self.server.poll() is not None:
                rc, self.server = self.server.returncode, None
                raise PortError(f'the viewer (`{" ".join(cmd[1:])}`) exited with status {rc} before '
                                f'listening on {HOST}:{self.grpc_port}; set the bridge parameter `grpc_port` '
                                f'to a free port, or 0 to pick one')
            if time.monotonic() > deadline:
                log(f'viewer not listening on {HOST}:{self.grpc_port} after {start_timeout:g} s; streaming '
                    f'to it when it is')
                break
            time.sleep(0.05)

    def close(self) -> None:
        try:
            self.rec.flush(timeout_sec=10.0)
        except Exception:  # noqa: BLE001 - a dead viewer must not keep the file from closing
            pass
        self.rec.disconnect()
        if self.server is not None and self.mode == 'serve':
            self.server.send_signal(signal.SIGINT)   # the viewer shuts down on SIGINT
            deadline = time.monotonic() + 5
            while self.server.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            if self.server.poll() is None:
                self.server.kill()
            self.server = None


def new_recording(recording_id: str | None = None) -> rr.RecordingStream:
    return rr.RecordingStream(rrd_build.APP_ID, recording_id=recording_id)
