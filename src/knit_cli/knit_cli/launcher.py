"""A small process supervisor: one child process per node, prefixed output, clean shutdown.

Pure Python (no rclpy), Linux only (prctl, /proc). The shutdown policy is ros2/launch's: SIGINT, wait
``sigint_timeout``, SIGTERM, wait ``sigterm_timeout``, SIGKILL - applied to each child's whole process group.

Orphan freedom has two layers, because a SIGKILLed supervisor runs no code:
  * every child gets PR_SET_PDEATHSIG (SIGTERM by default, so rclpy nodes still shut down cleanly);
  * a watchdog process (plain ``python -S``, no ROS) holds a pipe to the supervisor. If the pipe closes
    without the "done" word, the supervisor died: it sends SIGTERM to every child process group, then
    SIGKILL to what is still there. This also catches grandchildren and children that ignore SIGTERM.
"""
from __future__ import annotations

import ctypes
import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Callable, Dict, List, Mapping, Optional, Sequence, TextIO

PR_SET_PDEATHSIG = 1

# The watchdog runs as ``python -I -S -c`` so it imports nothing from the venv (no ROS re-exec, fast start).
# Protocol on its stdin: one "pgid N" line per child group, then "done" on a clean supervisor exit.
WATCHDOG_SOURCE = r'''
import os, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the supervisor's job
signal.signal(signal.SIGTERM, signal.SIG_IGN)  # live until the supervisor's pipe closes
sigterm_timeout = float(sys.argv[1])
def alive(pgids):
    found = set()
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open('/proc/%s/stat' % entry) as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if fields[0] != 'Z' and int(fields[2]) in pgids:
            found.add(int(fields[2]))
    return found
pgids, done = set(), False
for line in sys.stdin:
    word = line.split()
    if word[:1] == ['pgid']:
        pgids.add(int(word[1]))
    elif word[:1] == ['done']:
        done = True
if not done and pgids:
    for sig, wait in ((signal.SIGTERM, sigterm_timeout), (signal.SIGKILL, 2.0)):
        for g in alive(pgids):
            try:
                os.killpg(g, sig)
            except OSError:
                pass
        deadline = time.monotonic() + wait
        while alive(pgids) and time.monotonic() < deadline:
            time.sleep(0.05)
'''


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    """One child process. ``env`` is the complete environment (None: inherit the supervisor's)."""

    name: str
    argv: Sequence[str]
    env: Optional[Mapping[str, str]] = None
    oneshot: bool = False  # may exit 0 on its own without bringing the graph down
    cwd: Optional[str] = None


@dataclasses.dataclass
class ChildResult:
    returncode: Optional[int] = None  # negative: killed by that signal (subprocess convention)
    signals_sent: List[str] = dataclasses.field(default_factory=list)
    unexpected: bool = False


def describe_exit(returncode: int) -> str:
    if returncode < 0:
        try:
            return f'killed by signal {signal.Signals(-returncode).name}'
        except ValueError:
            return f'killed by signal {-returncode}'
    return f'exit code {returncode}'


def live_process_groups(pgids) -> set:
    """Process groups among ``pgids`` that still have a non-zombie member (scans /proc)."""
    pgids = set(pgids)
    found = set()
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if fields[0] != 'Z' and int(fields[2]) in pgids:
            found.add(int(fields[2]))
    return found


def _make_preexec(death_signal: int, parent_pid: int) -> Callable[[], None]:
    # Resolve libc before fork: the child should do as little as possible between fork and exec.
    libc = ctypes.CDLL(None, use_errno=True)
    prctl = libc.prctl

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, death_signal, 0, 0, 0)
        if os.getppid() != parent_pid:  # the supervisor died before prctl took effect
            os._exit(1)

    return preexec


class Supervisor:
    """Run ``specs`` as child processes until shutdown; ``run()`` returns the exit status for the CLI.

    Returns 0 after a requested shutdown (signal, ``request_shutdown()``, ``duration``) or when every node
    was ``oneshot`` and finished with 0; returns 1 if a node died unexpectedly or could not be started.
    ``run()`` must stay in the thread that started the children (PR_SET_PDEATHSIG follows that thread).
    """

    def __init__(self, specs: Sequence[NodeSpec], sigint_timeout: float = 5.0, sigterm_timeout: float = 5.0,
                 sigkill_timeout: float = 5.0, duration: Optional[float] = None,
                 death_signal: int = signal.SIGTERM, watchdog: bool = True,
                 out: Optional[TextIO] = None, err: Optional[TextIO] = None, poll_interval: float = 0.05):
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f'duplicate node names: {names}')
        self.specs = list(specs)
        self.sigint_timeout = sigint_timeout
        self.sigterm_timeout = sigterm_timeout
        self.sigkill_timeout = sigkill_timeout
        self.duration = duration
        self.death_signal = death_signal
        self.use_watchdog = watchdog
        self.out = out if out is not None else sys.stdout
        self.err = err if err is not None else sys.stderr
        self.poll_interval = poll_interval
        self.results: Dict[str, ChildResult] = {s.name: ChildResult() for s in specs}
        self.events: List[tuple] = []  # (node name, action) in order, e.g. ('sim', 'SIGTERM')
        self._procs: Dict[str, subprocess.Popen] = {}
        self._readers: List[threading.Thread] = []
        self._write_lock = threading.Lock()
        self._wake = threading.Event()
        self._shutdown_requests = 0
        self._watchdog: Optional[subprocess.Popen] = None

    # --- public control -------------------------------------------------------------------------------
    def request_shutdown(self) -> None:
        """Begin shutdown (thread- and signal-safe). A second request skips the current wait."""
        self._shutdown_requests += 1
        self._wake.set()

    @property
    def pids(self) -> Dict[str, int]:
        return {name: p.pid for name, p in self._procs.items()}

    def run(self, install_signal_handlers: bool = True) -> int:
        previous = {}
        if install_signal_handlers:
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: terminal closed
                previous[sig] = signal.signal(sig, lambda *_: self.request_shutdown())
        try:
            return self._run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    # --- internals -----------------------------------------------------------------------------------
    def _say(self, text: str) -> None:
        with self._write_lock:
            try:
                self.err.write(f'knit: {text}\n')
                self.err.flush()
            except (OSError, ValueError):
                pass

    def _event(self, name: str, action: str) -> None:
        self.events.append((name, action))

    def _start_watchdog(self) -> None:
        self._watchdog = subprocess.Popen(
            [sys.executable, '-I', '-S', '-c', WATCHDOG_SOURCE, str(self.sigterm_timeout)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, process_group=0, close_fds=True, text=True)

    def _tell_watchdog(self, line: str) -> None:
        if self._watchdog is not None:
            try:
                self._watchdog.stdin.write(line + '\n')
                self._watchdog.stdin.flush()
            except OSError:
                pass

    def _stop_watchdog(self) -> None:
        if self._watchdog is None:
            return
        self._tell_watchdog('done')
        try:
            self._watchdog.stdin.close()
        except OSError:
            pass
        try:
            self._watchdog.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._watchdog.kill()
            self._watchdog.wait()

    def _spawn(self, spec: NodeSpec) -> bool:
        try:
            proc = subprocess.Popen(
                list(spec.argv), env=None if spec.env is None else dict(spec.env), cwd=spec.cwd,
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                process_group=0, close_fds=True,
                preexec_fn=_make_preexec(self.death_signal, os.getpid()))
        except OSError as exc:
            self._say(f"node '{spec.name}' could not be started: {exc}")
            self.results[spec.name].unexpected = True
            return False
        self._procs[spec.name] = proc
        self._tell_watchdog(f'pgid {proc.pid}')  # process_group=0: pgid == pid
        self._event(spec.name, 'started')
        return True

    def _pump(self, name: str, stream, sink: TextIO) -> None:
        prefix = f'[{name}] '
        for raw in iter(stream.readline, b''):
            line = raw.decode('utf-8', errors='replace').rstrip('\n')
            with self._write_lock:
                try:
                    sink.write(prefix + line + '\n')
                    sink.flush()
                except (OSError, ValueError):  # e.g. `knit up | head` closed: keep draining, or the child blocks
                    pass
        stream.close()

    def _run(self) -> int:
        if self.use_watchdog:
            self._start_watchdog()
        failed = False
        try:
            # Spawn everything before starting reader threads: fork with preexec_fn is safest single-threaded.
            for spec in self.specs:
                if not self._spawn(spec):
                    failed = True
                    break
            for name, proc in self._procs.items():
                for stream, sink in ((proc.stdout, self.out), (proc.stderr, self.err)):
                    t = threading.Thread(target=self._pump, args=(name, stream, sink), daemon=True)
                    t.start()
                    self._readers.append(t)
            if not failed:
                failed = self._watch()
            self._shutdown()
        finally:
            for t in self._readers:
                t.join(timeout=2.0)  # a grandchild may still hold the pipe open; don't hang on it
            self._stop_watchdog()
        return 1 if failed else 0

    def _watch(self) -> bool:
        """Wait until shutdown is due; True if it is because a node died."""
        deadline = None if self.duration is None else time.monotonic() + self.duration
        finished = set()
        while True:
            if self._shutdown_requests:
                return False
            for spec in self.specs:
                proc = self._procs[spec.name]
                if spec.name in finished or proc.poll() is None:
                    continue
                finished.add(spec.name)
                result = self.results[spec.name]
                result.returncode = proc.returncode
                self._event(spec.name, 'exited')
                if spec.oneshot and proc.returncode == 0:
                    self._say(f"node '{spec.name}' finished")
                    continue
                result.unexpected = True
                self._say(f"node '{spec.name}' died ({describe_exit(proc.returncode)})")
                return True
            if len(finished) == len(self.specs):
                return False
            timeout = self.poll_interval
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    self._say(f'duration of {self.duration:g} s reached, shutting down')
                    return False
                timeout = min(timeout, left)
            self._wake.wait(timeout)
            self._wake.clear()

    def _shutdown(self) -> None:
        pgids = {name: proc.pid for name, proc in self._procs.items()}
        if not pgids:
            return
        requests_at_start = self._shutdown_requests
        steps = ((signal.SIGINT, self.sigint_timeout), (signal.SIGTERM, self.sigterm_timeout),
                 (signal.SIGKILL, self.sigkill_timeout))
        for i, (sig, timeout) in enumerate(steps):
            alive = self._alive(pgids)
            if not alive:
                break
            if i > 0:
                self._say(f"{', '.join(repr(n) for n in alive)} still running after "
                          f'{steps[i - 1][0].name}, sending {sig.name}')
            for name in alive:
                self.results[name].signals_sent.append(sig.name)
                self._event(name, sig.name)
                try:
                    os.killpg(pgids[name], sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout
            while self._alive(pgids) and time.monotonic() < deadline:
                if self._shutdown_requests > requests_at_start:  # repeated Ctrl-C: escalate now
                    requests_at_start = self._shutdown_requests
                    break
                self._wake.wait(self.poll_interval)
                self._wake.clear()
        for name in self._alive(pgids):
            self._say(f"node '{name}' survived SIGKILL (process group {pgids[name]})")

    def _alive(self, pgids: Dict[str, int]) -> List[str]:
        """Names whose process or process group is still running; reaps exited children."""
        groups = live_process_groups(pgids.values())
        alive = []
        for name, pgid in pgids.items():
            proc = self._procs[name]
            if proc.poll() is not None and self.results[name].returncode is None:
                self.results[name].returncode = proc.returncode
                self._event(name, 'exited')
            if proc.returncode is None or pgid in groups:
                alive.append(name)
        return alive
