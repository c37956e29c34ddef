"""Topological invariants of the shipped tyings, from knitting knowledge (not from the code)."""
from collections import Counter

import pytest

import knit_topology as kt
from knit_topology.model import Bed, LoopKind

F, B = Bed.FRONT, Bed.BACK


def by_row(t):
    return [[t.loops[i] for i in r.loops] for r in t.rows]


def at(t, row, bed, needle):
    [l] = [l for l in t.loops if l.row == row and l.bed == bed and l.needle == needle]
    return l


def test_library_lists_every_required_tying():
    names = set(kt.named_tyings())
    assert {"jersey", "jersey20", "reverse_jersey", "rib1x1", "rib2x2", "derby_rib", "full_cardigan",
            "half_cardigan", "interlock", "cable", "lace_eyelet", "tuck"} <= names
    assert len(set(kt.named_tyings("knitout"))) >= 3


@pytest.mark.parametrize("name,n,r", [("jersey", 8, 8), ("jersey20", 20, 20)])
def test_jersey(name, n, r):
    t = kt.load_named(name)
    assert (len(t.rows), t.needle_count, t.min_needle) == (r, n, 0)
    assert all(l.bed == F and l.kind == LoopKind.KNIT for l in t.loops)
    pairs = t.pull_through_pairs()
    assert len(pairs) == (r - 1) * n
    for c, p in pairs:  # each loop goes through the loop below it on the same needle
        assert t.loops[c].row == t.loops[p].row + 1 and t.loops[c].needle == t.loops[p].needle
    assert all(not l.through for l in t.loops if l.row == 0)  # cast-on row
    assert [l.row for l in (t.loops[i] for i in t.unconsumed)] == [r - 1] * n  # live top edge
    assert [rw.direction for rw in t.rows] == [1, -1] * (r // 2)


def test_jersey_yarn_path_snakes():
    t = kt.load_named("jersey")
    rows = by_row(t)
    assert [l.needle for l in rows[0]] == list(range(8))
    assert [l.needle for l in rows[1]] == list(range(7, -1, -1))
    assert [l.yarn_order for l in t.loops] == list(range(64))


def test_reverse_jersey_all_reverse_stitches():
    t = kt.load_named("reverse_jersey")
    assert all(l.bed == B for l in t.loops)
    assert len(t.pull_through_pairs()) == 7 * 8
    assert all(b == B for (b, _), _ in t.held)


@pytest.mark.parametrize("name,width,pattern", [("rib1x1", 8, "FB"), ("rib2x2", 12, "FFBB")])
def test_ribs(name, width, pattern):
    t = kt.load_named(name)
    for row in by_row(t):
        c = Counter(l.bed for l in row)
        assert c[F] == c[B] == width // 2
        for l in row:  # the wale's bed follows the rib's needle set-out
            assert l.bed == (F if pattern[l.needle % len(pattern)] == "F" else B)
    for c, p in t.pull_through_pairs():  # wales never change bed
        assert (t.loops[c].bed, t.loops[c].needle) == (t.loops[p].bed, t.loops[p].needle)
    assert len(t.pull_through_pairs()) == (len(t.rows) - 1) * width


def test_derby_rib_six_face_three_reverse_wales():
    t = kt.load_named("derby_rib")
    for row in by_row(t):
        c = Counter(l.bed for l in row)
        assert (c[F], c[B]) == (6, 3)
    front = sorted({l.needle for l in t.loops if l.bed == F})
    back = sorted({l.needle for l in t.loops if l.bed == B})
    assert front == [0, 2, 4, 6, 8, 10] and back == [11, 13, 15]  # rib gating, crosses out of action


def test_full_cardigan_tucks_held_then_knitted_through_together():
    t = kt.load_named("full_cardigan")
    assert len(t.rows) == 9
    for r, row in enumerate(by_row(t)[1:], start=1):
        knit_bed, tuck_bed = (F, B) if r % 2 == 1 else (B, F)
        assert all(l.kind == LoopKind.KNIT for l in row if l.bed == knit_bed)
        assert all(l.kind == LoopKind.TUCK and l.through == () for l in row if l.bed == tuck_bed)
        assert Counter(l.bed for l in row) == {F: 4, B: 4}
    # row 2 rear knit on needle 1: through the set-up loop AND the tuck of row 1
    k = at(t, 2, B, 1)
    parents = sorted((t.loops[p].row, t.loops[p].kind) for p in k.through)
    assert parents == [(0, LoopKind.KNIT), (1, LoopKind.TUCK)]
    # from row 2 on, every knit goes through exactly one knit loop and one tuck
    for l in t.loops:
        if l.kind == LoopKind.KNIT and l.row >= 2:
            assert sorted(t.loops[p].kind for p in l.through) == [LoopKind.KNIT, LoopKind.TUCK]
    # last row tucked on the front: each front needle still holds its loop and the tuck
    front_held = [ids for (b, _), ids in t.held if b == F]
    assert len(front_held) == 4 and all(len(ids) == 2 for ids in front_held)


def test_half_cardigan_only_rear_bed_tucks():
    t = kt.load_named("half_cardigan")
    assert all(l.bed == B for l in t.loops if l.kind == LoopKind.TUCK)
    assert sum(l.kind == LoopKind.TUCK for l in t.loops) == 4 * 4
    for l in t.loops:
        if l.bed == F and l.row > 0:
            assert len(l.through) == 1  # plain wales on the front
        if l.bed == B and l.kind == LoopKind.KNIT and l.row > 0:
            assert len(l.through) == 2  # old loop + tuck


def test_interlock_two_interlocked_ribs():
    t = kt.load_named("interlock")
    for r, row in enumerate(by_row(t)):
        assert Counter(l.bed for l in row) == {F: 4, B: 4}
        even_bed = F if r % 2 == 0 else B
        assert all((l.needle % 2 == 0) == (l.bed == even_bed) for l in row)
    for l in t.loops:  # each loop goes through the loop 2 rows down on its own needle
        if l.row >= 2:
            [p] = l.through
            assert (t.loops[p].row, t.loops[p].bed, t.loops[p].needle) == (l.row - 2, l.bed, l.needle)
        else:
            assert l.through == ()
    assert len(t.unconsumed) == 16  # two rows are live at the top


def test_cable_crosses_needles_2_3_with_4_5():
    t = kt.load_named("cable")
    assert len(t.rows) == 8 and all(l.bed == F for l in t.loops)
    moved = {l.needle: l.final_needle for l in t.loops if l.row == 2}
    assert moved == {0: 0, 1: 1, 2: 4, 3: 5, 4: 2, 5: 3, 6: 6, 7: 7}
    assert all(l.final_needle == l.needle for l in t.loops if l.row != 2)
    # row 3 on needle 4 is pulled through the loop formed on needle 2
    assert [t.loops[p].needle for p in at(t, 3, F, 4).through] == [2]
    assert [t.loops[p].needle for p in at(t, 3, F, 2).through] == [4]
    assert len(t.pull_through_pairs()) == 7 * 8
    assert len(t.transfers) == 8 and all(len(x.loops) == 1 for x in t.transfers)
    assert sorted({x.racking for x in t.transfers}) == [-2.0, 0.0, 2.0]
    assert all(x.row == 3 for x in t.transfers)


def test_lace_eyelet_decrease_and_hole():
    t = kt.load_named("lace_eyelet")
    moved = at(t, 2, F, 3)
    assert (moved.final_bed, moved.final_needle) == (F, 2)
    dec = at(t, 3, F, 2)
    assert sorted(t.loops[p].needle for p in dec.through) == [2, 3]  # two loops knitted together
    assert at(t, 3, F, 3).through == ()  # the eyelet: a new loop on an empty needle
    assert len(t.pull_through_pairs()) == 5 * 7  # 6 rows of 7, minus the hole, plus the decrease
    assert [(x.from_bed, x.from_needle, x.to_bed, x.to_needle) for x in t.transfers] == [
        (F, 3, B, 3), (B, 3, F, 2)]


def test_tuck_stitch():
    t = kt.load_named("tuck")
    tucks = [l for l in t.loops if l.kind == LoopKind.TUCK]
    assert len(tucks) == 3 * 4 and all(l.needle % 2 == 1 and l.through == () for l in tucks)
    for tk in tucks:  # the next row knits through the tuck and the loop it sat on
        [k] = [l for l in t.loops if tk.id in l.through]
        assert k.row == tk.row + 1 and k.needle == tk.needle and len(k.through) == 2
        other = [p for p in k.through if p != tk.id][0]
        assert t.loops[other].row == tk.row - 1
    assert t.held and all(len(ids) == 1 for _, ids in t.held)


@pytest.mark.parametrize("name", kt.named_tyings("knitout"))
def test_knitout_twin_is_the_same_fabric(name):
    a = kt.load_named(name + ".knit")
    b = kt.load_named(name + ".k")
    assert (a.format, b.format) == ("alphabet", "knitout")
    assert kt.fabric_diff(a, b) == ""


def test_twins_cover_transfers_racking_and_tucks():
    twins = set(kt.named_tyings("knitout"))
    assert {"jersey", "rib1x1", "full_cardigan", "cable", "lace_eyelet"} <= twins


def test_load_named_unknown_is_typed():
    with pytest.raises(kt.PatternError) as e:
        kt.load_named("no-such-tying")
    assert e.value.code == "unknown-tying" and "jersey" in str(e.value)


def test_named_text_is_the_shipped_file():
    text = kt.named_text("jersey20")
    assert kt.same_fabric(kt.parse(text), kt.load_named("jersey20"))
    assert kt.named_text("cable.k").startswith(";!knitout-2")
