"""What real V-bed programs use (issue 15), with our own small programs: empty-needle operations, machine
profiles and racking, sliders, split, x- extensions, releasehook, carriers by name, stitch settings, and
several-MB programs read as a stream."""
import pytest

import knit_topology as kt
from knit_topology import parse_knitout as pk
from knit_topology.generate import jersey_program
from knit_topology.model import Bed

F, B = Bed.FRONT, Bed.BACK


def ko(body, machine_header="SWG091N2", carriers="1 2 3 4 5 6 7 8 9 10", **kw):
    head = ";!knitout-2\n" + (f";;Machine: {machine_header}\n" if machine_header else "") + f";;Carriers: {carriers}\n"
    return pk(head + body, source="p.k", **kw)


def codes(t):
    return [w.code for w in t.warnings]


# -- empty needles: the specification moves "the loops held", i.e. none; machines do nothing ----------------------
def test_transfer_from_empty_needle_is_a_noop_with_a_located_warning():
    t = ko("in 1\nknit + f0 1\nknit + f1 1\nxfer f0 b0\nxfer f2 b2\nxfer f3 b3\nknit - b0 1\n")
    assert len(t.transfers) == 1 and t.transfers[0].loops == (0,)
    (w,) = t.warnings
    assert (w.code, w.line, w.column, w.count) == ("empty-transfer", 8, 1, 2)
    assert str(w).startswith("p.k:8:1: warning: transfer from empty needle f2") and "2 times" in str(w)
    assert t.loops[2].through == (0,)


def test_knit_tuck_drop_on_empty_needles_follow_the_spec_silently():
    t = ko("in 1\nknit + f0 1\ntuck + f1 1\ndrop f5\nknit + f9\nknit - f1 1\n")
    assert t.warnings == ()
    assert t.loops[0].through == () and t.loops[2].through == (1,)  # knit on empty: a new loop (cast-on)


def test_split_moves_held_loops_and_on_an_empty_needle_only_forms_a_loop():
    t = ko("in 1\nknit + f0 1\nknit + f1 1\nsplit + f0 b0 1\nsplit + f4 b4 1\nknit - b0 1\n")
    s = t.loops[2]
    assert s.kind == kt.LoopKind.SPLIT and s.through == (0,)
    assert t.loops[3].through == () and t.loops[4].through == (0,)
    assert [(x.from_bed, x.to_bed, x.loops) for x in t.transfers] == [(F, B, (0,))]


# -- machine profiles and racking ---------------------------------------------------------------------------
@pytest.mark.parametrize("header,profile", [("SWG091N2", "swg_vbed"), ("SWGN2", "swg_vbed"),
                                            ("Kniterate", "kniterate"), (None, "legacy")])
def test_profile_from_the_machine_header(header, profile):
    assert ko("in 1\nknit + f0 1\n", machine_header=header, carriers="1 2").profile == profile


def test_unknown_machine_warns_and_the_caller_choice_wins():
    t = ko("in 1\nknit + f0 1\n", machine_header="MegaKnit 9000")
    assert t.profile == "legacy" and codes(t) == ["machine-profile"] and t.warnings[0].line == 2
    t = ko("in 1\nknit + f0 1\n", machine="kniterate", carriers="1 2")
    assert t.profile == "kniterate" and "as requested" in str(t.warnings[0])
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\n", machine="no-such-machine")
    assert e.value.code == "unknown-machine" and "swg_vbed" in str(e.value)


def test_alphabet_selects_a_profile_with_at_machine():
    t = kt.parse_alphabet("@machine kniterate\nR7 --------g\n")
    assert t.profile == "kniterate"
    with pytest.raises(kt.MachineError) as e:
        kt.parse_alphabet("R7 --------g\n")  # legacy racks to 4
    assert e.value.code == "rack-limit"


def test_racking_up_to_the_profile_limit():
    body = "in 1\nknit + f20 1\nrack {r}\nknit + b{b} 1\n"
    for r in (-8, -5, 5, 8):  # swg_vbed: +-8
        t = ko(body.format(r=r, b=20 - r))
        assert t.rows[-1].racking == r
    with pytest.raises(kt.MachineError) as e:
        ko(body.format(r=9, b=11))
    assert (e.value.line, e.value.code) == (6, "rack-limit") and "±8" in str(e.value)
    with pytest.raises(kt.MachineError) as e:
        ko(body.format(r=5, b=15), machine="legacy")
    assert e.value.code == "rack-limit" and "±4" in str(e.value)


def test_fractional_racking_per_profile():
    body = "in 1\nrack {r}\nknit + f0 1\nknit + b0 1\n"
    assert ko(body.format(r=0.25)).rows[0].racking == 0.25           # SWG quarter pitch
    assert ko(body.format(r=-0.75)).rows[0].racking == -0.75
    with pytest.raises(kt.MachineError) as e:
        ko(body.format(r=0.5))
    assert e.value.code == "rack-fraction" and "0.25" in str(e.value)
    assert ko(body.format(r=1.5), machine_header="Kniterate", carriers="1 2 3 4 5 6").rows[0].racking == 1.5
    assert ko(body.format(r=0.3), machine_header=None).rows[0].racking == 0.3  # legacy: any fraction


def test_single_bed_profile_refuses_the_back_bed_and_racking():
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\nknit + b0 1\n", machine="brother_single_bed")
    assert (e.value.line, e.value.code) == (6, "no-back-bed")
    with pytest.raises(kt.MachineError) as e:
        kt.parse_alphabet("@machine brother\nR1 gg\n")
    assert e.value.code == "rack-limit"
    with pytest.raises(kt.MachineError) as e:
        kt.parse_alphabet("@machine brother\ngg\nee\n")
    assert e.value.code == "no-back-bed" and e.value.line == 3


def test_profile_from_a_yaml_file(tmp_path):
    p = tmp_path / "wide.yaml"
    p.write_text("name: wide\nbeds: 2\nneedles: 1000\nmax_rack: 12\nsliders: true\n")
    t = ko("in 1\nknit + f0 1\nknit + f999 1\nrack 12\nknit + f0 1\n", machine=str(p))
    assert t.profile == "wide" and t.needle_count == 1000
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nneedels: 3\n")
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\n", machine=str(bad))
    assert "needels" in str(e.value)


def test_shipped_profiles_load():
    for name in kt.profiles.names():
        p = kt.load_profile(name)
        assert p.name == name and p.needles > 0 and p.beds in (1, 2)
    assert kt.load_profile("swg_vbed").sliders and not kt.load_profile("kniterate").sliders


# -- sliders ---------------------------------------------------------------------------------------------------
def test_sliders_hold_loops_while_the_needle_knits():
    # f1's loop parks on the back slider bs1; f1 knits a new loop (the parked one is untouched), then the
    # parked loop comes back and the next knit on f1 pulls through both
    t = ko("in 1\nknit + f0 1\nknit + f1 1\nknit + f2 1\nxfer f1 bs1\nknit - f2 1\nknit - f1 1\nknit - f0 1\n"
           "xfer bs1 f1\nknit + f1 1\n")
    parked = t.loops[1]
    assert [(x.from_bed, x.from_slider, x.to_bed, x.to_slider) for x in t.transfers] == [
        (F, False, B, True), (B, True, F, False)]
    new_f1 = t.loops[4]
    assert new_f1.needle == 1 and new_f1.through == ()        # the needle was empty, its slider was not
    assert t.loops[-1].through == (1, 4)                      # both loops, back together on f1
    assert (parked.final_bed, parked.final_needle) == (F, 1)


def test_loops_left_on_a_slider_sit_at_its_needle():
    t = ko("in 1\nknit + f0 1\nknit + f1 1\nxfer f1 bs1\n")
    assert t.held == (((F, 0), (0,)), ((B, 1), (1,)))
    assert (t.loops[1].final_bed, t.loops[1].final_needle) == (B, 1)


def test_slider_errors():
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\nxfer f0 bs0\n", machine="kniterate", carriers="1")
    assert (e.value.line, e.value.code) == (6, "no-sliders")
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\ntuck + bs0 1\n")
    assert e.value.code == "slider-stitch"
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\nxfer f0 fs0\n")
    assert e.value.code == "same-bed"


# -- extensions, hooks, carriers, settings -----------------------------------------------------------------------
def test_unknown_extensions_are_ignored_with_a_warning_known_ones_are_settings():
    t = ko("in 1\nx-made-up 3\nx-made-up 4\nx-other\nx-speed-number 300\nknit + f0 1\n;;X-Thing: 1\n")
    w = {x.message.split("'")[1]: x for x in t.warnings}
    assert (w["x-made-up"].line, w["x-made-up"].column, w["x-made-up"].count) == (5, 1, 2)
    assert w["x-other"].line == 7 and all(x.code == "unknown-extension" for x in t.warnings)
    assert t.rows[0].settings == (("x-speed-number", "300"),)
    t = pk(";!knitout-2\n;;X-Presser: auto\n;;Carriers: 1\nin 1\nknit + f0 1\n")
    assert [(x.code, x.line) for x in t.warnings] == [("unknown-extension", 2)]


def test_stitch_settings_are_row_metadata():
    t = ko("in 1\nstitch 5 5\nx-stitch-number 61\nknit + f0 1\nknit + f1 1\nx-stitch-number 70\n"
           "knit - f1 1\nknit - f0 1\n")
    assert t.rows[0].settings == (("stitch", "5 5"), ("x-stitch-number", "61"))
    assert t.rows[1].settings == (("stitch", "5 5"), ("x-stitch-number", "70"))
    assert t.header["settings"] == "stitch 5 5; x-stitch-number 70"
    plain = ko("in 1\nknit + f0 1\nknit + f1 1\nknit - f1 1\nknit - f0 1\n")
    assert kt.same_fabric(t, plain)  # settings tune the machine, not which loop goes through which


def test_releasehook():
    t = ko("inhook 1\ntuck - f1 1\ntuck - f0 1\nreleasehook 1\nknit + f0 1\nknit + f1 1\nouthook 1\n")
    assert t.warnings == () and len(t.loops) == 4
    t = ko("inhook 1\nreleasehook 1\nknit + f0 1\n")
    assert [(w.code, w.line, w.column) for w in t.warnings] == [("early-releasehook", 5, 13)]
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\nreleasehook 1\n")
    assert (e.value.line, e.value.code) == (6, "carrier")


def test_carriers_by_name():
    t = ko("in B\nin A\nknit + f0 A\nknit + f1 B\n", machine_header=None, carriers="A B C")
    assert [l.yarn for l in t.loops] == [0, 1] and [r.yarn for r in t.rows] == [0, 1]
    with pytest.raises(kt.MachineError) as e:
        ko("in A\nknit + f0 D\n", machine_header=None, carriers="A B C")
    assert (e.value.line, e.value.column, e.value.code) == (4, 11, "carrier") and "A B C" in str(e.value)
    # a machine with named carriers: other names are a warning, more carriers than it has an error
    t = ko("in A\nknit + f0 A\n", machine_header="Kniterate", carriers="A B")
    assert codes(t) == ["carrier-names"]
    with pytest.raises(kt.MachineError) as e:
        ko("in 1\nknit + f0 1\n", machine_header="Kniterate", carriers="1 2 3 4 5 6 7")
    assert (e.value.line, e.value.code) == (3, "carrier")


# -- several MB, read as a stream ------------------------------------------------------------------------------
def test_a_several_mb_program_imports_as_a_stream(tmp_path, monkeypatch):
    path = tmp_path / "big.k"
    path.write_text(jersey_program(150, 1100))       # 165,150 loops, 2.2 MB
    size = path.stat().st_size
    assert size > 2_000_000
    import knit_topology.library as lib

    reads = []
    real_open = open

    class Spy:
        def __init__(self, f):
            self.f = f

        def read(self, n=-1):
            data = self.f.read(n)
            reads.append(len(data))
            return data

        def __iter__(self):
            for line in self.f:
                reads.append(len(line))
                yield line

        def __getattr__(self, name):
            return getattr(self.f, name)

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

    monkeypatch.setattr(lib, "open", lambda *a, **k: Spy(real_open(*a, **k)), raising=False)
    t = kt.load_file(path)
    assert len(t.loops) == 150 * 1100 + 150 and len(t.rows) == 1102
    assert max(reads) <= (1 << 20) + 64 < size      # never the whole file at once
    assert codes(t) == ["empty-transfer"] and t.warnings[0].count == 75


def test_a_program_over_the_loop_budget_is_refused_before_it_runs(monkeypatch):
    from knit_topology.machine import Machine

    calls = []
    monkeypatch.setattr(Machine, "knit", lambda self, *a: calls.append(a))
    text = jersey_program(100, 100)                  # 10,100 loop-forming operations
    with pytest.raises(kt.LimitError) as e:
        kt.parse(text, max_loops=5_000)
    assert (e.value.limit, e.value.count, e.value.value) == ("max_loops", 10_100, 5_000)
    assert "max_loops" in str(e.value) and calls == []
