"""The launcher's shutdown escalation, orphan freedom, failure reporting and output prefixing.

Dummy children (tests/fixtures/dummy_child.py) stand in for nodes; no ROS needed.
"""
import io
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from knit_cli import graph
from knit_cli.launcher import NodeSpec, Supervisor, live_process_groups

FIXTURES = Path(__file__).resolve().parent / 'fixtures'
DEADLINE = 30.0  # generous upper bound for anything to happen; tests never wait for it when things work


class Capture(io.TextIOBase):
    """A thread-safe text sink whose content a test can poll."""

    def __init__(self):
        self._lock = threading.Lock()
        self._parts = []

    def write(self, s):
        with self._lock:
            self._parts.append(s)
        return len(s)

    @property
    def text(self):
        with self._lock:
            return ''.join(self._parts)


def poll_until(predicate, what, timeout=DEADLINE):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    pytest.fail(f'timed out after {timeout} s waiting for {what}')


def process_gone(pid):
    """True if pid no longer exists or is a zombie (nothing left of it but an exit status)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] == 'Z'
    except FileNotFoundError:
        return True


@pytest.fixture
def dummy(child_env):
    def make(name, *args, oneshot=False):
        return NodeSpec(name, [sys.executable, str(FIXTURES / 'dummy_child.py'), *args], env=child_env(),
                        oneshot=oneshot)
    return make


def start_in_thread(sup):
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault('rc', sup.run(install_signal_handlers=False)))
    thread.start()
    return thread, result


def finish(thread, result):
    thread.join(DEADLINE)
    assert not thread.is_alive(), 'supervisor did not return'
    return result['rc']


def test_escalation_sigint_then_sigterm_then_sigkill_and_no_group_survives(dummy):
    specs = [dummy('polite', '--mode', 'sigint'), dummy('termish', '--mode', 'sigterm'),
             dummy('stubborn', '--mode', 'stubborn'), dummy('family', '--mode', 'grandchild')]
    out, err = Capture(), Capture()
    sup = Supervisor(specs, sigint_timeout=1.5, sigterm_timeout=1.5, out=out, err=err, watchdog=False)
    thread, result = start_in_thread(sup)
    poll_until(lambda: out.text.count('ready pid=') == 4, 'all children ready')
    pids = dict(sup.pids)
    grandchild = int(out.text.split('[family] grandchild pid=')[1].split()[0])
    sup.request_shutdown()
    assert finish(thread, result) == 0

    sent = {name: [a for n, a in sup.events if n == name and a.startswith('SIG')] for name in pids}
    assert sent == {'polite': ['SIGINT'], 'termish': ['SIGINT', 'SIGTERM'],
                    'stubborn': ['SIGINT', 'SIGTERM', 'SIGKILL'],
                    'family': ['SIGINT', 'SIGTERM']}  # the leader left on SIGINT, its grandchild did not
    # Order across the whole run: every SIGINT precedes every SIGTERM precedes the SIGKILL.
    order = [a for _, a in sup.events if a.startswith('SIG')]
    assert order == sorted(order, key=['SIGINT', 'SIGTERM', 'SIGKILL'].index)
    assert sup.results['polite'].returncode == 0
    assert sup.results['termish'].returncode == 0
    assert sup.results['stubborn'].returncode == -signal.SIGKILL
    assert '[stubborn] got SIGINT, ignoring' in out.text and '[stubborn] got SIGTERM, ignoring' in out.text
    assert '[termish] got SIGTERM, exiting' in out.text
    assert "'stubborn' still running after SIGTERM, sending SIGKILL" in err.text
    assert live_process_groups(pids.values()) == set()
    poll_until(lambda: process_gone(grandchild), 'the grandchild to be reaped')


def test_repeated_shutdown_request_escalates_without_waiting_out_the_timeouts(dummy):
    out = Capture()
    # Timeouts far beyond DEADLINE: the run can only finish in time if each repeated request escalates.
    sup = Supervisor([dummy('stubborn', '--mode', 'stubborn')], sigint_timeout=10 * DEADLINE,
                     sigterm_timeout=10 * DEADLINE, out=out, err=Capture(), watchdog=False)
    thread, result = start_in_thread(sup)
    poll_until(lambda: 'ready pid=' in out.text, 'the child to be ready')
    for sig in ('SIGINT', 'SIGTERM'):
        sup.request_shutdown()
        poll_until(lambda: ('stubborn', sig) in sup.events, f'{sig} to be sent')
        poll_until(lambda: f'got {sig}, ignoring' in out.text, f'the child to see {sig}')
    sup.request_shutdown()
    assert finish(thread, result) == 0
    assert sup.results['stubborn'].signals_sent == ['SIGINT', 'SIGTERM', 'SIGKILL']


def test_output_is_prefixed_per_stream(dummy):
    out, err = Capture(), Capture()
    sup = Supervisor([dummy('alpha', '--mode', 'exit', '--code', '0')], out=out, err=err, watchdog=False)
    assert sup.run(install_signal_handlers=False) == 1  # not oneshot: exiting on its own is a death
    assert '[alpha] ready pid=' in out.text and '[alpha] exiting with 0' in out.text
    assert '[alpha] hello err' in err.text and 'hello err' not in out.text
    assert all(line.startswith('[alpha] ') for line in out.text.splitlines())


def test_dying_node_is_named_others_are_stopped_and_status_is_nonzero(dummy):
    out, err = Capture(), Capture()
    specs = [dummy('steady', '--mode', 'sigint'), dummy('crasher', '--mode', 'exit', '--code', '3', '--after', '0.3')]
    sup = Supervisor(specs, out=out, err=err, watchdog=False)
    thread, result = start_in_thread(sup)
    assert finish(thread, result) == 1
    assert "knit: node 'crasher' died (exit code 3)" in err.text
    assert sup.results['crasher'].unexpected and not sup.results['steady'].unexpected
    assert [a for n, a in sup.events if n == 'steady' and a.startswith('SIG')] == ['SIGINT']
    assert sup.results['steady'].returncode == 0


def test_oneshot_node_may_finish_and_duration_ends_cleanly(dummy):
    out, err = Capture(), Capture()
    specs = [dummy('steady', '--mode', 'sigint'), dummy('once', '--mode', 'exit', oneshot=True)]
    sup = Supervisor(specs, duration=1.0, out=out, err=err, watchdog=False)
    assert sup.run(install_signal_handlers=False) == 0
    assert "node 'once' finished" in err.text and 'duration of 1 s reached' in err.text
    assert sup.results['steady'].returncode == 0


def test_a_command_that_cannot_start_fails_clearly(dummy):
    err = Capture()
    sup = Supervisor([dummy('fine', '--mode', 'sigint'), NodeSpec('ghost', ['/nonexistent/binary'])],
                     out=Capture(), err=err, watchdog=False)
    assert sup.run(install_signal_handlers=False) == 1
    assert "node 'ghost' could not be started" in err.text
    assert sup.results['fine'].returncode is not None  # it was started, then stopped


# --- `knit up` as a real process ---------------------------------------------------------------------

def pids_from(lines, marker='pid='):
    return [int(line.split(marker)[1].split()[0]) for line in lines]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_knit_up_forwards_signal_and_exits_zero(knit_up, sig):
    k = knit_up('--graph', str(FIXTURES / 'escalation_graph.yaml'),
                       '--sigint-timeout', '1', '--sigterm-timeout', '1')
    pids = pids_from(k.wait_for(4, 'ready pid='))
    k.proc.send_signal(sig)
    rc, text = k.finish()
    assert rc == 0, text
    assert '[polite] got SIGINT, exiting' in text  # forwarded as SIGINT whatever knit up received
    assert all(process_gone(p) for p in pids)


def test_knit_up_sigkilled_leaves_no_orphans(knit_up):
    k = knit_up('--graph', str(FIXTURES / 'escalation_graph.yaml'), '--sigterm-timeout', '1')
    ready = k.wait_for(4, 'ready pid=')
    pids = pids_from(ready) + pids_from(k.wait_for(1, 'grandchild pid='))
    k.proc.kill()  # SIGKILL: knit up runs no cleanup code at all
    k.proc.wait(DEADLINE)
    # polite/termish/family die of PDEATHSIG; the watchdog ends the stubborn one and the grandchild.
    poll_until(lambda: all(process_gone(p) for p in pids), f'children {pids} to be gone')


def test_children_die_by_pdeathsig_even_without_the_watchdog(knit_up):
    k = knit_up('--graph', str(FIXTURES / 'dying_graph.yaml'), '--only', 'steady')
    pid = pids_from(k.wait_for(1, 'ready pid='))[0]
    watchdogs = [p for p in children_of(k.proc.pid) if p != pid]
    assert len(watchdogs) == 1, watchdogs
    os.kill(watchdogs[0], signal.SIGKILL)
    poll_until(lambda: process_gone(watchdogs[0]), 'the watchdog to be gone')
    k.proc.kill()
    k.proc.wait(DEADLINE)
    poll_until(lambda: process_gone(pid), 'the child to die of its parent-death signal')


def children_of(pid):
    with open(f'/proc/{pid}/task/{pid}/children') as f:
        return [int(p) for p in f.read().split()]


def test_knit_up_reports_the_dead_node(knit_up):
    rc, text = knit_up('--graph', str(FIXTURES / 'dying_graph.yaml')).finish()
    assert rc == 1, text
    assert "knit: node 'crasher' died (exit code 3)" in text
    assert '[steady] got SIGINT, exiting' in text


def test_knit_up_refuses_unavailable_modules_and_unknown_nodes(tmp_path, knit_up):
    g = tmp_path / 'g.yaml'
    g.write_text('nodes:\n  - {name: nope, module: knit_no_such_pkg.node}\n')
    rc, text = knit_up('--graph', str(g)).finish()
    assert rc == 2 and "node 'nope': module knit_no_such_pkg.node is not importable" in text
    rc, text = knit_up('--graph', str(g), '--only', 'other').finish()
    assert rc == 2 and 'unknown node(s) other' in text


def test_knit_up_rejects_a_malformed_params_file(tmp_path, knit_up):
    p = tmp_path / 'p.yaml'
    p.write_text('pattern:\n  pattern_file: x.knit\n')  # ros__parameters level missing
    rc, text = knit_up('--graph', str(FIXTURES / 'dying_graph.yaml'), '--params-file', str(p)).finish()
    assert rc == 2 and "entry 'pattern' needs a 'ros__parameters' mapping" in text


def test_knit_up_help_documents_the_parameter_file_format(child_env):
    out = subprocess.run([sys.executable, '-m', 'knit_cli', 'up', '--help'], env=child_env(),
                         capture_output=True, text=True, timeout=DEADLINE)
    assert out.returncode == 0
    assert 'ros__parameters:' in out.stdout and '/**:' in out.stdout and 'pattern_file:' in out.stdout


def test_default_graph_runs_each_node_as_a_module_with_ros_args(tmp_path):
    specs = graph.build_specs(graph.DEFAULT_GRAPH, ['/p.yaml'], 'jersey', env={'ROS_DOMAIN_ID': '7'})
    assert [s.name for s in specs] == ['pattern', 'rest_state', 'sim', 'rerun', 'recorder']
    sim = specs[2]
    assert sim.argv[3] == 'knit_sim.sim_node'
    assert sim.argv[4:] == ['--ros-args', '-r', '__node:=sim', '--params-file', '/p.yaml', '-p', 'scene:=jersey']
    assert sim.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST' and sim.env['ROS_DOMAIN_ID'] == '7'
    user = graph.build_specs(graph.DEFAULT_GRAPH, env={'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'})
    assert user[0].env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
