"""Yarn states across a real network link: throughput, delivery and latency between two network namespaces.

    sudo tools/run.sh python bench/bench_across_hosts.py [--duration 6] [--points 3260]

A publisher on host A sends yarn states of the default scene's size (3260 control points: 157 kB each) at the sim's
output rate (20 Hz) as the sim node does (reliable, depth 10; also with Fast DDS's asynchronous publication mode,
and best effort), and the thin stream of the thin relay node (float32 positions, 39 kB, depth 1, 5 Hz; reliable as
the node publishes it, and best effort); a subscriber on host B measures what arrives. "sent" below the
offered count (rate x duration) means publish() blocked: Fast DDS publishes synchronously by default, in the publisher's thread. Links: the same host
(loopback, the baseline), a plain veth, and veth links shaped on A's egress with a token bucket (tc tbf) and
random frame loss (nftables). Latency = receive wall time - the sample's stamp (one clock: one machine).
`tc netem` delay is used when the kernel has it; this one may not (the script says so).
Needs root (network namespaces); prints one table.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

STREAMS = {  # name: (message, rate Hz, QoS name, publication mode)
    "full reliable": ("YarnState", 20.0, "STREAM", "SYNCHRONOUS"),
    "full reliable async": ("YarnState", 20.0, "STREAM", "ASYNCHRONOUS"),
    "full best-effort": ("YarnState", 20.0, "BEST_EFFORT", "SYNCHRONOUS"),
    "thin best-effort": ("YarnStateThin", 5.0, "THIN_BEST_EFFORT", "SYNCHRONOUS"),
    "thin reliable": ("YarnStateThin", 5.0, "THIN", "SYNCHRONOUS"),  # as the thin node publishes it
}
LINKS = [  # name, hosts (pub, sub), tbf rate Mbit/s, loss fraction
    ("same host (loopback)", ("a", "a"), None, 0.0),
    ("veth", ("a", "b"), None, 0.0),
    ("veth 100 Mbit/s", ("a", "b"), 100, 0.0),
    ("veth 1% loss", ("a", "b"), None, 0.01),
    ("veth 10 Mbit/s", ("a", "b"), 10, 0.0),
    ("veth 10 Mbit/s 1% loss", ("a", "b"), 10, 0.01),
]


def _qos(name):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from knit_ros import qos
    if name == "BEST_EFFORT":
        q = QoSProfile(depth=10)
        q.reliability = ReliabilityPolicy.BEST_EFFORT
        return q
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


def role_pub(args):
    import rclpy
    kind, rate, qos, _ = STREAMS[args.stream]
    rclpy.init()
    node = rclpy.create_node("bench_pub")
    msg = _message(kind, args.points)
    pub = node.create_publisher(type(msg), "/bench/yarn_state", _qos(qos))
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(3.0)  # let the match settle on both sides (the reader's side too: a lossy link repairs discovery)
    sent, period = 0, 1.0 / rate
    t0 = time.monotonic()
    while time.monotonic() - t0 < args.duration:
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


def role_sub(args):
    import rclpy
    from rclpy.serialization import deserialize_message

    from knit_interfaces import msg as msgs
    kind, _, qos, _ = STREAMS[args.stream]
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
    end = time.monotonic() + args.duration + 30
    last = None
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
        if seen and last == len(seen) and time.monotonic() - quiet > 3.0:
            break
        if last != len(seen):
            last, quiet = len(seen), time.monotonic()
    v = np.array(list(seen.values())) if seen else np.zeros((0, 3))
    span = v[:, 0].max() - v[:, 0].min() if len(v) > 1 else 0.0
    # Count from the first sample received: one sent before the reader had matched is a discovery artifact.
    print(json.dumps({"received": len(seen), "first": min(seen) if seen else 0, "bytes": int(v[:, 2].sum()) if len(v) else 0, "span": span,
                      "lat_median": float(np.median(v[:, 1])) if len(v) else None,
                      "lat_p95": float(np.percentile(v[:, 1], 95)) if len(v) else None,
                      "lat_max": float(v[:, 1].max()) if len(v) else None}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def run_case(lab, hosts, stream, args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_DOMAIN_ID="0", PYTHONUNBUFFERED="1")
    if args.profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = os.path.abspath(args.profile)
    me = [sys.executable, os.path.abspath(__file__), "--stream", stream, "--duration", str(args.duration),
          "--points", str(args.points), "--role"]
    sub = lab.popen(hosts[1], me + ["sub"], env=env, stdout=subprocess.PIPE, text=True)
    pub = lab.popen(hosts[0], me + ["pub"], env=dict(env, RMW_FASTRTPS_PUBLICATION_MODE=STREAMS[stream][3]),
                    stdout=subprocess.PIPE, text=True)
    out_pub = pub.communicate(timeout=args.duration + 60)[0]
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--role", choices=["pub", "sub"], help=argparse.SUPPRESS)
    ap.add_argument("--stream", default="full reliable", help=argparse.SUPPRESS)
    ap.add_argument("--duration", type=float, default=6.0, help="seconds of publishing per case (default 6)")
    ap.add_argument("--points", type=int, default=3260, help="control points per yarn state (default scene: 3260)")
    ap.add_argument("--links", default="", help="comma-separated substrings of link names to run (default all)")
    ap.add_argument("--streams", default="", help="comma-separated stream names to run (default all)")
    ap.add_argument("--profile", default="", help="Fast DDS XML profile for both sides (FASTRTPS_DEFAULT_PROFILES_FILE), "
                    "e.g. docs/fastdds-no-ip-fragments.xml")
    args = ap.parse_args()
    if args.role == "pub":
        return role_pub(args)
    if args.role == "sub":
        return role_sub(args)

    from knit_ros import netlab
    why = netlab.unavailable()
    if why:
        print(f"bench_across_hosts: {why}", file=sys.stderr)
        return 2
    netem = netlab.Lab.netem_available()
    print(f"yarn states of {args.points} control points, {args.duration:g} s per case, "
          f"Fast DDS profile {args.profile or 'default'}; "
          f"{'tc netem available' if netem is None else netem}: no added delay")
    wanted = [w for w in args.links.split(",") if w]
    rows = []
    with netlab.Lab(("a", "b")) as lab:
        for link, hosts, rate, loss in LINKS:
            if wanted and not any(w in link for w in wanted):
                continue
            lab.shape("a", rate, loss)
            ok0, fail0 = reassembly(lab, hosts[1])
            for stream in STREAMS:
                if args.streams and stream not in args.streams.split(","):
                    continue
                r = run_case(lab, hosts, stream, args)
                rows.append((link, stream, r))
                print(_row(link, stream, r, rows), flush=True)
            ok1, fail1 = reassembly(lab, hosts[1])
            print(f"{'':24s} IP reassembly on the receiving host over these cases: {ok1 - ok0} datagrams "
                  f"reassembled, {fail1 - fail0} failures", flush=True)
            lab.shape("a", None)
    return 0


def _row(link, stream, r, rows):
    mb = r["bytes"] / r["span"] / 1e6 if r["span"] else 0.0
    base = [x for x in rows if x[0].startswith("same host") and x[1] == stream]
    ratio = ""
    if base and base[0][2]["lat_median"] and r["lat_median"]:
        ratio = f" ({r['lat_median'] / base[0][2]['lat_median']:.1f}x same host)"
    lat = (f"latency median {1e3 * r['lat_median']:.1f} ms{ratio}, p95 {1e3 * r['lat_p95']:.1f} ms, "
           f"max {1e3 * r['lat_max']:.0f} ms") if r["received"] else "nothing arrived"
    offered = r["sent"] - r["first"]
    return (f"{link:24s} {stream:19s} published {r['sent']:4d}, delivered {r['received']:4d}/{offered:4d} "
            f"({100 * r['received'] / max(offered, 1):5.1f} %), {mb:6.2f} MB/s; {lat}")


if __name__ == "__main__":
    sys.exit(main() or 0)
