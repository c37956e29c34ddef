"""Streaming a program through the virtual machine grows the same fabric as parsing it at once."""
import pytest

import knit_topology as kt
from knit_machine import program as P
from knit_machine.events import DONE, KNITTING, PAUSED, Event
from knit_machine.virtual import Pace, VirtualMachine

from machine_testutil import knit, rib2x2_knitout


def test_rib2x2_knitout_streamed_equals_parsed_at_once():
    text = rib2x2_knitout(width=8, rows=6)
    program = P.from_knitout(text)
    whole = kt.parse_knitout(text)
    vm, twin, events, verdicts, _ = knit(program)
    assert vm.done and twin.rows_done == 6
    rows = [v for v in verdicts if v.kind == "row"]
    assert len(rows) == 6  # one grown topology per row done
    assert [len(v.topology.rows) for v in rows] == [1, 2, 3, 4, 5, 6]
    assert kt.fabric_diff(twin.topology, whole) == ""
    assert {lp.bed for lp in twin.topology.loops} == {kt.Bed.FRONT, kt.Bed.BACK}
    # every intermediate topology is the program cut after that row
    assert kt.same_fabric(rows[2].topology, kt.parse_knitout(rib2x2_knitout(width=8, rows=3)))
    # and the twin's own record of what was knitted parses to the same fabric
    assert kt.same_fabric(kt.parse_knitout(twin.knitout()), whole)


@pytest.mark.parametrize("name", kt.named_tyings("knitout"))
def test_shipped_knitout_programs_stream_to_their_parse(name):
    text = kt.pattern_path(name + ".k").read_text()
    vm, twin, *_ = knit(P.from_knitout(text))
    assert kt.fabric_diff(twin.topology, kt.parse_knitout(text)) == ""


@pytest.mark.parametrize("name", kt.named_tyings())
def test_alphabet_tyings_stream_to_their_parse(name):
    program = P.load_named(name)
    vm, twin, *_ = knit(program)
    assert kt.fabric_diff(twin.topology, program.topology) == ""


def test_events_are_sequenced_and_timed_at_the_machine_pace():
    program = P.from_alphabet("g*20\n" * 4)
    pace = Pace(carriage_speed=0.254, row_time=0.5, margin=12)   # 100 needles/s at 10 gauge
    vm, twin, events, _, steps = knit(program, pace=pace, dt=0.01)
    seqs = [e.seq for e in events if "seq" in e.data]
    assert seqs == list(range(1, len(seqs) + 1))
    ends = [e.t for e in events if e.kind == "row_done"]
    assert len(ends) == 4
    # a pass crosses 20 needles + 2 x 12 margin = 43 needle pitches at 100 needles/s = 0.43 s, then waits for the
    # 0.5 s row time; the carriage positions of the ops advance 0.01 s per needle
    assert ends[1] - ends[0] == pytest.approx(0.5, abs=0.011)
    ops = [e for e in events if e.kind == "op" and e.data["row"] == 0]
    assert [o.data["needle"] for o in ops] == list(range(20))
    assert ops[1].t - ops[0].t == pytest.approx(0.01, abs=1e-9)
    assert vm.clock == pytest.approx(steps * 0.01)


def test_pause_freezes_the_machine_and_resume_continues():
    program = P.from_alphabet("g*10\n" * 3)
    vm = VirtualMachine(program, Pace(1.0, 0.1))
    first = vm.advance(0.05)
    assert vm.state == KNITTING and first
    assert vm.pause() == "paused" and vm.state == PAUSED
    assert vm.advance(10.0) == [] and vm.state_sample()["state"] == PAUSED
    assert vm.resume() == "resumed"
    rest: list[Event] = []
    while not vm.done:
        rest += vm.advance(0.05)
    assert sum(e.kind == "row_done" for e in first + rest) == 3 and vm.state == DONE


def test_control_answers_pause_and_resume_as_the_services_reply():
    vm = VirtualMachine(P.from_alphabet("g*10\n" * 3), Pace(1.0, 0.1))
    vm.advance(0.05)
    assert vm.control("resume") == (False, "not paused")
    assert vm.control("pause") == (True, "paused")
    assert vm.control("pause") == (True, f"not knitting (state {PAUSED})")   # still paused: the request holds
    assert vm.control("resume") == (True, "resumed") and vm.state == KNITTING


def test_set_next_row_repeats_a_pattern_row():
    program = P.from_alphabet("g*6\nv*6\ng*6\n")
    vm = VirtualMachine(program, Pace(1.0, 0.1))
    events = vm.advance(0.01)
    assert vm.set_next_row(0) == ""          # row 0 is on its way: knit it once more ...
    while not vm.done:
        events += vm.advance(0.05)
    kinds = [[e.data["op"] for e in events if e.kind == "op" and e.data["row"] == r] for r in range(5)]
    assert kinds == [[0] * 6, [0] * 6, [1] * 6, [0] * 6, []]   # ... then on through the pattern: v, g
    dirs = [e.data["direction"] for e in events if e.kind == "pass" and e.data["event"] == 0]
    assert dirs == [1, -1, 1, -1]   # the repeated row is knitted the way the carriage goes
    assert "outside" in vm.set_next_row(7)
    knitout = VirtualMachine(P.from_knitout(rib2x2_knitout()), Pace(1.0, 0.1))
    assert "cannot be reordered" in knitout.set_next_row(0)


def test_bad_programs_fail_before_the_machine_starts_naming_the_line():
    with pytest.raises(kt.PatternError) as e:
        P.from_knitout(";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\nknit + q3 1\n")
    assert e.value.line == 5
    with pytest.raises(kt.PatternError):
        P.from_alphabet("ggxg\n")
    with pytest.raises(ValueError, match="carriage_speed"):
        Pace(carriage_speed=float("nan"))
