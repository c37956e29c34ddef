"""Knitout import: operations, headers, row grouping, errors with line numbers."""
import pytest

import knit_topology as kt
from knit_topology import parse_knitout as pk
from knit_topology.model import Bed, LoopKind

F, B = Bed.FRONT, Bed.BACK
HEAD = ";!knitout-2\n;;Machine: SWGN2\n;;Gauge: 15\n;;Carriers: 1 2 3\n"


def k(body, **kw):
    return pk(HEAD + body, source="t.k", **kw)


def kerr(body, cls=kt.PatternError, **kw):
    with pytest.raises(cls) as e:
        k(body, **kw)
    return e.value


def test_headers_and_yarn_is_carrier_index():
    t = k("in 2\nknit + f0 2\nknit + f1 2\n")
    assert t.header["Machine"] == "SWGN2" and t.header["version"] == "2"
    assert t.gauge == 15.0 and t.format == "knitout"
    assert [l.yarn for l in t.loops] == [1, 1]


def test_rows_follow_carriage_passes():
    t = k("inhook 1\nknit + f0 1\nknit + f1 1\nreleasehook 1\nknit - f1 1\nknit - f0 1\n"
          "knit + f0 1\nknit + f0 1\n")  # same needle twice: two passes
    assert [len(r.loops) for r in t.rows] == [2, 2, 1, 1]
    assert [r.direction for r in t.rows] == [1, -1, 1, 1]
    assert [r.source_line for r in t.rows] == [6, 9, 11, 12]
    assert t.loops[2].through == (1,) and t.loops[3].through == (0,)


def test_front_and_back_in_one_pass_by_position():
    t = k("in 1\nknit + f0 1\nknit + b0 1\nknit + f1 1\nknit + b1 1\n")
    assert len(t.rows) == 1
    # going backwards in position starts a new pass
    t = k("in 1\nrack 1\nknit + f2 1\nknit + b0 1\n")  # b0 sits at position 1 < 2
    assert len(t.rows) == 2


def test_tuck_split_drop_amiss_miss():
    t = k("in 1\nknit + f0 1\ntuck + f0 1\nknit - f0 1\n")
    assert t.loops[1].kind == LoopKind.TUCK and t.loops[2].through == (0, 1)
    t = k("in 1\nknit + f0 1\nsplit + f0 b0 1\n")
    s = t.loops[1]
    assert s.kind == LoopKind.SPLIT and s.through == (0,)
    assert (t.loops[0].final_bed, t.loops[0].final_needle) == (B, 0)
    assert t.held == (((F, 0), (1,)), ((B, 0), (0,)))
    assert t.unconsumed == (1,)  # the old loop was pulled through, the split loop was not
    t = k("in 1\nknit + f0 1\nknit + f1 1\ndrop f0\namiss f1\nmiss - f0 1\n")
    assert t.held == (((F, 1), (1,)),) and t.unconsumed == (0, 1)
    t = k("in 1\nknit + f0 1\nknit + f0\n")  # knit without carriers = drop
    assert t.held == () and t.unconsumed == (0,)


def test_xfer_racking_and_negative_needles():
    t = k("in 1\nknit + f-2 1\nknit + f-1 1\nxfer f-2 b-2\nrack -1\nxfer b-2 f-3\nrack 0\n"
          "knit - f-1 1\nknit - f-2 1\nknit - f-3 1\n")
    assert t.min_needle == -3 and t.needle_count == 3
    moved = t.loops[0]
    assert (moved.final_bed, moved.final_needle) == (F, -3)
    assert [x.racking for x in t.transfers] == [0.0, -1.0]
    assert t.loops[-1].through == (0,) and t.loops[-2].through == ()


def test_fractional_racking_for_stitches_not_transfers():
    t = k("in 1\nrack 0.25\nknit + f0 1\nknit + b0 1\n")
    assert t.rows[0].racking == 0.25 and len(t.rows) == 1
    e = kerr("in 1\nknit + f0 1\nrack 0.25\nxfer f0 b0\n", kt.MachineError)
    assert (e.line, e.code) == (8, "misaligned")


def test_xfer_errors():
    e = kerr("in 1\nknit + f0 1\nxfer f1 b1\n", kt.MachineError, empty_transfer="error")
    assert (e.line, e.column, e.code) == (7, 1, "empty-transfer")
    assert k("in 1\nknit + f0 1\nxfer f1 b1\n", allow_empty_transfer=True).transfers == ()
    e = kerr("in 1\nknit + f0 1\nxfer f0 f1\n", kt.MachineError)
    assert e.code == "same-bed"
    e = kerr("in 1\nknit + f0 1\nxfer f0 b1\n", kt.MachineError)
    assert e.code == "misaligned" and "racking -1" in str(e)


def test_rack_limit():
    # HEAD names an SWG machine: the swg_vbed profile racks to 8; the legacy profile (today's limits) to 4
    assert k("in 1\nknit + f0 1\nrack 5\nknit + f0 1\n").profile == "swg_vbed"
    e = kerr("in 1\nknit + f0 1\nrack 9\n", kt.MachineError)
    assert (e.line, e.column, e.code) == (7, 6, "rack-limit")
    e = kerr("in 1\nknit + f0 1\nrack 5\n", kt.MachineError, machine="legacy")
    assert (e.line, e.column, e.code) == (7, 6, "rack-limit") and "legacy" in str(e)


@pytest.mark.parametrize("body,line,col,cls,code", [
    ("in 1\nknit + f0 1\nfrobnicate f0\n", 7, 1, kt.UnsupportedError, "unknown-op"),
    ("in 1\nknit + fs0 1\n", 6, 1, kt.MachineError, "slider-stitch"),
    ("in 1\nin 2\nknit + f0 1 2\n", 7, 13, kt.UnsupportedError, "unsupported"),
    ("knit + f0 1\n", 5, 11, kt.MachineError, "carrier"),
    ("in 1\nknit + f0 4\n", 6, 11, kt.MachineError, "carrier"),
    ("in 1\nin 1\n", 6, 4, kt.MachineError, "carrier"),
    ("in 1\nout 1\nknit + f0 1\n", 7, 11, kt.MachineError, "carrier"),
    ("in 1\nreleasehook 1\n", 6, 13, kt.MachineError, "carrier"),
    ("in 1\nknit * f0 1\n", 6, 6, kt.PatternSyntaxError, "bad-direction"),
    ("in 1\nknit + q0 1\n", 6, 8, kt.PatternSyntaxError, "bad-needle"),
    ("in 1\nknit +\n", 6, 1, kt.PatternSyntaxError, "arity"),
    ("in 1\nrack x\n", 6, 6, kt.PatternSyntaxError, "bad-number"),
    ("in 1\nstitch 5\n", 6, 1, kt.PatternSyntaxError, "arity"),
])
def test_op_errors_name_line(body, line, col, cls, code):
    e = kerr(body, cls)
    assert (e.line, e.column, e.code) == (line, col, code), str(e)
    assert str(e).startswith(f"t.k:{line}:{col}: ")


def test_file_level_errors():
    with pytest.raises(kt.PatternSyntaxError) as e:
        pk("knit + f0 1\n")
    assert (e.value.line, e.value.code) == (1, "magic")
    t = pk(";!knitout-3\n;;Carriers: 1\nin 1\nknit + f0 1\n")  # a later version: read, with a warning
    assert [(w.code, w.line) for w in t.warnings] == [("knitout-version", 1)]
    with pytest.raises(kt.PatternSyntaxError) as e:
        pk(";!knitout-2\nin 1\nknit + f0 1\n")
    assert (e.value.line, e.value.code) == (2, "header")
    with pytest.raises(kt.PatternSyntaxError) as e:
        pk(";!knitout-2\n;;Carriers: 1\n;;Gauge: fine\n")
    assert (e.value.line, e.value.code) == (3, "header")
    with pytest.raises(kt.PatternSyntaxError) as e:
        pk(";!knitout-2\n;;Carriers: 1\nin 1\nout 1\n")
    assert e.value.code == "empty"
    with pytest.raises(kt.PatternEncodingError) as e:
        pk(b";!knitout-2\n;;Carriers: 1\nin \xc3\x28\n")
    assert (e.value.line, e.value.column) == (3, 4)


def test_accepted_no_effect_ops_and_comments():
    t = k("; a comment\nin 1\nstitch 5 5\nx-stitch-number 61\npause\n;;NotAHeader: after ops\n"
          "knit + f0 1 ; trailing comment\n;!source: 12\n")
    assert len(t.loops) == 1 and t.header["x-extensions"] == "1"
    assert "NotAHeader" not in t.header


def test_needle_range_wider_than_bed():
    e = kerr("in 1\nknit + f0 1\nknit + f540 1\n", kt.MachineError)  # swg_vbed: 540 needles
    assert (e.line, e.code) == (7, "too-wide")
    e = kerr("in 1\nknit + f0 1\nknit + f200 1\n", kt.MachineError, machine="legacy")
    assert (e.line, e.code) == (7, "too-wide")
    assert len(k("in 1\nknit + f0 1\nknit + f200 1\n", machine="legacy", max_needles=201).loops) == 2


def test_transfer_order_within_a_pass_does_not_matter_but_passes_do():
    a = k("in 1\nknit + f0 1\nknit + f1 1\nxfer f0 b0\nxfer f1 b1\nknit - f1 1\n")
    b = k("in 1\nknit + f0 1\nknit + f1 1\nxfer f1 b1\nxfer f0 b0\nknit - f1 1\n")
    assert kt.same_fabric(a, b)
    c = k("in 1\nknit + f0 1\nknit + f1 1\nxfer f1 b1\nrack 1\nxfer b1 f2\nrack 0\nxfer f0 b0\nknit - f2 1\n")
    d = k("in 1\nknit + f0 1\nknit + f1 1\nxfer f1 b1\nxfer f0 b0\nrack 1\nxfer b1 f2\nrack 0\nknit - f2 1\n")
    assert not kt.same_fabric(c, d) and "transfers" in kt.fabric_diff(c, d)
