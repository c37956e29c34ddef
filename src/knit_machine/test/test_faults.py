"""Faults on request: the twin stays consistent (a valid topology of what the machine really did)."""
import pytest
import knit_topology as kt
from knit_machine import program as P
from knit_machine.events import CRITICAL, ERROR, PAUSED, RECOVERABLE, WARNING, MachineProfile, parse_fault

from machine_testutil import knit, rib2x2_knitout

JERSEY = "g*10\n" * 8


def test_dropped_stitch_grows_the_fabric_the_machine_made():
    program = P.from_alphabet(JERSEY)
    vm, twin, events, verdicts, _ = knit(program, ["dropped_stitch:row=3:needle=4"])
    assert vm.done
    faults = [e for e in events if e.kind == "fault"]
    assert [(f.data["severity"], f.data["code"], f.data["row"], f.data["needle"]) for f in faults] == \
        [(WARNING, "DROPPED_LOOP", 3, 4)]
    # what happened, as knitout: row 3 drops f4 instead of knitting it
    expected = kt.parse_knitout(twin.knitout())
    assert kt.same_fabric(twin.topology, expected)
    assert "drop f4" in twin.knitout()
    held_before = [lp.id for lp in twin.topology.loops if lp.row == 2 and lp.needle == 4]
    assert held_before and held_before[0] in twin.topology.unconsumed      # the loop that fell is a live loop
    row3 = [lp for lp in twin.topology.loops if lp.row == 3]
    assert len(row3) == 9 and 4 not in {lp.needle for lp in row3}
    row4_at_4 = [lp for lp in twin.topology.loops if lp.row == 4 and lp.needle == 4]
    assert row4_at_4 and row4_at_4[0].through == ()                       # knitting on goes on an empty needle
    assert len(twin.topology.rows) == 8


def test_carrier_jam_mid_row_pauses_and_leaves_the_last_rows_intact():
    program = P.from_knitout(rib2x2_knitout(width=8, rows=6))
    vm, twin, events, verdicts, _ = knit(program, ["carrier_jam:row=3:needle=5"])
    assert vm.state == PAUSED
    fault = [e for e in events if e.kind == "fault"][-1].data
    assert (fault["severity"], fault["code"], fault["row"], fault["needle"]) == (RECOVERABLE, "CARRIER_JAM", 3, 5)
    # mid-row: some needle ops of row 3 are done, but the twin serves the 3 complete rows
    assert any(e.kind == "op" and e.data["row"] == 3 for e in events)
    assert twin.rows_done == 3 and not twin.errors
    assert kt.same_fabric(twin.topology, kt.parse_knitout(rib2x2_knitout(width=8, rows=3)))
    # resume finishes the row and the job: the fabric is the program's
    assert vm.resume() == "resumed"
    while not vm.done:
        verdicts += twin.feed_all(vm.advance(0.02))
    assert kt.fabric_diff(twin.topology, program.topology) == ""


def test_rack_beyond_the_limit_stops_the_machine_without_corrupting_the_twin():
    program = P.load_named("cable")
    vm, twin, events, _, _ = knit(program, ["rack_beyond_limit:row=2"])
    assert vm.state == ERROR
    fault = [e for e in events if e.kind == "fault"][-1].data
    assert (fault["severity"], fault["code"]) == (CRITICAL, "RACK_OUT_OF_RANGE") and "limit" in fault["message"]
    assert twin.rows_done == 2 and twin.machine.rack == 0.0
    assert vm.resume() == "resumed"     # the bad racking is skipped
    while not vm.done:
        twin.feed_all(vm.advance(0.02))
    assert kt.fabric_diff(twin.topology, program.topology) == ""


def test_a_program_racking_past_the_machines_limit_aborts_the_job():
    program = P.load_named("cable")                      # racks by 2
    narrow = MachineProfile(carriers=("1",), max_rack=1.0)
    vm, twin, events, _, _ = knit(program, profile=narrow)
    assert vm.state == ERROR and "job" in vm.fault_message
    assert vm.resume().startswith("cannot resume")
    rows = twin.rows_done
    assert twin.topology is not None and len(twin.topology.rows) == rows and not twin.errors
    assert vm.advance(1.0) == []


def test_events_out_of_order_and_duplicated_give_the_same_twin():
    program = P.from_knitout(rib2x2_knitout())
    _, twin, events, _, _ = knit(program)
    from knit_machine.growth import Twin
    shuffled = Twin()
    seq = [e for e in events if "seq" in e.data]
    info = [e for e in events if e.kind == "info"]
    order = info + seq[1::2] + seq[0::2] + seq[:5]   # odd first, then even, then some again
    shuffled.feed_all(order)
    assert kt.same_fabric(shuffled.topology, twin.topology)


def test_events_before_their_machine_info_are_replayed_under_it():
    # DDS delivers each topic on its own: the latched MachineInfo can come after the first rows of the job
    program = P.from_knitout(rib2x2_knitout())
    _, twin, events, _, _ = knit(program)
    info = [e for e in events if e.kind == "info"]
    seq = [e for e in events if "seq" in e.data]
    from knit_machine.growth import Twin
    late = Twin()
    early_rows = [v for v in late.feed_all(seq[: len(seq) // 2]) if v.kind == "row"]
    assert early_rows, "the first half of the job grows rows before the info comes"
    rows = [v for v in late.feed_all(info + info + seq[len(seq) // 2:]) if v.kind == "row"]
    assert kt.same_fabric(late.topology, twin.topology) and late.rows_done == twin.rows_done
    assert late.profile == twin.profile
    assert len(rows) == twin.rows_done, "the replayed rows are published again, the same info twice changes nothing"
    # a new job (another info) starts over
    from knit_machine.events import Event
    again = Event("info", dict(info[0].data, model="other"), info[0].t + 1.0)
    assert late.feed(again) == [] and late.rows_done == 0 and late.profile.model == "other"


def test_an_impossible_operation_is_reported_and_skipped():
    from knit_machine.events import Event
    from knit_machine.growth import Twin
    t = Twin()
    bad = Event("op", {"seq": 1, "op": 4, "bed": 0, "needle": 3, "target_bed": 1, "target_needle": 3,
                       "carriers": [], "direction": 0, "pass_id": 0, "row": 0, "source_line": 0})
    v = t.feed(bad)
    assert v[0].kind == "error" and "empty" in v[0].message and t.next_seq == 2


def test_fault_specs_are_checked():
    assert parse_fault("carrier_jam:row=2").needle is None
    for bad in ("jam:row=1", "dropped_stitch", "dropped_stitch:row=x", "carrier_jam:row=1:col=2"):
        try:
            parse_fault(bad)
        except ValueError as e:
            assert bad.split(":")[0] in str(e) or "row" in str(e)
        else:
            raise AssertionError(f"{bad} accepted")


def test_a_fault_at_a_needle_the_row_does_not_work_happens_at_the_nearest_worked_one():
    vm, twin, events, _, _ = knit(P.from_alphabet("g*6\n" * 3), ["dropped_stitch:row=1:needle=40"])
    (fault,) = [e.data for e in events if e.kind == "fault"]
    assert (fault["row"], fault["needle"]) == (1, 5) and vm.done


def test_a_job_is_built_from_its_settings_and_warns_of_faults_past_its_last_row():
    from knit_machine.virtual import build_job
    vm, summary, warning = build_job(P.from_alphabet(JERSEY), carriage_speed=0.8, max_rack=2.0,
                                     faults=["", "dropped_stitch:row=3:needle=4", "carrier_jam:row=20"])
    assert vm.pace.carriage_speed == 0.8 and vm.profile.max_rack == 2.0 and len(vm.faults) == 2
    assert summary.startswith("8 rows (alphabet program), 0.8 m/s")
    assert "carrier_jam:row=20" in warning and "last row (7)" in warning
    assert build_job(P.from_alphabet(JERSEY))[2] == ""
    with pytest.raises(ValueError, match="carriage_speed"):
        build_job(P.from_alphabet(JERSEY), carriage_speed=0.0)


def test_the_job_clock_waits_for_listeners_then_counts_machine_time():
    from knit_machine.events import JobClock
    clock = JobClock(now=10.0, delay=0.5)
    assert clock.step(10.2, have=5, want=1, timeout=3.0) == (None, "")      # never before the delay
    dt, note = clock.step(10.6, have=0, want=1, timeout=3.0)
    assert dt is None and "waiting for 1 subscribers" in note
    assert clock.step(10.7, have=0, want=1, timeout=3.0) == (None, "")      # the note is logged once
    assert clock.step(11.0, have=1, want=1, timeout=3.0) == (0.0, "") and clock.started
    assert clock.step(11.25, have=0, want=1, timeout=3.0) == (0.25, "")    # started: listeners no longer matter
    clock.resume(20.0)
    assert clock.step(20.5, have=0, want=1, timeout=3.0) == (0.5, "")      # paused time is no machine time
    late = JobClock(now=0.0)
    assert late.step(2.9, 0, 1, 3.0)[0] is None and late.step(3.0, 0, 1, 3.0)[0] == 0.0  # the timeout starts it
