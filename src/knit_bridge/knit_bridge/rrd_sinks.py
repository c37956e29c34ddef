"""Where the bridge's Rerun data goes: live viewer and/or .rrd file. No rclpy.

viewer modes
    auto   spawn a native viewer if $DISPLAY (or $WAYLAND_DISPLAY) is set, else serve
    spawn  start `rerun --bind 127.0.0.1 --port P` (detached, it outlives the bridge) and stream to it;
           if a viewer already listens on P, the bridge just connects to it
    serve  start `rerun --serve-web --bind 127.0.0.1 --port P --web-viewer-port W` (the SDK's own
           serve_grpc binds 0.0.0.0, so it is not used) and print the web and gRPC URLs
    none   no live viewer
``rrd_path`` non-empty adds a FileSink. close() flushes and disconnects, which writes the .rrd footer.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rerun as rr

from . import rrd_build

VIEWER_MODES = ('auto', 'spawn', 'serve', 'none')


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
                 grpc_port: int = 9876, web_port: int = 9090, log=print):
        self.rec = rec
        self.mode = resolve_mode(viewer)
        self.rrd_path = str(rrd_path or '')
        self.server: subprocess.Popen | None = None
        self.urls: list[str] = []
        sinks = []
        if self.rrd_path:
            Path(self.rrd_path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(self.rrd_path))
        if self.mode in ('spawn', 'serve'):
            cmd = viewer_command(self.mode, grpc_port, web_port)
            env = dict(os.environ)
            env.setdefault('RERUN_ANALYTICS', '0')
            # spawn: detached session so the viewer stays open after the bridge stops
            self.server = subprocess.Popen(
                cmd, env=env, stdin=subprocess.DEVNULL, start_new_session=(self.mode == 'spawn'),
                stdout=subprocess.DEVNULL if self.mode == 'spawn' else None)
            url = grpc_url(grpc_port)
            sinks.append(rr.GrpcSink(url))
            if self.mode == 'serve':
                self.urls = [f'http://127.0.0.1:{web_port}/?url={url}', url]
                log(f'Rerun web viewer: http://127.0.0.1:{web_port}/?url={url}  '
                    f'(native viewer: rerun {url})')
            else:
                self.urls = [url]
        if sinks:
            rec.set_sinks(*sinks, default_blueprint=rrd_build.blueprint())
        else:
            rec.set_sinks()  # drop everything (no buffering in memory)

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
