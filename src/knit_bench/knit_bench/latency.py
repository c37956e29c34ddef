"""knit bench latency: pattern file save -> new topology -> new rest state -> first yarn state of the new
pattern, through the live graph (pattern, rest_state and sim nodes as their own processes, `knit up --only`),
as a distribution over repeated edits. `--spacing` waits that long after each edit's first yarn state before
saving the next: 0 saves it at once, so it lands on the previous model's first factorization; a few seconds
gives the case of a designer editing a fabric that is already streaming. Each message's DDS source timestamp (when
its node published it) splits the figure by node: pattern, rest_state and sim, each from its input's publication
to its output's (transport to the next node included).

Baseline in the same run: the same work in process, per edit -- parse, rest state, model build, first yarn state
message, first step -- so the graph's figures are also given as ratios to the libraries' own time.
"""
from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from . import common
from .common import fmt

STAGES = ("topology", "rest_state", "yarn_state")
PUBLISHED = tuple(f"{s} published" for s in STAGES)   # by its node: the hops between them are each node's time


IN_PROCESS = ("topology", "rest state", "model build", "first yarn state", "first step")


def in_process(scene, text):
    """Seconds per stage of IN_PROCESS for one edit in this process. The sim node publishes the new model's
    first yarn state (its t = 0 state) before it steps; the first step holds the first factorization."""
    import knit_geometry as kg
    import knit_topology as kt
    from knit_sim import messages
    from knit_sim.runner import SimRunner
    t0 = time.perf_counter()
    topo = kt.parse(text)
    t1 = time.perf_counter()
    fields = kg.to_fields(kg.build_rest_state(topo, kg.GeometryParams(**scene.geometry)))
    t2 = time.perf_counter()
    r = SimRunner(scene)
    r.load_rest(fields)
    t3 = time.perf_counter()
    messages.yarn_state(r, messages.snapshot(r))   # as the node does: the diagnostics follow it
    t4 = time.perf_counter()
    r.advance(r.sim.dt)
    t5 = time.perf_counter()
    return t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4


def graph(scene_path, pattern, texts, timeout, progress, spacings=(0.0,)):
    """{spacing: latencies (s) per stage and edit} through the real nodes; each spacing gets the edits of texts."""
    from knit_interfaces.msg import RestState, Topology, YarnState
    from knit_ros.qos import LATCHED, REST_STATE, STREAM, TOPOLOGY, YARN_STATE
    from knit_ros.testing import Probe

    def gen(topic, msg):
        return msg.rest_generation if topic == YARN_STATE else msg.generation

    proc = subprocess.Popen([sys.executable, "-m", "knit_cli", "up", scene_path, "--only", "pattern,rest_state,sim"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    probe = Probe("knit_bench_latency")
    out = {sp: {s: [] for s in STAGES + PUBLISHED} for sp in spacings}
    try:
        # one subscription per topic (each message deserialized once, not twice) and no message kept: keeping every
        # 20x20 yarn state raised the probe's peak RSS from 691 to 925 MB (one run each)
        arrival, published, newest = {}, {}, {}
        types = {TOPOLOGY: Topology, REST_STATE: RestState, YARN_STATE: YarnState}

        def first(topic, m, info):   # arrival, and the publisher's DDS source timestamp (ns, wall clock), of the
            g = gen(topic, m)                                  # first message of each generation
            newest[topic] = max(newest.get(topic, 0), g)
            if (topic, g) not in arrival:
                published[(topic, g)] = info["source_timestamp"]
                arrival[(topic, g)] = time.perf_counter()
        for topic in (TOPOLOGY, REST_STATE, YARN_STATE):
            probe.node.create_subscription(types[topic], topic, lambda m, info, t=topic: first(t, m, info),
                                           LATCHED if topic != YARN_STATE else STREAM)
        probe.wait_for(lambda: len(newest) == 3, timeout, "first topology, rest state and yarn state")
        edits = [sp for sp in spacings for _ in range(1, len(texts))]
        for i, spacing in enumerate(edits):
            stages = out[spacing]
            text = texts[1] if i % 2 == 0 else texts[0]    # texts alternate two sizes: every save is an edit
            g_topo, g_rest = newest[TOPOLOGY] + 1, newest[REST_STATE] + 1
            tmp = pattern + ".tmp"
            with open(tmp, "w") as f:
                f.write(text)
            t_save, t_save_ns = time.perf_counter(), time.time_ns()
            os.replace(tmp, pattern)               # atomic save, as editors do
            probe.wait_for(lambda: (YARN_STATE, g_rest) in arrival, timeout, f"yarn state of edit {i + 1}")
            keys = {"topology": (TOPOLOGY, g_topo), "rest_state": (REST_STATE, g_rest),
                    "yarn_state": (YARN_STATE, g_rest)}
            for s in STAGES:
                stages[s].append(arrival[keys[s]] - t_save)
                stages[f"{s} published"].append((published[keys[s]] - t_save_ns) * 1e-9)
            progress(f"spacing {spacing:g} s, edit {len(stages['yarn_state'])}/{len(texts) - 1}: "
                     + ", ".join(f"{s} {stages[s][-1] * 1e3:.0f} ms" for s in STAGES))
            time.sleep(spacing)                    # the sim streams the new fabric meanwhile
    finally:
        probe.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return out


def add_arguments(p):
    p.add_argument("--size", type=int, default=None, help="swatch n needles x n (or n + 1) rows (default 20; "
                   "--quick 5)")
    p.add_argument("--edits", type=int, default=None, help="edits (default 20; --quick 3)")
    p.add_argument("--timeout", type=float, default=120.0, help="longest wait for any one message, s")
    p.add_argument("--spacing", default=None, help="seconds from an edit's first yarn state to the next save, "
                   "comma separated (default 0,5; --quick 0,1)")


def run(args, argv) -> int:
    from knit_sim.scene import load_scene, parse_scene
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    size = args.size or (5 if args.quick else 20)
    edits = args.edits or (3 if args.quick else 20)
    rep = common.Report("latency", args.out, argv)
    tmp = tempfile.mkdtemp(prefix="knit-bench-latency-")
    pattern = os.path.join(tmp, "swatch.knit")
    # alternate n x n and n x (n + 1): every edit is a real topology change of the same size class
    texts = [common.jersey_text(size, size + k % 2) for k in range(edits + 1)]
    with open(pattern, "w") as f:
        f.write(texts[0])
    base = open(load_scene("hanging_swatch").source).read()
    scene_text = base.replace("tying: jersey20", f"file: {pattern}")
    scene_path = os.path.join(tmp, "scene.yaml")
    with open(scene_path, "w") as f:
        f.write(scene_text)
    scene = parse_scene(scene_text)
    rep.progress(f"in-process baseline, {edits} edits of a {size}x{size} jersey")
    inproc = np.array([in_process(scene, texts[k]) for k in range(1, edits + 1)])
    rep.progress("in process (median): " + ", ".join(
        f"{n} {1e3 * v:.0f} ms" for n, v in zip(IN_PROCESS, np.median(inproc, axis=0))))
    rep.progress(f"graph: knit up {scene_path} --only pattern,rest_state,sim")
    spacings = [float(x) for x in (args.spacing or ("0,1" if args.quick else "0,5")).split(",")]
    by_spacing = graph(scene_path, pattern, texts, args.timeout, rep.progress, spacings)
    baseline = float(np.median(inproc.sum(axis=1)))

    fig, axes = common.new_figure(len(spacings) + 1, 1, width=5.0)
    for j, (spacing, stages) in enumerate(by_spacing.items()):
        ax = axes[0][j]
        data = [1e3 * np.array(stages[s]) for s in STAGES]
        ax.boxplot(data, showfliers=True)
        for i, d in enumerate(data):
            ax.plot(np.full(len(d), i + 1) + np.random.default_rng(i).uniform(-0.12, 0.12, len(d)), d, ".", ms=4,
                    alpha=0.6)
        ax.set_xticks(range(1, len(STAGES) + 1), ["new topology", "new rest state", "first yarn state"],
                      fontsize=7)
        ax.set_ylabel("ms after the pattern file is saved", fontsize=8)
        ax.set_title(f"live graph, {edits} edits of a {size}x{size} jersey,\nnext edit {spacing:g} s after "
                     f"the first yarn state", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
        ax.tick_params(labelsize=7)
    ax = axes[0][-1]
    names = IN_PROCESS
    ax.boxplot([1e3 * inproc[:, i] for i in range(len(names))])
    ax.set_xticks(range(1, len(names) + 1), [n.replace(" yarn", "\nyarn") for n in names], fontsize=7)
    ax.set_ylabel("ms", fontsize=8)
    ax.set_title("the same work in process (baseline)", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    ax.tick_params(labelsize=7)
    rep.add_figure(fig, "edits", "Left: latency from saving the pattern file to the first new topology, rest "
                   "state and yarn state on the wire (3 node processes), for each spacing of the edits. Right: the "
                   "libraries' time for the same edits in one process.")

    def row(name, v):
        v = np.asarray(v)
        return (name, fmt(1e3 * np.median(v)), fmt(1e3 * np.percentile(v, 10)), fmt(1e3 * np.percentile(v, 90)),
                fmt(1e3 * v.max()), fmt(np.median(v) / baseline))
    rows = [row(f"spacing {spacing:g} s: save → first new {s}", stages[s])
            for spacing, stages in by_spacing.items() for s in STAGES]
    for spacing, stages in by_spacing.items():     # each node's share: from its input's publication to its output's
        pub = {s: np.asarray(stages[f"{s} published"]) for s in STAGES}
        rows += [row(f"spacing {spacing:g} s: pattern node (save → topology published)", pub["topology"]),
                 row(f"spacing {spacing:g} s: rest_state node (topology → rest state published)",
                     pub["rest_state"] - pub["topology"]),
                 row(f"spacing {spacing:g} s: sim node (rest state → first yarn state published)",
                     pub["yarn_state"] - pub["rest_state"])]
    rows += [row(f"in process: {n}", inproc[:, i]) for i, n in enumerate(names)]
    rep.section(f"## {edits} edits of a {size}x{size} jersey (hanging_swatch settings)\n\n"
                f"Baseline: in-process parse + rest state + model build + first yarn state message + first step "
                f"(the sim node publishes the new model's t = 0 state before it steps), median "
                f"{baseline * 1e3:.0f} ms.\n\n" + rep.table(
                    ["stage", "median (ms)", "p10 (ms)", "p90 (ms)", "max (ms)", "× baseline"], rows))
    rep.finish()
    return 0
