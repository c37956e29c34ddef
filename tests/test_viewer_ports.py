"""Graphs that coexist: each `knit up` gets its own rerun viewer ports on 127.0.0.1, a port in use is an error
(never streaming into another graph's viewer), and a clean Ctrl-C prints no transport errors."""
import re
import socket
import subprocess
import sys

import pytest

from knit_interfaces.msg import Status
from knit_ros.qos import STATUS, STATUS_QOS
from knit_ros.testing import Probe, start_node, stop_node

PORTS = re.compile(r'rerun viewer ports on 127\.0\.0\.1: gRPC (\d+), web (\d+)')


def _listening_on_loopback(port):
    """(address, port) pairs of listening TCP sockets for this port, from /proc/net/tcp{,6}."""
    found = set()
    for table in ('/proc/net/tcp', '/proc/net/tcp6'):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, p = local.split(':')
                if state == '0A' and int(p, 16) == port:  # 0A = LISTEN
                    found.add(addr)
    return found


@pytest.fixture
def serve_params(tmp_path):
    p = tmp_path / 'serve.yaml'
    p.write_text('rerun:\n  ros__parameters:\n    viewer: serve\n')
    return str(p)


def test_two_graphs_side_by_side_each_get_their_own_viewer(ros, knit_up, ros_domain, spare_ros_domain, serve_params):
    # pattern + bridge: a topology streams into each viewer, so a Ctrl-C finds live connections
    graphs = [knit_up('--only', 'pattern,rerun', '--params-file', serve_params, ROS_DOMAIN_ID=str(d))
              for d in (ros_domain, spare_ros_domain)]
    ports = []
    for g in graphs:
        line = g.wait_for(1, 'rerun viewer ports on')[0]
        ports.append(tuple(int(x) for x in PORTS.search(line).groups()))
        g.wait_for(1, 'rerun bridge: viewer=serve')
        g.wait_for(1, '[pattern] [INFO]')  # the topology is out
    assert len({p for pair in ports for p in pair}) == 4, ports  # four distinct ports
    for grpc, web in ports:
        for port in (grpc, web):
            assert _listening_on_loopback(port) == {'0100007F'}, f'port {port} must listen on 127.0.0.1 only'
    for g, (grpc, _) in zip(graphs, ports):
        assert f'bridge: viewer=serve grpc 127.0.0.1:{grpc}' in '\n'.join(g.seen)
    for g in graphs:  # a clean Ctrl-C: no red transport errors, exit 0
        g.proc.send_signal(2)
        rc, out = g.finish()
        assert rc == 0, out
        noisy = [line for line in out.splitlines() if 'ERROR' in line or 'transport' in line.lower()
                 or 'Traceback' in line]
        assert not noisy, '\n'.join(noisy)
    for grpc, web in ports:
        assert not _listening_on_loopback(grpc) and not _listening_on_loopback(web)  # viewers stopped


def test_a_port_in_use_is_an_error_never_a_connection(ros, child_env, knit_up, tmp_path):
    busy = socket.socket()
    busy.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    busy.bind(('127.0.0.1', 0))
    busy.listen()
    port = busy.getsockname()[1]
    try:
        node = start_node('knit_bridge.rerun_node', '-r', '__node:=rerun', '-p', 'viewer:=serve',
                          '-p', f'grpc_port:={port}', env=child_env())
        probe = Probe()
        try:
            probe.subscribe(Status, STATUS, STATUS_QOS)
            err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.level == Status.ERROR], 60,
                                 'port error')[-1]
            assert err.code == 'port_in_use' and f'127.0.0.1:{port}' in err.message and 'grpc_port' in err.message
            assert node.poll() is None  # alive, recording to its file only
        finally:
            probe.close()
            out = stop_node(node)
        assert f'Listening for gRPC connections on 127.0.0.1:{port}' not in out

        params = tmp_path / 'busy.yaml'
        params.write_text(f'rerun:\n  ros__parameters:\n    viewer: serve\n    grpc_port: {port}\n')
        k = knit_up('--only', 'rerun', '--params-file', str(params))
        rc, out = k.finish()
        assert rc == 2 and f'127.0.0.1:{port}' in out and 'in use' in out and '[rerun]' not in out
    finally:
        busy.close()


def test_ports_follow_the_domain_and_dodge_taken_ones():
    code = ('from knit_bridge import ports; import socket; print(ports.port_free(9883) and ports.port_free(9097)); '
            'g, w = ports.pick_ports(7); print(g, w); '
            's = socket.socket(); s.bind(("127.0.0.1", g)); s.listen(); g2, w2 = ports.pick_ports(7); '
            'print(g2, w2, ports.port_free(g))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    were_free, first, second = out.stdout.splitlines()
    g, w = map(int, first.split())
    g2, w2, free = second.split()
    if were_free == 'True':  # derived from the domain unless someone holds them
        assert (g, w) == (9876 + 7, 9090 + 7)
    assert int(g2) != g and free == 'False'
