"""`knit up` with a scene whose machine is an AYAB device: the ayab node talks to a fake firmware on a
pseudo-terminal (pyserial), the twin grows the topology row by row. No hardware."""
import signal

import knit_topology as kt
from knit_interfaces.msg import Topology
from knit_machine.fake_firmware import FakeFirmware, serve_pty
from knit_ros.msgconv import arrays
from knit_ros.qos import LATCHED, TOPOLOGY
from knit_ros.testing import Probe
from knit_topology import convert

SCENE = """
name: follow_ayab
pattern: {{file: ten.knit}}
machine: {{source: ayab, port: "{port}", machine: KH910, start_needle: 0, start_timeout: 90.0}}
geometry: {{yarn_mode: continuous}}
material: {{EA: 20.0, EI: 5.0e-8}}
effects: [gravity, stretching, bindings, {{pins: {{select: top_row}}}}]
integrator: {{name: implicit_euler, dt: 0.01}}
run: {{duration: 0, output_rate: 10.0, real_time_factor: 1}}
"""


def test_knit_up_follows_an_ayab_device_on_a_pty(tmp_path, knit_up, ros):
    port, fw, stop = serve_pty(FakeFirmware(speed=400.0))
    (tmp_path / "ten.knit").write_text("{g*12}*10\n")
    scene = tmp_path / "follow_ayab.yaml"
    scene.write_text(SCENE.format(port=port))
    probe = Probe()
    try:
        probe.subscribe(Topology, TOPOLOGY, LATCHED)
        graph = knit_up(str(scene), "--only", "ayab,machine_twin")
        graph.wait_for(1, "job done: 10 rows knitted", timeout=150)
        done = probe.wait_for(lambda: [m for m in probe.messages(TOPOLOGY) if len(m.row_direction) == 10], 60,
                              "the topology of 10 rows")
    finally:
        probe.close()
        stop()
    graph.proc.send_signal(signal.SIGINT)
    rc, out = graph.finish()
    assert rc == 0, out
    assert fw.lines_knitted == 10 and fw.received.count("cnfLine") == 10 and not fw.errors
    assert done[-1].source == "machine:KH910"
    grown = convert.from_fields(arrays(done[-1]))
    assert kt.fabric_diff(grown, kt.parse_alphabet("{g*12}*10\n")) == ""
