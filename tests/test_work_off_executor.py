"""Pattern and rest-state nodes: a long parse/build never blocks callbacks, and the newest input wins.

The nodes run in this process (their own rclpy context and executor thread) so the parse/build can be held
on an Event: the test does not depend on how fast the libraries are.
"""
import threading

import pytest
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import String

import knit_topology as kt
from knit_geometry import rest_state_node
from knit_interfaces.msg import RestState, Topology
from knit_ros.msgconv import fill
from knit_ros.qos import LATCHED, PATTERN_TEXT, REST_STATE, TOPOLOGY
from knit_ros.testing import InProcessNode, Probe
from knit_topology import convert, pattern_node

FLOOD = 40


def _params_reply(probe, node_name):
    """The node's get_parameters service answers: its executor is free."""
    client = probe.node.create_client(GetParameters, f"/{node_name}/get_parameters")
    probe.wait_for(client.service_is_ready, 30, "get_parameters service")
    future = client.call_async(GetParameters.Request(names=["use_sim_time"]))
    probe.wait_for(future.done, 10, f"{node_name} answering while its worker is busy")
    return future.result()


@pytest.fixture
def gate():
    ev = threading.Event()
    yield ev
    ev.set()  # never leave a worker blocked


@pytest.mark.parametrize("newest", ["ggg\nggg\nggg\nggg\n", "gg\ngg\n"], ids=["new text", "the held text again"])
def test_pattern_node_parses_off_the_executor_and_the_newest_text_wins(ros, gate, newest, monkeypatch):
    received, on_text = [], pattern_node.PatternNode._on_text

    def recording_on_text(self, msg):
        on_text(self, msg)
        received.append(msg.data)  # after it is submitted
    monkeypatch.setattr(pattern_node.PatternNode, "_on_text", recording_on_text)
    node = InProcessNode(pattern_node.PatternNode, tying="jersey")
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.wait_for(lambda: probe.messages(TOPOLOGY), 30, "the named tying's topology")
        parsed, real = [], node.node.source._parse

        def slow_parse(raw, fmt, src):
            parsed.append(raw)
            if len(parsed) == 1:
                assert gate.wait(60)
            return real(raw, fmt, src)
        node.node.source._parse = slow_parse

        pub = probe.node.create_publisher(String, PATTERN_TEXT, FLOOD + 10)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "pattern node subscribing text")
        pub.publish(String(data="gg\ngg\n"))
        probe.wait_for(lambda: parsed, 10, "the first parse to start")
        texts = ["g" * (k % 7 + 1) + "\n" + "g" * (k % 7 + 1) + "\n" + "g" * (k // 7 + 1) + "\n"
                 for k in range(FLOOD)]
        texts[-1] = newest  # also the held text itself: its overtaken result must not count as published
        for t in texts:
            pub.publish(String(data=t))
        assert _params_reply(probe, "pattern").values  # callbacks run while the parse is held
        # The node's queue keeps the newest 10 texts of the burst; the gate opens once the newest has arrived.
        probe.wait_for(lambda: len(received) > 1 and received[-1] == texts[-1], 10, "the newest text to reach the node")
        gate.set()
        last = probe.wait_for(lambda: [m for m in probe.messages(TOPOLOGY) if m.pattern_text == texts[-1]], 30,
                              "the newest text's topology")[-1]
        assert len(last.loop_row) == len(newest.replace("\n", ""))
        assert node.node.worker.wait_idle(30)
        # Only the held parse and the newest text were parsed; the held one's result was overtaken.
        assert [p.decode() for p in parsed] == ["gg\ngg\n", texts[-1]]
        assert [m.pattern_text for m in probe.messages(TOPOLOGY)][1:] == [texts[-1]]
    finally:
        gate.set()
        probe.close()
        node.close()


def test_rest_state_node_builds_off_the_executor_and_the_newest_topology_wins(ros, gate, monkeypatch):
    built, real = [], rest_state_node.build_rest_state

    def slow_build(topo, params, **kw):
        built.append(len(topo.loops))
        if len(built) == 1:
            assert gate.wait(60)
        return real(topo, params, **kw)
    monkeypatch.setattr(rest_state_node, "build_rest_state", slow_build)
    node = InProcessNode(rest_state_node.RestStateNode)
    probe = Probe()
    try:
        probe.subscribe(RestState, REST_STATE, LATCHED)
        pub = probe.node.create_publisher(Topology, TOPOLOGY, LATCHED)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "rest node subscribing topology")

        def topo_msg(needles, rows, gen):
            msg = fill(Topology(), convert.to_fields(kt.parse(("g" * needles + "\n") * rows)))
            msg.generation = gen
            return msg
        pub.publish(topo_msg(2, 2, 1))
        probe.wait_for(lambda: built, 10, "the first build to start")
        for k in range(FLOOD):
            pub.publish(topo_msg(2 + k % 5, 2 + k // 5, 2 + k))
        newest = 1 + FLOOD
        assert _params_reply(probe, "rest_state").values
        gate.set()
        got = probe.wait_for(lambda: [m for m in probe.messages(REST_STATE) if m.topology_generation == newest], 60,
                             "the newest topology's rest state")
        assert node.node.worker.wait_idle(30)
        assert [m.topology_generation for m in probe.messages(REST_STATE)] == [newest] and got
        assert len(built) < FLOOD  # most of the flood was superseded before it was built
        assert built[0] == 4 and built[-1] == (2 + (FLOOD - 1) % 5) * (2 + (FLOOD - 1) // 5)
    finally:
        gate.set()
        probe.close()
        node.close()


def test_sim_node_takes_a_new_rest_state_while_a_step_is_held_and_streams_it(ros, gate, monkeypatch, tmp_path):
    """The sim node steps on its own thread: a rest state that arrives during a long step (a first
    factorization: 0.5 s on a 20x20 jersey, minutes on a fabric too big for the machine) is built and published
    at once; the held step is superseded and the new fabric streams after it."""
    import knit_geometry as kg
    from knit_interfaces.msg import YarnState
    from knit_ros.qos import STREAM, YARN_STATE
    from knit_sim import sim_node
    from knit_sim.integrators import Simulator

    scene = tmp_path / "tiny.yaml"
    scene.write_text("pattern: {tying: jersey}\nmaterial: {EA: 20.0, EI: 5.0e-8}\neffects:\n"
                     "  - gravity: {g: [0.0, -9.81, 0.0]}\n  - stretching\n  - bindings\n"
                     "  - pins: {select: top_row}\nintegrator: {name: implicit_euler, dt: 0.01}\n"
                     "run: {duration: 0, output_rate: 20, real_time_factor: 1}\n")
    armed, held = threading.Event(), threading.Event()
    real_advance = Simulator.advance

    def advance(self, duration, budget=None):
        if armed.is_set() and not held.is_set():
            held.set()
            assert gate.wait(60)
        return real_advance(self, duration, budget)
    monkeypatch.setattr(Simulator, "advance", advance)
    node = InProcessNode(sim_node.SimNode, scene=str(scene))
    probe = Probe()
    try:
        probe.subscribe(YarnState, YARN_STATE, STREAM)
        pub = probe.node.create_publisher(RestState, REST_STATE, LATCHED)
        probe.wait_for(lambda: pub.get_subscription_count() > 0, 10, "sim node subscribing rest state")

        def rest_msg(text, gen):
            msg = fill(RestState(), kg.to_fields(kg.build_rest_state(kt.parse(text))))
            msg.generation = gen
            return msg
        pub.publish(rest_msg("gggg\ngggg\n", 1))
        probe.wait_for(lambda: [m for m in probe.messages(YARN_STATE) if m.rest_generation == 1 and m.sim_time > 0],
                       30, "the first fabric streaming")
        armed.set()
        probe.wait_for(held.is_set, 10, "a step held on the gate")
        pub.publish(rest_msg("ggggg\nggggg\nggggg\n", 2))
        first = probe.wait_for(lambda: [m for m in probe.messages(YARN_STATE) if m.rest_generation == 2], 30,
                               "the new fabric's first state while the step is held")[0]
        assert not gate.is_set()
        assert first.sim_time >= max(m.sim_time for m in probe.messages(YARN_STATE) if m.rest_generation == 1)
        assert _params_reply(probe, "sim").values            # services answer meanwhile too
        gate.set()
        probe.wait_for(lambda: [m for m in probe.messages(YARN_STATE)
                                if m.rest_generation == 2 and m.sim_time > first.sim_time + 0.1], 30,
                       "the new fabric streaming after the held step")
        gens = [m.rest_generation for m in probe.messages(YARN_STATE)]
        assert gens == sorted(gens)                          # nothing of the superseded model after the new one
        times = [m.sim_time for m in probe.messages(YARN_STATE)]
        assert times == sorted(times)                        # and time never runs backwards on the wire
    finally:
        gate.set()
        probe.close()
        node.close()
