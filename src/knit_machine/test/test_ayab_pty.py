"""The AYAB adapter against a fake firmware on a pseudo-terminal (os.openpty), through pyserial: no hardware."""
import time

import pytest

import knit_topology as kt
from knit_machine import ayab
from knit_machine import program as P
from knit_machine.ayab_host import AyabHost, rows_from_program
from knit_machine.ayab_link import AyabLink
from knit_machine.events import DONE, PAUSED
from knit_machine.fake_firmware import FakeFirmware, serve_pty
from knit_machine.growth import Twin

DEADLINE = 30.0  # s; the fake carriage knits a row in ~20 ms, the deadline only bounds a hang


def run_link(link, twin, until, deadline=DEADLINE):
    verdicts = []
    t_end = time.monotonic() + deadline
    while not until() and time.monotonic() < t_end:
        verdicts += twin.feed_all(link.poll())
        time.sleep(0.001)
    return verdicts


@pytest.fixture
def device():
    path, fw, stop = serve_pty(FakeFirmware(speed=3000.0))
    yield path, fw
    stop()


def test_pty_knits_10_rows_end_to_end(device):
    path, fw = device
    program = P.from_alphabet("@name ten rows\n{g*16}*10\n")
    rows, cam, width = rows_from_program(program)
    host = AyabHost(rows, width, machine="KH930", start_needle=0, cam=cam)
    link = AyabLink(path, host)
    twin = Twin()
    try:
        assert link.open() == []
        verdicts = run_link(link, twin, lambda: host.state == DONE)
    finally:
        link.close()
    assert host.state == DONE, (host.phase, fw.received, fw.errors)
    assert fw.received[:3] == ["reqInfo", "reqInit", "reqStart"] and fw.received.count("cnfLine") == 10
    assert fw.lines_knitted == 10 and not fw.errors
    assert [v.topology and len(v.topology.rows) for v in verdicts if v.kind == "row"] == list(range(1, 11))
    assert twin.profile.model == "KH930" and twin.profile.firmware == "1.0.0-knit-twin-fake"
    assert kt.fabric_diff(twin.topology, program.topology) == ""   # rows alternate with the carriage


def test_pty_tuck_pattern_selection_and_start_needle(device):
    path, fw = device
    program = P.from_alphabet("(gggv)*4\n" * 4)
    rows, cam, width = rows_from_program(program)
    assert cam == "tuck" and rows[0] == [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14]
    host = AyabHost(rows, width, start_needle=100, cam=cam)
    link, twin = AyabLink(path, host), Twin()
    try:
        link.open()
        run_link(link, twin, lambda: host.state == DONE)
    finally:
        link.close()
    loops = twin.topology.loops
    assert {lp.needle for lp in loops} == set(range(100, 116))
    assert [lp.kind for lp in loops if lp.row == 0 and lp.needle == 103] == [kt.LoopKind.TUCK]


def test_pause_holds_the_next_line_and_resume_sends_it(device):
    path, fw = device
    program = P.from_alphabet("g*8\n" * 4)
    rows, cam, width = rows_from_program(program)
    host = AyabHost(rows, width, start_needle=10, cam=cam)
    link, twin = AyabLink(path, host), Twin()
    try:
        link.open()
        run_link(link, twin, lambda: host.rows_done >= 1)
        host.pause()
        run_link(link, twin, lambda: host.pending_request is not None)
        assert host.state == PAUSED and fw.requested is not None
        held = fw.lines_knitted
        time.sleep(0.1)
        link.poll()
        assert fw.lines_knitted == held   # nothing knitted while the line is held
        data, events = host.resume()
        link.write(data)
        twin.feed_all(events)
        run_link(link, twin, lambda: host.state == DONE)
    finally:
        link.close()
    assert host.state == DONE and twin.rows_done == 4


def test_device_errors_are_faults_not_crashes():
    host = AyabHost([[0, 1]], 2)
    _, events = host.feed(ayab.slip_encode(b"\x77\x00"))
    assert events[0].kind == "fault" and "unknown message id 0x77" in events[0].data["message"]
    host.connect()
    _, events = host.feed(ayab.frame("cnfInfo", api=5, major=0, minor=9, patch=0, suffix=""))
    assert events[0].data["code"] == "PROTOCOL" and "API 5" in events[0].data["message"]
    with pytest.raises(ValueError, match="rear bed"):
        rows_from_program(P.from_alphabet("gege\n"))
    link = AyabLink("/nonexistent/tty", AyabHost([[0]], 1))
    ev = link.open()
    assert ev[0].data["code"] == "DEVICE" and "cannot open /nonexistent/tty" in ev[0].data["message"]


def test_firmware_answers_a_bad_crc_with_checksum_error():
    fw = FakeFirmware()
    bad = bytearray(ayab.encode("reqInit", machine=0))
    bad[-1] ^= 0x55
    fw.receive(ayab.slip_encode(bytes(bad)))
    msgs = [ayab.decode(f) for f in ayab.SlipDecoder().feed(fw.take_output())]
    assert msgs == [ayab.Msg("cnfInit", {"error": 0x04})] and "CRC" in fw.errors[0]


def test_row_request_command_pair_and_set_next_row(device):
    path, fw = device
    program = P.from_alphabet("g*8\n(gv)*4\ng*8\n")
    rows, cam, width = rows_from_program(program)
    host = AyabHost(rows, width, start_needle=20, cam=cam, n_rows=4)
    link, twin = AyabLink(path, host), Twin()
    events = []

    def poll_until(cond):
        t_end = time.monotonic() + DEADLINE
        while not cond() and time.monotonic() < t_end:
            new = link.poll()
            events.extend(new)
            twin.feed_all(new)
            time.sleep(0.001)
    try:
        link.open()
        poll_until(lambda: any(e.kind == "row_command" for e in events))
        assert host.set_next_row(1) == ""       # after pattern row 0, knit the tuck row twice
        poll_until(lambda: any(e.kind == "row_command" and e.data["row"] == 1 for e in events))
        assert host.set_next_row(1) == ""
        poll_until(lambda: host.state == DONE)
    finally:
        link.close()
    cmds = [e.data for e in events if e.kind == "row_command"]
    reqs = [e.data for e in events if e.kind == "row_request"]
    assert [c["pattern_row"] for c in cmds] == [0, 1, 1, 2] and [c["last_line"] for c in cmds] == [0, 0, 0, 1]
    assert [r["line"] for r in reqs][:4] == [0, 1, 2, 3] and cmds[1]["selection"] == [1, 0] * 4
    assert cmds[0]["first_needle"] == 20 and "outside" in host.set_next_row(9)
    tucks = [lp.row for lp in twin.topology.loops if lp.kind == kt.LoopKind.TUCK]
    assert sorted(set(tucks)) == [1, 2] and twin.rows_done == 4


def test_a_host_is_built_from_the_node_settings():
    from knit_machine.ayab_host import build_host
    host, summary = build_host(P.from_alphabet("g*10\n" * 4), machine="KH930", start_needle=0, rows=3)
    assert (host.start, host.stop) == (0, 9) and summary == "4 pattern rows, needles 0..9, knit cam"
    with pytest.raises(ValueError, match="machine"):
        build_host(P.from_alphabet("g*10\n"), machine="KH999")
