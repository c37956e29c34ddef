"""Alphabet grammar and machine semantics."""
import pytest

import knit_topology as kt
from knit_topology import parse_alphabet as pa
from knit_topology.model import Bed, LoopKind

F, B = Bed.FRONT, Bed.BACK


def shape(t):
    """Per row: the (bed letter, needle, kind letter) of its loops in yarn order."""
    return [[("FB"[l.bed] + "KTS"[l.kind], l.needle) for l in (t.loops[i] for i in r.loops)] for r in t.rows]


def test_comments_blank_lines_and_crlf():
    a = pa("# a comment\n\n  gg   # trailing comment\r\n\r\n\tgg\n")
    assert shape(a) == [[("FK", 0), ("FK", 1)], [("FK", 1), ("FK", 0)]]
    assert [r.source_line for r in a.rows] == [3, 5]


def test_repeats_expand_like_hand_typed_rows():
    typed = pa("\n".join(["ggeegg"] * 6))
    for text in ("{ggeegg}*6", "{(g*2e*2)g*2}*6", "{\n((gg)(ee))gg\n}*3\n{\nggeegg\n}*3",
                 "{\n{\nggeegg\n}*2\n}*3", "{gg ee gg}*6"):
        assert kt.same_fabric(pa(text), typed), text


def test_block_repeat_of_two_rows_and_rows_count():
    t = pa("{\ngege\nvnvn\n}*20")
    assert len(t.rows) == 40
    assert [l.kind for l in t.loops[:8]] == [LoopKind.KNIT] * 4 + [LoopKind.TUCK] * 4


def test_headers_fill_topology():
    t = pa("@gauge 7\n@machine SWG091N2\n@yarn wool 2/28 Nm\n@name test\ngg\n")
    assert t.gauge == 7.0
    assert t.header["machine"] == "SWG091N2" and t.header["yarn"] == "wool 2/28 Nm"
    assert (t.format, t.source) == ("alphabet", "<text>")


def test_direction_header_starts_leftward():
    t = pa("@direction -\nggg\nggg")
    assert [r.direction for r in t.rows] == [-1, 1]
    assert [l.needle for l in t.loops[:3]] == [2, 1, 0]


def test_rear_column_is_position_under_racking():
    # at racking +1 (R1) the rear needle facing column c is c - 1
    t = pa("-ee\nR1 -ee")
    assert [(l.bed, l.needle) for l in t.loops] == [(B, 1), (B, 2), (B, 1), (B, 0)]
    assert [r.racking for r in t.rows] == [0.0, 1.0]
    # the second row's loops are new on needles 0 and 1: rear 2's loop is still held
    assert t.loops[3].through == () and t.loops[2].through == (0,)


def test_shift_signs_and_accumulation():
    t = pa("R1\nr3\ng")  # front left 1 = +1, rear left 3 = -3: racking -2
    assert t.rows[0].racking == -2.0
    t = pa("R-1\ng")  # front right 1
    assert t.rows[0].racking == -1.0
    t = pa("r-2 g")  # rear right 2
    assert t.rows[0].racking == 2.0


def test_transfer_moves_loops_and_stacks_on_target():
    # front 0 -> rear 0 (t); R1 (rack +1): rear 0 faces front 1, T in column 1 stacks it on front 1
    t = pa("ggg\nt--\nR1 -T-\nr1 ggg")
    first = {l.needle: l for l in t.loops if l.row == 0}
    assert (first[0].final_bed, first[0].final_needle) == (F, 1)
    second = {l.needle: l for l in t.loops if l.row == 1}
    assert second[1].through == tuple(sorted([first[0].id, first[1].id]))
    assert second[0].through == ()
    assert [(x.from_bed, x.from_needle, x.to_bed, x.to_needle, x.racking) for x in t.transfers] == [
        (F, 0, B, 0, 0.0), (B, 0, F, 1, 1.0)]
    assert all(x.row == 1 for x in t.transfers)
    assert t.rows[1].racking == 0.0


def test_transfers_before_knitting_in_a_mixed_row():
    # [tg]: front loop goes to the rear first, then the front needle knits on an empty needle
    t = pa("g\n[tg]")
    assert t.loops[1].through == ()
    assert (t.loops[0].final_bed, t.loops[0].final_needle) == (B, 0)
    assert t.transfers[0].row == 1
    assert t.held == (((F, 0), (1,)), ((B, 0), (0,)))


def test_two_bed_cell_knits_both_needles_in_written_order():
    t = pa("[ge][ge]\n[eg][eg]")
    assert shape(t) == [[("FK", 0), ("BK", 0), ("FK", 1), ("BK", 1)],
                        [("BK", 1), ("FK", 1), ("BK", 0), ("FK", 0)]]


def test_tuck_stacks_and_knit_pulls_through_all():
    t = pa("g\nv\nv\ng")
    assert [l.kind for l in t.loops] == [LoopKind.KNIT, LoopKind.TUCK, LoopKind.TUCK, LoopKind.KNIT]
    assert t.loops[3].through == (0, 1, 2)
    assert t.unconsumed == (3,)
    assert t.held == (((F, 0), (3,)),)


def test_tuck_on_empty_needle_then_knit():
    t = pa("v\ng")
    assert t.loops[1].through == (0,)


def test_inactive_needles_and_short_rows():
    t = pa("g-g\ng")
    assert [l.needle for l in t.loops] == [0, 2, 0]
    assert t.needle_count == 3 and t.min_needle == 0
    assert t.held == (((F, 0), (2,)), ((F, 2), (1,)))
    t = pa("-gg")
    assert (t.min_needle, t.needle_count) == (1, 2)


def test_inactive_only_and_transfer_only_lines_do_not_flip_direction():
    t = pa("gg\n--\ngg")
    assert [r.direction for r in t.rows] == [1, -1]


def test_loop_records_row_needle_yarn_order_direction():
    t = pa("ge\nge")
    l = t.loops[3]
    assert (l.row, l.needle, l.bed, l.yarn, l.yarn_order, l.direction) == (1, 0, F, 0, 3, -1)


def test_bytes_and_bom_accepted():
    a = pa("\ufeffgg\n".encode("utf-8"))
    assert len(a.loops) == 2


def test_200_by_200_pattern():
    t = pa("{g*200}*200")
    assert len(t.loops) == 40_000 and len(t.pull_through_pairs()) == 199 * 200
    assert t.needle_count == 200


def test_parse_detects_format():
    assert kt.parse("gg").format == "alphabet"
    k = ";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\n"
    assert kt.parse(k).format == "knitout"
    assert kt.parse(k.encode()).format == "knitout"
    assert kt.parse("gg", format="alphabet").format == "alphabet"


def test_load_file_extensions(tmp_path):
    p = tmp_path / "a.knit"
    p.write_text("gg\n")
    assert kt.load_file(p).source == str(p)
    q = tmp_path / "b.k"
    q.write_text(";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\n")
    assert kt.load_file(q).format == "knitout"
    r = tmp_path / "c.txt"
    r.write_text(";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\n")
    assert kt.load_file(r).format == "knitout"
    r.write_text("gge\n")
    assert kt.load_file(r).format == "alphabet"


def test_header_value_and_limits_tighten():
    with pytest.raises(kt.MachineError):
        pa("@needles 4\nggggg")
    with pytest.raises(kt.MachineError) as e:
        pa("@max-rack 1\nR2 g")
    assert e.value.code == "rack-limit"
    with pytest.raises(kt.PatternSyntaxError):
        pa("@needles 999\ng")
    assert len(pa("g" * 300, max_needles=300).loops) == 300
