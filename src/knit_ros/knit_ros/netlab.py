"""Network hosts on one machine, for tests and benchmarks: Linux network namespaces joined by veth pairs.

Each host is a network namespace with its own loopback and one veth end, and its own /dev/shm (a directory of the
machine's /dev/shm bind-mounted over it in each process's mount namespace, which `ip netns exec` makes): processes
of one host share memory as on one machine, and DDS's shared-memory transport cannot short-cut between "hosts".
Addresses (10.231.0.x/24) exist only inside these namespaces: nothing is routed anywhere else. Needs root
(CAP_SYS_ADMIN + CAP_NET_ADMIN) and the `ip` command; `unavailable()` says why a lab cannot be made here.
`close()` (also on an exception) stops what runs in the lab and deletes its namespaces and directories. No rclpy.

    with Lab(("a", "b")) as lab:         # one link a <-> b, a = 10.231.0.1, b = 10.231.0.2
        p = lab.popen("a", [sys.executable, "-m", "knit_cli", "up", "--only", "pattern"], env=env)
        lab.link_down("a"); lab.link_up("a")
"""
from __future__ import annotations

import os
import secrets
import shutil
import subprocess
import time

SUBNET = "10.231.0"  # the lab's only subnet; private to the lab's namespaces

# Start a command in a host: the host's /dev/shm ($1) over the machine's, in the mount namespace of `ip netns exec`.
_SHIM = 'mount --bind "$1" /dev/shm && shift && exec "$@"'


def unavailable() -> str | None:
    """None if a lab can be made on this machine, else the reason (for pytest.skip)."""
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs as root); run as root to test the graph across hosts"
    if shutil.which("ip") is None:
        return "the `ip` command (Debian package iproute2) is missing"
    probe = f"knitprobe{secrets.token_hex(3)}"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return f"cannot create a network namespace here: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


class Lab:
    """Two hosts joined by one veth link; namespace and interface names are unique per lab."""

    def __init__(self, hosts=("a", "b")):
        if len(hosts) != 2:
            raise ValueError("a lab has exactly two hosts (one veth link)")
        self.tag = secrets.token_hex(3)  # 6 hex digits: veth names stay within IFNAMSIZ (15)
        self.hosts = tuple(hosts)
        self.ns = {h: f"knit-{self.tag}-{h}" for h in self.hosts}
        self.dev = {h: f"kv{self.tag}{i}" for i, h in enumerate(self.hosts)}
        self.addr = {h: f"{SUBNET}.{i + 1}" for i, h in enumerate(self.hosts)}
        self.shm = {h: f"/dev/shm/knit-lab-{self.tag}-{h}" for h in self.hosts}
        self._procs: list[subprocess.Popen] = []

    # -- life cycle --
    def __enter__(self):
        self.create()
        return self

    def __exit__(self, *exc):
        self.close()

    def create(self):
        try:
            for h in self.hosts:
                os.makedirs(self.shm[h])
                os.chmod(self.shm[h], 0o1777)  # like /dev/shm
                _ip("netns", "add", self.ns[h])
                _ip("-n", self.ns[h], "link", "set", "lo", "up")  # DDS on one host talks over loopback
            a, b = self.hosts
            _ip("link", "add", self.dev[a], "netns", self.ns[a], "type", "veth",
                "peer", "name", self.dev[b], "netns", self.ns[b])
            for h in self.hosts:
                _ip("-n", self.ns[h], "addr", "add", f"{self.addr[h]}/24", "dev", self.dev[h])
                _ip("-n", self.ns[h], "link", "set", self.dev[h], "up")
            self.wait_link_up()
        except Exception:
            self.close()
            raise

    def close(self):
        """Stop what still runs in the lab's hosts (processes we started), then delete the namespaces."""
        for p in self._procs:
            if p.poll() is None:
                p.kill()
        for p in self._procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                pass
        for h in self.hosts:
            ns = self.ns[h]
            pids = _ip("netns", "pids", ns, check=False).stdout.split()
            for pid in pids:  # children of our processes that outlived them
                try:
                    os.kill(int(pid), 9)
                except (ProcessLookupError, ValueError):
                    pass
            _ip("netns", "del", ns, check=False)  # the veth pair goes with it
            shutil.rmtree(self.shm[h], ignore_errors=True)

    # -- running things on a host --
    def command(self, host: str, argv) -> list[str]:
        return ["ip", "netns", "exec", self.ns[host], "sh", "-c", _SHIM, "knit-host", self.shm[host], *argv]

    def popen(self, host: str, argv, **kw) -> subprocess.Popen:
        p = subprocess.Popen(self.command(host, argv), **kw)
        self._procs.append(p)
        return p

    def run(self, host: str, argv, **kw) -> subprocess.CompletedProcess:
        return subprocess.run(self.command(host, argv), **kw)

    # -- the link --
    def link_down(self, host: str):
        _ip("-n", self.ns[host], "link", "set", self.dev[host], "down")

    def link_up(self, host: str):
        _ip("-n", self.ns[host], "link", "set", self.dev[host], "up")
        self.wait_link_up()

    def operstate(self, host: str) -> str:
        out = _ip("-n", self.ns[host], "-o", "link", "show", "dev", self.dev[host]).stdout
        return out.split(" state ", 1)[1].split()[0] if " state " in out else "UNKNOWN"

    def wait_link_up(self, timeout: float = 10.0):
        """Until both ends are operationally UP (the kernel takes up to ~1 s after `link set up`). A DDS
        participant started before that does not use the interface at all, even once it is up: Fast DDS lists
        the interfaces once, at start."""
        wait_until(lambda: all(self.operstate(h) == "UP" for h in self.hosts), timeout, "the lab link to be up")

    def shape(self, host: str, rate_mbit: float | None = None, loss: float = 0.0):
        """Shape the host's egress on the link: a token-bucket rate limit of rate_mbit (tc tbf) and a random
        loss of the fraction `loss` of its frames (nftables, netdev egress hook); None / 0 removes them."""
        ns, dev = self.ns[host], self.dev[host]
        subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "del", "dev", dev, "root"], capture_output=True)
        subprocess.run(["ip", "netns", "exec", ns, "nft", "delete", "table", "netdev", "knitlab"],
                       capture_output=True)
        if rate_mbit:
            burst = max(int(rate_mbit * 1e6 / 8 / 100), 16000)  # 10 ms worth of bytes
            r = subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", dev, "root", "tbf",
                                "rate", f"{rate_mbit}mbit", "burst", str(burst), "latency", "200ms"],
                               capture_output=True, text=True)
            if r.returncode:
                raise RuntimeError(f"tc tbf on {host}: {r.stderr.strip()}")
        if loss:
            if shutil.which("nft") is None:
                raise RuntimeError("random loss needs nft (Debian package nftables; tools/bootstrap.sh installs it)")
            rules = (f"table netdev knitlab {{\n chain egress {{\n type filter hook egress device \"{dev}\" "
                     f"priority 0;\n numgen random mod 100000 < {int(round(loss * 1e5))} drop\n }}\n}}\n")
            r = subprocess.run(["ip", "netns", "exec", ns, "nft", "-f", "-"], input=rules,
                               capture_output=True, text=True)
            if r.returncode:
                raise RuntimeError(f"nft loss on {host}: {r.stderr.strip()}")

    def firewall(self, host: str, udp_ports):
        """Drop every UDP datagram arriving on the host's link except to the given ports (nftables)."""
        if shutil.which("nft") is None:
            raise RuntimeError("the firewall needs nft (Debian package nftables; tools/bootstrap.sh installs it)")
        ports = ", ".join(str(p) for p in sorted(set(udp_ports)))
        rules = (f"table inet knitfw {{\n chain input {{\n type filter hook input priority 0;\n"
                 f" iifname \"{self.dev[host]}\" udp dport {{ {ports} }} accept\n"
                 f" iifname \"{self.dev[host]}\" meta l4proto udp counter drop\n }}\n}}\n")
        r = subprocess.run(["ip", "netns", "exec", self.ns[host], "nft", "-f", "-"], input=rules,
                           capture_output=True, text=True)
        if r.returncode:
            raise RuntimeError(f"nft firewall on {host}: {r.stderr.strip()}")

    def firewall_drops(self, host: str) -> int:
        """Datagrams the firewall dropped so far."""
        out = subprocess.run(["ip", "netns", "exec", self.ns[host], "nft", "list", "table", "inet", "knitfw"],
                             capture_output=True, text=True).stdout
        return int(out.split("counter packets ", 1)[1].split()[0]) if "counter packets " in out else 0

    @staticmethod
    def netem_available() -> str | None:
        """None if `tc netem` (delay, loss) works in this kernel, else the reason."""
        probe = f"knitprobe{secrets.token_hex(3)}"
        _ip("netns", "add", probe)
        try:
            r = subprocess.run(["ip", "netns", "exec", probe, "tc", "qdisc", "add", "dev", "lo", "root", "netem",
                                "delay", "1ms"], capture_output=True, text=True)
            return None if r.returncode == 0 else f"tc netem: {r.stderr.strip()} (kernel without sch_netem)"
        finally:
            _ip("netns", "del", probe, check=False)


def dds_ports(domain_id: int, participants: int = 10) -> list[int]:
    """UDP ports a host's DDS participants receive on, Fast DDS as we install it. The RTPS default port mapping:
    discovery multicast 7400 + 250 d, then for participant i = 0, 1, ... discovery unicast 7410 + 250 d + 2 i and
    user data unicast 7411 + 250 d + 2 i (one participant per process: each knit node is one). Besides, each
    participant listens on 7000 + i, whatever the domain (seen with ss; peers send RTPS there, and without it node
    names never reached the other host in tests/test_across_hosts.py)."""
    base = 7400 + 250 * int(domain_id)
    return ([base] + [base + 10 + 2 * i + k for i in range(participants) for k in (0, 1)]
            + [7000 + i for i in range(participants)])


def wait_until(predicate, timeout: float, what: str, poll: float = 0.05):
    """predicate()'s first truthy value within timeout s, else AssertionError naming what."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(poll)
