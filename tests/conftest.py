"""Shared test setup: an isolated ROS domain per test, no network discovery, no rerun analytics.

Every test gets (autouse) its own ROS_DOMAIN_ID, held by an flock on a file per id, so concurrent pytest
runs on this machine (other engineers, CI) never share a domain. The ``child_env`` fixture builds the
environment for processes a test starts. ROS-needing tests use the ``ros`` fixture: it FAILS, never
skips, when the workspace is not sourced. (Fixtures, because tests cannot import conftest by name.)
"""
import fcntl
import importlib.util
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / 'fixtures'

# 0 is everyone's default domain; 1..101 are valid with the default port mapping on Linux.
DOMAIN_IDS = range(1, 102)
_LOCK_DIR = Path(tempfile.gettempdir()) / 'knit-ros-domain-locks'

# In-tree fallback: a package of src/ that is not installed (workspace not built/sourced yet) is made
# importable from its source dir. Appended, so a sourced install always wins.
_EXTRA_PATH = []
for _pkg in sorted((REPO / 'src').glob('*/setup.py')):
    _name = _pkg.parent.name
    if importlib.util.find_spec(_name) is None and (_pkg.parent / _name).is_dir():
        sys.path.append(str(_pkg.parent))
        _EXTRA_PATH.append(str(_pkg.parent))


def _acquire_domain_id():
    """Lock and return a free domain id; start from the pid so concurrent runs rarely contend."""
    _LOCK_DIR.mkdir(exist_ok=True)
    ids = list(DOMAIN_IDS)
    start = os.getpid() % len(ids)
    for domain_id in ids[start:] + ids[:start]:
        f = open(_LOCK_DIR / f'{domain_id}.lock', 'w')
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        return domain_id, f
    raise RuntimeError(f'all ROS domain ids {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} are in use')


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch):
    """A unique ROS_DOMAIN_ID for this test (returned), LOCALHOST discovery, rerun analytics off."""
    domain_id, lock = _acquire_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
    # rerun 0.41 (re_analytics) sends no analytics when CI is set at all; FORCE_RERUN_ANALYTICS overrides.
    monkeypatch.setenv('CI', os.environ.get('CI') or 'true')
    monkeypatch.delenv('FORCE_RERUN_ANALYTICS', raising=False)
    if _EXTRA_PATH:
        monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
            [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p] + _EXTRA_PATH))
    try:
        yield domain_id
    finally:
        lock.close()  # releases the flock


@pytest.fixture
def spare_ros_domain(ros_domain):
    """A second locked domain id, different from the test's own (for isolation tests)."""
    domain_id, lock = _acquire_domain_id()
    try:
        yield domain_id
    finally:
        lock.close()


def make_child_env(**extra):
    """Environment for a process started by a test: the test's isolated settings plus ``extra``."""
    env = dict(os.environ)
    env['PYTHONUNBUFFERED'] = '1'
    env.update({k: str(v) for k, v in extra.items()})
    return env


@pytest.fixture
def child_env(ros_domain):
    """``child_env(**extra) -> dict``: see make_child_env (tests can't import conftest by name)."""
    return make_child_env


@pytest.fixture
def fixtures_dir():
    return FIXTURES


@pytest.fixture
def ros():
    """Require the sourced workspace (knit_interfaces, rclpy); fail with the fix, do not skip."""
    for module in ('rclpy', 'knit_interfaces.msg'):
        try:
            importlib.import_module(module)
        except ImportError as exc:
            pytest.fail(f'{module} is not importable ({exc}); run the tests after '
                        f'`source ros_ws/install/setup.bash` (make test does)', pytrace=False)


class KnitProcess:
    """``python -m knit_cli up ARGS`` as a real process; its output lines are collected by a thread."""

    DEADLINE = 30.0  # upper bound for anything to show up; never waited for when things work

    def __init__(self, env, *args):
        self.proc = subprocess.Popen([sys.executable, '-m', 'knit_cli', 'up', *args], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines = queue.Queue()
        self.seen = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip('\n'))

    def wait_for(self, count, marker, timeout=DEADLINE):
        """Collect lines until ``count`` of them contain ``marker``; return those lines."""
        deadline = time.monotonic() + timeout
        while sum(marker in line for line in self.seen) < count:
            left = deadline - time.monotonic()
            if left <= 0 or (self.proc.poll() is not None and self.lines.empty() and not self.reader.is_alive()):
                pytest.fail(f'waited for {count} x {marker!r} (knit up rc={self.proc.poll()}); output:\n'
                            + '\n'.join(self.seen), pytrace=False)
            try:
                self.seen.append(self.lines.get(timeout=min(left, 0.2)))
            except queue.Empty:
                pass
        return [line for line in self.seen if marker in line]

    def finish(self, timeout=DEADLINE):
        """Wait for knit up to exit; return (exit status, all output)."""
        rc = self.proc.wait(timeout)
        self.reader.join(timeout)  # EOF: every writer of the pipe is gone
        while not self.lines.empty():
            self.seen.append(self.lines.get())
        return rc, '\n'.join(self.seen)

    def stop(self):
        """Teardown: Ctrl-C, then SIGKILL if knit up does not return (its watchdog cleans up then)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(self.DEADLINE)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.proc.wait(self.DEADLINE)


@pytest.fixture
def knit_up(child_env):
    """``knit_up(*args) -> KnitProcess``; every process started is stopped at teardown."""
    started = []

    def start(*args, **env):
        k = KnitProcess(child_env(**env), *args)
        started.append(k)
        return k

    yield start
    for k in started:
        k.stop()
