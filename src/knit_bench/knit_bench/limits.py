"""knit bench limits: oversized inputs against the graph's budgets -- time from publish to the ERROR on
/knit/status, and the node's peak memory (VmHWM). Each node runs as its own process, as under `knit up`.

Per case: node, input, how long publish() took (serializing and handing the message to DDS, in this process),
seconds from its return to the verdict, node RSS before and peak (MB), the verdict.
"""
from __future__ import annotations

import array
import os
import time

from . import common

CASES = (  # node module, node name, message, extra node arguments
    ("knit_sim.sim_node", "sim", "RestState", ()),
    ("knit_bridge.rerun_node", "rerun", "YarnState", ("-p", "viewer:=none")),
)


def _mem(pid, key):
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith(key + ":")) / 1024


def _yarns(target, n):
    target.point_offsets = array.array("I", [0, n])
    target.points = array.array("d", bytes(24 * n))
    target.tension = array.array("d", [0.5])
    target.radius = array.array("d", [1e-4])
    target.linear_density = array.array("d", [1e-5])


def case(module, name, kind, n, extra, timeout):
    from knit_interfaces import msg as msgs
    from knit_interfaces.msg import Status
    from knit_ros.qos import LATCHED, REST_STATE, STATUS, STATUS_QOS, STREAM, YARN_STATE
    from knit_ros.testing import Probe, start_node, stop_node
    topic, qos = (REST_STATE, LATCHED) if kind == "RestState" else (YARN_STATE, STREAM)
    msg_type = getattr(msgs, kind)
    node = start_node(module, "-r", f"__node:={name}", *extra)
    probe = Probe(f"bench_{name}")
    try:
        probe.subscribe(Status, STATUS, STATUS_QOS)
        pub = probe.node.create_publisher(msg_type, topic, qos)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, timeout, f"{name} subscribing {topic}")
        time.sleep(2.0)  # let the node finish starting
        before = _mem(node.pid, "VmRSS")
        msg = msg_type()
        _yarns(msg.yarns, n)
        t0 = time.perf_counter()
        pub.publish(msg)
        t_pub = time.perf_counter() - t0
        err = probe.wait_for(lambda: [s for s in probe.messages(STATUS) if s.node == name and s.level == Status.ERROR],
                             timeout, "verdict")[-1]
        return {"node": name, "topic": topic, "points": n, "publish": t_pub,
                "verdict": time.perf_counter() - t0 - t_pub, "rss": before, "peak": _mem(node.pid, "VmHWM"),
                "code": err.code, "message": err.message}
    finally:
        probe.close()
        stop_node(node)


def add_arguments(p):
    p.add_argument("--points", type=int, default=None, help="control points of the oversized message "
                   "(default 10,000,000 = 240 MB; --quick 600,000, over the control-point budgets)")
    p.add_argument("--timeout", type=float, default=120.0, help="longest wait for a node or its verdict, s")
    p.add_argument("--fastdds-profile", default="", help="Fast DDS XML profile for this process and the nodes "
                   "(FASTRTPS_DEFAULT_PROFILES_FILE), e.g. docs/fastdds-large-shm.xml; the output is then "
                   "limits-<profile name>.md")


def run(args, argv) -> int:
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    n = args.points or (600_000 if args.quick else 10_000_000)
    name = "limits"
    if args.fastdds_profile:  # before this process's first participant: the publisher's segment size counts too
        if not os.path.isfile(args.fastdds_profile):
            raise SystemExit(f"knit bench limits: no Fast DDS profile at {args.fastdds_profile}")
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = os.path.abspath(args.fastdds_profile)
        name = f"limits-{os.path.splitext(os.path.basename(args.fastdds_profile))[0]}"
    rep = common.Report(name, args.out, argv)
    rows = []
    for module, name, kind, extra in CASES:
        rep.progress(f"{name}: a {n:,}-point {kind}")
        r = case(module, name, kind, n, extra, args.timeout)
        rep.progress(f"{name}: publish() {r['publish']:.2f} s, verdict {r['verdict']:.2f} s after it returned, "
                     f"peak RSS {r['peak']:.0f} MB; [{r['code']}]")
        rows.append((name, f"{r['topic']} ({kind}, {n:,} points, {24 * n / 1e6:.0f} MB of positions)",
                     common.fmt(r["publish"]), common.fmt(r["verdict"]), f"{r['rss']:.0f}", f"{r['peak']:.0f}",
                     f"[{r['code']}] {r['message'][:160]}"))
    rep.section("## Oversized inputs\n\n" + rep.table(
        ["node", "input", "publish() (s)", "verdict after publish() returned (s)", "node RSS before (MB)",
         "node peak RSS (MB)", "verdict"], rows))
    rep.finish()
    return 0
