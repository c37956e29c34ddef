"""The graph split over two network hosts on this machine (network namespaces joined by a veth link).

Host A is the machine side (`knit up --only pattern,virtual_machine`: the pattern node and a virtual knitting
machine knitting the same pattern), host B the twin workstation (`knit up --only rest_state,sim,recorder`). With
the default discovery range (LOCALHOST) not one DDS packet crosses the link; with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
or ROS_STATIC_PEERS, through firewalls open only on the documented DDS ports, topology and machine messages flow
A -> B (and into B's bag), yarn states B -> A, a cut link is reported on /knit/status naming the lost node, and the
graph carries on when the link is back.

Needs root to create namespaces (CI runs as root); skipped elsewhere, with the reason.
"""
import json
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from knit_ros import netlab
from knit_ros.qos import REST_STATE, STATUS, TOPOLOGY, YARN_STATE

# Machine side: node name -> topics it publishes that host B must receive.
MACHINE_STATE, ROW_DONE = "/knit/machine/state", "/knit/machine/row_done"
HOST_A = {
    "pattern": [TOPOLOGY],
    "virtual_machine": [MACHINE_STATE, ROW_DONE],
}
HOST_B = "rest_state,sim,recorder"

SCENE = """
name: across_hosts
pattern: {{file: {pattern}}}
geometry: {{yarn_mode: continuous}}
material: {{EA: 20.0, EI: 5.0e-8}}
effects:
  - gravity: {{g: [0.0, -9.81, 0.0]}}
  - stretching
  - bending
  - damping: {{relaxation_time: 1.0e-3}}
  - bindings
  - pins: {{select: top_row}}
integrator: {{name: implicit_euler, dt: 0.01}}
run: {{duration: 0, output_rate: 20.0, real_time_factor: 1.0}}
"""
PROFILE = str(Path(__file__).resolve().parent.parent / "docs" / "fastdds-no-ip-fragments.xml")
WAIT = 30.0  # s, upper bound for anything to show up; never waited for when things work

_WHY_NOT = netlab.unavailable()
pytestmark = pytest.mark.skipif(_WHY_NOT is not None, reason=f"no network namespaces: {_WHY_NOT}")


class HostProcess:
    """A process on a lab host; its output lines are collected by a thread (JSON lines decoded)."""

    def __init__(self, lab, host, argv, env):
        self.name = f"{host}:{argv[1] if argv[1] != '-m' else argv[2]}"
        self.proc = lab.popen(host, argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines, self.records = [], []
        self._q = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if line.startswith("{"):
                try:
                    self.records.append(json.loads(line))
                except ValueError:
                    pass

    def messages(self, topic, since=0.0):
        return [r for r in list(self.records) if r.get("topic") == topic and r.get("event") == "message"
                and r["t"] >= since]

    def wait(self, predicate, what, timeout=WAIT):
        try:
            return netlab.wait_until(predicate, timeout, what)
        except AssertionError as exc:
            raise AssertionError(f"{exc}; {self.name} (rc={self.proc.poll()}) said:\n" +
                                 "\n".join(self.lines[-40:])) from None

    def stop(self, timeout=15.0):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout)
        return self.proc.returncode


@pytest.fixture
def lab():
    with netlab.Lab(("a", "b")) as lab:
        yield lab


@pytest.fixture
def scene(tmp_path):
    pattern = tmp_path / "swatch.knit"
    pattern.write_text("gggg\n" * 4)
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE.format(pattern=pattern))
    params = tmp_path / "params.yaml"
    params.write_text(f"recorder:\n  ros__parameters:\n    bag_dir: {tmp_path / 'bag'}\n")
    return path, pattern, params


def start_graph(lab, scene, env, probes=True):
    """knit up on both hosts (and a probe on each); env: host -> environment."""
    path, _, params = scene
    up = [sys.executable, "-m", "knit_cli", "up", str(path), "--params-file", str(params), "--only"]
    procs = {
        "a": HostProcess(lab, "a", up + [",".join(HOST_A)], env["a"]),
        "b": HostProcess(lab, "b", up + [HOST_B], env["b"]),
    }
    if probes:
        probe = [sys.executable, str(netlab_fixture("host_probe.py"))]
        procs["probe_a"] = HostProcess(lab, "a", probe + [YARN_STATE], env["a"])
        procs["probe_b"] = HostProcess(lab, "b", probe + [STATUS] + sorted({t for ts in HOST_A.values() for t in ts}),
                                       env["b"])
    return procs


def netlab_fixture(name):
    return Path(__file__).resolve().parent / "fixtures" / name


def capture(lab, host):
    cap = HostProcess(lab, host, [sys.executable, str(netlab_fixture("rtps_capture.py")), lab.dev[host], "120"],
                      {"PATH": "/usr/bin:/bin", "PYTHONUNBUFFERED": "1"})
    cap.wait(lambda: any(r.get("event") == "capturing" for r in cap.records), "the capture to start")
    return cap


def capture_result(cap):
    """The capture's counts, or its output if it gave none (called in `finally`: never raises over a failure)."""
    cap.stop()
    try:
        cap.wait(lambda: [r for r in cap.records if "rtps" in r], "the capture's counts", timeout=5)
    except AssertionError as exc:
        return {"rtps": None, "error": str(exc)}
    return [r for r in cap.records if "rtps" in r][-1]


def stop_all(procs):
    return {k: p.stop() for k, p in procs.items()}


def test_default_settings_keep_every_packet_on_its_host(lab, scene, child_env):
    """LOCALHOST (the default): both halves run, the pattern is published, and nothing crosses the link."""
    cap = capture(lab, "a")
    procs = start_graph(lab, scene, {"a": child_env(), "b": child_env()}, probes=False)
    try:
        procs["a"].wait(lambda: any("[pattern]" in ln and "topology" in ln for ln in procs["a"].lines),
                        "the pattern node to publish its topology")
        # The recorder on B sees the rest_state node's publisher: B's half is up (and idle, with no topology).
        procs["b"].wait(lambda: any(f"recording {REST_STATE} " in ln for ln in procs["b"].lines) and
                        any("[sim]" in ln for ln in procs["b"].lines), "rest_state and sim on host B to start")
        # Fast DDS announces a new participant at once and then every few seconds: cover both.
        time.sleep(4.0)
    finally:
        counts = capture_result(cap)
        stop_all(procs)
    assert counts["rtps"] is not None, counts
    assert counts["rtps"] == 0, f"DDS packets crossed to the other host with default settings: {counts}"
    assert not any("rest state 1" in ln for ln in procs["b"].lines), "host B built a rest state from host A's pattern"


@pytest.mark.parametrize("discovery", ["SUBNET", "STATIC_PEERS"])
def test_graph_across_two_hosts_survives_a_cut_link(lab, scene, child_env, discovery):
    if discovery == "SUBNET":  # multicast discovery on the link, with the README's profile for lossy links
        env = {h: child_env(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", FASTRTPS_DEFAULT_PROFILES_FILE=PROFILE)
               for h in lab.hosts}
    else:  # no multicast: each host names the other; LOCALHOST keeps discovery off every other address
        env = {"a": child_env(ROS_STATIC_PEERS=lab.addr["b"]), "b": child_env(ROS_STATIC_PEERS=lab.addr["a"])}
    # Each host's firewall lets in only the UDP ports README "Across hosts" tells users to open.
    for host in lab.hosts:
        lab.firewall(host, netlab.dds_ports(int(env["a"]["ROS_DOMAIN_ID"])))
    cap = capture(lab, "a")
    procs = start_graph(lab, scene, env)
    a, b, probe_a, probe_b = procs["a"], procs["b"], procs["probe_a"], procs["probe_b"]
    try:
        # Machine side -> twin: every topic of host A reaches host B.
        for topic in sorted({t for ts in HOST_A.values() for t in ts}):
            probe_b.wait(lambda: probe_b.messages(topic), f"{topic} from host A on host B")
        # Twin -> machine side: yarn states simulated on B from A's pattern.
        first = probe_a.wait(lambda: probe_a.messages(YARN_STATE), "yarn states from host B on host A", 60)[0]
        generation = first["rest_generation"]
        for topic in (TOPOLOGY, ROW_DONE):
            b.wait(lambda: any("[recorder]" in ln and f"recording {topic}" in ln for ln in b.lines),
                   f"the recorder on host B to record host A's {topic}")

        # A watch counts a publisher alive only once it has heard its first liveliness assertion (under load that
        # can come after the data): cut the link only once the rest_state node's watch is armed.
        b.wait(lambda: any("[rest_state]" in ln and f"watching {TOPOLOGY}:" in ln for ln in b.lines),
               "the rest_state node on host B to watch host A's pattern node")
        # Cut the link: the rest_state node on B says on /knit/status that the pattern node is gone.
        t_down = time.time()
        lab.link_down("a")
        lost = probe_b.wait(lambda: [m for m in probe_b.messages(STATUS, t_down)
                                     if m["node"] == "rest_state" and m["code"] == "publisher_lost"],
                            "a publisher_lost status from rest_state")[0]
        assert lost["level"] == 1 and "/pattern" in lost["message"] and TOPOLOGY in lost["message"], lost
        time.sleep(1.0)
        t_up = time.time()
        lab.link_up("a")
        # While it was cut, nothing arrived from B (the link really was down).
        assert not [m for m in probe_a.messages(YARN_STATE, t_down + 0.5) if m["t"] < t_up], \
            "yarn states crossed a cut link"
        sim_time_before = max(m["sim_time"] for m in probe_a.messages(YARN_STATE) if m["t"] < t_down)
        assert not [m for m in probe_b.messages(MACHINE_STATE, t_down + 0.5) if m["t"] < t_up], \
            "machine states crossed a cut link"

        # The link is back: the pattern node is alive again, and new data flows both ways.
        probe_b.wait(lambda: [m for m in probe_b.messages(STATUS, t_up)
                              if m["node"] == "rest_state" and m["code"] == "publisher_back"],
                     "a publisher_back status from rest_state")
        probe_a.wait(lambda: [m for m in probe_a.messages(YARN_STATE, t_up) if m["sim_time"] > sim_time_before],
                     "new yarn states on host A after the link is back")
        probe_b.wait(lambda: probe_b.messages(MACHINE_STATE, t_up), "machine states on host B after the link is back")
        _, pattern, _ = scene
        tmp = pattern.with_suffix(".tmp")
        tmp.write_text("ggggg\n" * 5)
        tmp.replace(pattern)  # edited on the machine side, simulated on the twin, seen on the machine side
        probe_a.wait(lambda: [m for m in probe_a.messages(YARN_STATE, t_up) if m["rest_generation"] > generation],
                     "yarn states of the edited pattern on host A", 60)
        for name in ("a", "b"):
            assert procs[name].proc.poll() is None, "\n".join(procs[name].lines)
    finally:
        counts = capture_result(cap)
        rcs = stop_all(procs)
    assert counts["rtps"] is not None and counts["rtps"] > 0, counts  # the capture sees DDS when it does cross
    assert rcs["a"] == 0 and rcs["b"] == 0, (rcs, "\n".join(a.lines[-20:] + b.lines[-20:]))
