"""knit bench hosts: yarn states across a real network link -- throughput, delivery and latency between two
network namespaces (root only: `sudo tools/run.sh knit bench hosts`).

A publisher on host A sends yarn states of the default scene's size (3260 control points: 157 kB each) at the
sim's output rate (20 Hz) as the sim node does (reliable, depth 10; also with Fast DDS's asynchronous publication
mode, and best effort), and the thin stream of the thin relay node (float32 positions, 39 kB, depth 1, 5 Hz;
reliable as the node publishes it, and best effort); a subscriber on host B measures what arrives. "published"
below the offered count (rate x duration) means publish() blocked: Fast DDS publishes synchronously by default, in
the publisher's thread. Links: the same host (loopback, the baseline), a plain veth, and veth links shaped on A's
egress with a token bucket (tc tbf) and random frame loss (nftables). Latency = receive wall time - the sample's
stamp (one clock: one machine). The full run repeats the lossy links with docs/fastdds-no-ip-fragments.xml.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np

from . import common

STREAMS = {  # name: (message, rate Hz, QoS name, publication mode)
    "full reliable": ("YarnState", 20.0, "STREAM", "SYNCHRONOUS"),
    "full reliable async": ("YarnState", 20.0, "STREAM", "ASYNCHRONOUS"),
    "full best-effort": ("YarnState", 20.0, "BEST_EFFORT", "SYNCHRONOUS"),
    "thin reliable": ("YarnStateThin", 5.0, "THIN", "SYNCHRONOUS"),  # as the thin node publishes it
    "thin best-effort": ("YarnStateThin", 5.0, "THIN_BEST_EFFORT", "SYNCHRONOUS"),
}
LINKS = [  # name, hosts (pub, sub), tbf rate Mbit/s, loss fraction
    ("same host (loopback)", ("a", "a"), None, 0.0),
    ("veth", ("a", "b"), None, 0.0),
    ("veth 100 Mbit/s", ("a", "b"), 100, 0.0),
    ("veth 10 Mbit/s", ("a", "b"), 10, 0.0),
    ("veth 1% loss", ("a", "b"), None, 0.01),
    ("veth 10 Mbit/s 1% loss", ("a", "b"), 10, 0.01),
]
NO_IP_FRAGMENTS = "docs/fastdds-no-ip-fragments.xml"
QUICK_LINKS, QUICK_STREAMS = "veth", "full reliable,thin reliable"


def _qos(name):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from knit_ros import qos
    if name == "BEST_EFFORT":
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    if name == "THIN_BEST_EFFORT":
        return QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    return getattr(qos, name)


def _message(kind, points):
    from knit_interfaces.msg import YarnState, YarnStateThin

    from knit_ros.msgconv import fill
    pts = np.random.default_rng(0).normal(scale=0.05, size=3 * points)
    if kind == "YarnStateThin":
        return fill(YarnStateThin(), {"point_offsets": [0, points], "points": pts, "radius": [1e-3]})
    return fill(YarnState(), {"yarns": {"point_offsets": [0, points], "points": pts, "velocities": pts,
                                        "tension": [0.5], "radius": [1e-3], "linear_density": [3e-4],
                                        "yarn_carrier": [1], "yarn_row": [-1]}})


def role_pub(stream, duration, points):
    import rclpy
    kind, rate, qos, _ = STREAMS[stream]
    rclpy.init()
    node = rclpy.create_node("bench_pub")
    msg = _message(kind, points)
    pub = node.create_publisher(type(msg), "/bench/yarn_state", _qos(qos))
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(3.0)  # let the match settle on both sides (the reader's side too: a lossy link repairs discovery)
    sent, period = 0, 1.0 / rate
    t0 = time.monotonic()
    while time.monotonic() - t0 < duration:
        msg.sim_time = float(sent)
        now = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
        pub.publish(msg)
        sent += 1
        rclpy.spin_once(node, timeout_sec=max(0.0, t0 + sent * period - time.monotonic()))
    time.sleep(2.0)  # reliable: let the last samples be repaired before the writer goes
    print(json.dumps({"sent": sent}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def role_sub(stream, duration, points):
    import rclpy
    from rclpy.serialization import deserialize_message

    from knit_interfaces import msg as msgs
    kind, _, qos, _ = STREAMS[stream]
    cls = getattr(msgs, kind)
    rclpy.init()
    node = rclpy.create_node("bench_sub")
    seen = {}  # seq -> (receive wall time, latency s, bytes)

    def on(data):
        now = time.time()
        m = deserialize_message(data, cls)
        seen.setdefault(int(m.sim_time), (now, now - (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec),
                                          len(data)))
    node.create_subscription(cls, "/bench/yarn_state", on, _qos(qos), raw=True)
    end = time.monotonic() + duration + 30
    last, quiet = None, time.monotonic()
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if seen and last == len(seen) and time.monotonic() - quiet > 3.0:
            break
        if last != len(seen):
            last, quiet = len(seen), time.monotonic()
    v = np.array(list(seen.values())) if seen else np.zeros((0, 3))
    span = v[:, 0].max() - v[:, 0].min() if len(v) > 1 else 0.0
    # Count from the first sample received: one sent before the reader had matched is a discovery artifact.
    print(json.dumps({"received": len(seen), "first": min(seen) if seen else 0, "bytes": int(v[:, 2].sum()),
                      "span": span, "lat_median": float(np.median(v[:, 1])) if len(v) else None,
                      "lat_p95": float(np.percentile(v[:, 1], 95)) if len(v) else None,
                      "lat_max": float(v[:, 1].max()) if len(v) else None}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def run_case(lab, hosts, stream, duration, points, profile):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_DOMAIN_ID="0", PYTHONUNBUFFERED="1")
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    if profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = os.path.abspath(profile)
    me = [sys.executable, "-m", "knit_bench.hosts", stream, str(duration), str(points)]
    sub = lab.popen(hosts[1], me + ["sub"], env=env, stdout=subprocess.PIPE, text=True)
    pub = lab.popen(hosts[0], me + ["pub"], env=dict(env, RMW_FASTRTPS_PUBLICATION_MODE=STREAMS[stream][3]),
                    stdout=subprocess.PIPE, text=True)
    out_pub = pub.communicate(timeout=duration + 60)[0]
    out_sub = sub.communicate(timeout=60)[0]
    res = json.loads(out_sub.strip().splitlines()[-1])
    res.update(json.loads(out_pub.strip().splitlines()[-1]))
    return res


_SNMP = ("l = [x.split() for x in open('/proc/net/snmp') if x.startswith('Ip:')]; "
         "d = dict(zip(l[0][1:], map(int, l[1][1:]))); print(d['ReasmOKs'], d['ReasmFails'])")


def reassembly(lab, host):
    """(datagrams reassembled, reassembly failures) so far in the host's kernel: IP fragments of big samples."""
    out = lab.run(host, [sys.executable, "-c", _SNMP], capture_output=True, text=True).stdout.split()
    return int(out[0]), int(out[1])


def add_arguments(p):
    p.add_argument("--duration", type=float, default=None, help="seconds of publishing per case (default 6; "
                   "--quick 1)")
    p.add_argument("--points", type=int, default=3260, help="control points per yarn state (default scene: 3260)")
    p.add_argument("--links", default=None, help="comma-separated substrings of link names (default all; "
                   f"--quick {QUICK_LINKS!r})")
    p.add_argument("--streams", default=None, help=f"comma-separated stream names (default all; --quick "
                   f"{QUICK_STREAMS!r})")
    p.add_argument("--profile", default=None, help="Fast DDS XML profile for both sides "
                   f"(FASTRTPS_DEFAULT_PROFILES_FILE), e.g. {NO_IP_FRAGMENTS}; default: Fast DDS's defaults on "
                   f"every link, then {NO_IP_FRAGMENTS} on the lossy links (--quick: the defaults only)")


def run(args, argv) -> int:
    from knit_ros import netlab
    why = netlab.unavailable()
    if why:
        print(f"knit bench hosts: cannot run here: {why}", file=sys.stderr)
        return 2
    quick = args.quick
    duration = args.duration or (1.0 if quick else 6.0)
    links = [w for w in (args.links or (QUICK_LINKS if quick else "")).split(",") if w]
    streams = [s for s in (args.streams or (QUICK_STREAMS if quick else ",".join(STREAMS))).split(",") if s]
    unknown = [s for s in streams if s not in STREAMS]
    if unknown:
        print(f"knit bench hosts: unknown stream(s) {unknown}; known: {', '.join(STREAMS)}", file=sys.stderr)
        return 2
    # passes: (profile, which links); the second pass is the fix for lossy links that the README recommends
    passes = [(args.profile, None)] if args.profile is not None or quick else [(None, None),
                                                                               (NO_IP_FRAGMENTS, "loss")]
    rep = common.Report("hosts", args.out, argv)
    netem = netlab.Lab.netem_available()
    rep.progress(f"yarn states of {args.points} control points, {duration:g} s per case; "
                 f"{'tc netem available' if netem is None else netem}: no added delay")
    results = []   # (profile, link, stream, result)
    reasm = []     # (profile, link, reassembled, failures)
    with netlab.Lab(("a", "b")) as lab:
        for profile, only in passes:
            for link, hosts, rate, loss in LINKS:
                if not selected(link, links) or (only and only not in link):
                    continue
                lab.shape("a", rate, loss)
                ok0, fail0 = reassembly(lab, hosts[1])
                for stream in streams:
                    r = run_case(lab, hosts, stream, duration, args.points, profile)
                    results.append((profile, link, stream, r))
                    rep.progress(f"{profile or 'default profile'}: {link}, {stream}: {cell(r)}")
                ok1, fail1 = reassembly(lab, hosts[1])
                reasm.append((profile, link, ok1 - ok0, fail1 - fail0))
                lab.shape("a", None)

    for profile, _ in passes:
        rows = [(link, stream, r["sent"], f"{r['received']}/{r['sent'] - r['first']}", pct(r),
                 common.fmt(r["bytes"] / r["span"] / 1e6 if r["span"] else 0.0), ms(r, "lat_median"),
                 ms(r, "lat_p95"), ms(r, "lat_max"))
                for p, link, stream, r in results if p == profile]
        if not rows:
            continue
        rep.section(f"## Fast DDS profile: {profile or 'the defaults'}\n\n"
                    "Delivered: samples received of those published after the reader's first sample (one sent "
                    "before the reader had matched is a discovery artifact).\n\n" + rep.table(
                        ["link", "stream", "published", "delivered", "delivered (%)", "MB/s", "latency median (ms)",
                         "p95 (ms)", "max (ms)"], rows) + "\n" + rep.table(
                        ["link", "IP datagrams reassembled on the receiving host", "reassembly failures"],
                        [(link, ok, fail) for p, link, ok, fail in reasm if p == profile]))
    rep.section(f"Offered per case: {duration:g} s x the stream's rate (full 20 Hz, thin 5 Hz); each case "
                "waits 3 s after matching before publishing and 2 s after, for repairs.\n")
    rep.finish()
    return 0


def selected(link, wanted) -> bool:
    """A link is run when a wanted name is its name, or (naming no link exactly) a part of its name."""
    names = {name for name, *_ in LINKS}
    return not wanted or any(w == link or (w not in names and w in link) for w in wanted)


def pct(r) -> str:
    return common.fmt(100 * r["received"] / max(r["sent"] - r["first"], 1))


def ms(r, key) -> str:
    return common.fmt(1e3 * r[key]) if r.get(key) is not None else "—"


def cell(r) -> str:
    return (f"published {r['sent']}, delivered {pct(r)} %, median latency {ms(r, 'lat_median')} ms"
            if r["received"] else f"published {r['sent']}, nothing arrived")


if __name__ == "__main__":        # one side of a case, on a lab host: STREAM DURATION POINTS pub|sub
    stream_, duration_, points_, role_ = sys.argv[1:5]
    (role_pub if role_ == "pub" else role_sub)(stream_, float(duration_), int(points_))
