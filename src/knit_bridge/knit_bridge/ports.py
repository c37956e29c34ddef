"""Viewer ports of a graph: free-port checks and the per-domain choice `knit up` makes. Pure (socket only)."""
from __future__ import annotations

import socket

BASE_GRPC_PORT, BASE_WEB_PORT = 9876, 9090   # rerun's defaults; a graph on ROS domain D prefers base + D
HOST = '127.0.0.1'


class PortError(OSError):
    """A viewer port that cannot be bound; the text names the port and the parameter that sets it."""

    code = 'port_in_use'


def port_free(port: int, host: str = HOST) -> bool:
    """True if nothing listens on host:port (bound the way rerun binds: with SO_REUSEADDR)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, int(port)))
        except OSError:
            return False
    return True


def any_free_port(host: str = HOST, avoid=()) -> int:
    for _ in range(20):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.bind((host, 0))
            port = s.getsockname()[1]
        if port not in avoid:
            return port
    raise PortError(f'no free port on {host}')


def pick_ports(domain_id: int = 0, host: str = HOST) -> tuple[int, int]:
    """(grpc, web) ports for a graph on ROS domain ``domain_id``: base + domain id when free, else any free."""
    grpc, web = BASE_GRPC_PORT + int(domain_id), BASE_WEB_PORT + int(domain_id)
    if not port_free(grpc, host):
        grpc = any_free_port(host, avoid=(web,))
    if not port_free(web, host):
        web = any_free_port(host, avoid=(grpc,))
    return grpc, web


def listening(port: int, host: str = HOST, timeout: float = 0.2) -> bool:
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            return True
    except OSError:
        return False


