"""Follow a machine end to end: `knit up follow_machine` runs the virtual machine and the twin as processes,
the twin grows /knit/topology row by row, the recorder bags the machine events, and the bag re-grows the same
fabric."""
import re
import signal

import numpy as np

import knit_topology as kt
from knit_interfaces.msg import RowDone, Topology
from knit_machine.replay import bag_events, regrow
from knit_ros.msgconv import arrays
from knit_ros.qos import LATCHED, TOPOLOGY
from knit_ros.testing import Probe
from knit_topology import convert

PARAMS = """
virtual_machine:
  ros__parameters:
    tying: jersey
    row_time: 0.05
    carriage_speed: 2.0
    faults: ["dropped_stitch:row=3:needle=4"]
    min_subscribers: 2             # the twin and the recorder (events are volatile)
    start_timeout: 90.0            # s; on a loaded machine the recorder may take long to subscribe
recorder:
  ros__parameters:
    bag_dir: {bag}
"""


def test_follow_machine_grows_row_by_row_and_the_bag_regrows_it(tmp_path, knit_up, ros):
    bag = tmp_path / "session"
    params = tmp_path / "params.yaml"
    params.write_text(PARAMS.format(bag=bag))
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        probe.subscribe(RowDone, "/knit/machine/row_done", __import__("knit_machine.nodeutil").nodeutil.EVENTS)
        graph = knit_up("follow_machine", "--only", "virtual_machine,machine_twin,recorder",
                        "--params-file", str(params))
        graph.wait_for(1, "job done", timeout=150)
        probe.wait_for(lambda: [m for m in probe.messages(TOPOLOGY) if len(m.row_direction) == 8], 60,
                       "the topology of all 8 rows")
    finally:
        topos = probe.messages(TOPOLOGY)
        probe.close()
    graph.proc.send_signal(signal.SIGINT)
    rc, out = graph.finish()
    assert rc == 0, out
    assert "[machine_twin]" in out and "DROPPED_LOOP at row 3, needle f4" in out
    live = topos[-1]
    assert live.source == "machine:virtual" and live.format == "knitout"
    # row by row: one topology per row done from row 2 on (the twin's own log; a latched depth-1 topic may skip
    # intermediate messages for a slow subscriber)
    grown = [int(m.group(1)) for m in re.finditer(r"\[machine_twin\].*topology \d+: row \d+ done: (\d+) rows", out)]
    assert grown == list(range(2, 9)), grown
    assert len(live.row_direction) == 8 and live.generation == 7
    # the bag replays to the same final state
    events = bag_events(bag)
    assert {e.kind for e in events} >= {"info", "pass", "op", "row_done", "fault", "carrier"}
    twin, verdicts = regrow(events)
    assert not twin.errors and [v.kind for v in verdicts].count("row") == 8
    replayed = convert.to_fields(twin.topology)
    got = arrays(live)
    for key in convert.ARRAYS:
        np.testing.assert_array_equal(replayed[key], got[key], err_msg=key)
    assert kt.same_fabric(kt.parse_knitout(live.pattern_text), twin.topology)
