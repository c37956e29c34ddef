from pathlib import Path
import re

import numpy as np
import pytest

import knit_topology as kt
from knit_geometry import GeometryError, GeometryParams, build_rest_state, to_fields
from knit_spline import catmull_rom, polyline_length

import tyings

MSG_DIR = Path(__file__).resolve().parents[2] / "knit_interfaces" / "msg"


@pytest.fixture(scope="module")
def jersey20():
    return kt.load_named("jersey20")


def test_jersey20_per_row_is_20_yarns_of_163_points(jersey20):
    r = build_rest_state(jersey20, GeometryParams(yarn_mode="per_row"))
    assert r.n_yarns == 20
    assert [len(y) for y in r.yarns] == [163] * 20
    assert list(r.point_offsets) == list(range(0, 20 * 163 + 1, 163))
    assert list(r.yarn_row) == list(range(20))
    assert len(r.stitch_loop) == 400
    # stitch j of a row occupies segments [8j, 8j+8) of its row's yarn
    for row in jersey20.rows:
        for j, loop in enumerate(row.loops):
            assert r.stitch_yarn[loop] == row.index
            assert (r.stitch_segment_begin[loop], r.stitch_segment_end[loop]) == (8 * j, 8 * j + 8)


def test_jersey20_continuous_is_one_yarn_with_selvedge_turns(jersey20):
    r = build_rest_state(jersey20, GeometryParams(yarn_mode="continuous"))
    assert r.n_yarns == 1
    # 2 end points + (8N+1) per row + 2 per selvedge turn
    assert len(r.yarns[0]) == 2 + 20 * (8 * 20 + 1) + 2 * 19
    assert list(r.yarn_row) == [-1]
    assert list(r.yarn_carrier) == [jersey20.rows[0].yarn]
    # stitches follow the knitting order along the yarn without overlapping
    order = [l for row in jersey20.rows for l in row.loops]
    begins = r.stitch_segment_begin[order].astype(int)
    assert np.all(np.diff(begins) >= 8)
    assert np.all(r.stitch_segment_end.astype(int) <= len(r.yarns[0]) - 3)


@pytest.mark.parametrize("name", tyings.names())
def test_per_row_counts_are_8n_plus_3(name):
    t = tyings.load(name)
    r = build_rest_state(t, GeometryParams(yarn_mode="per_row"))
    rows = [row for row in t.rows if row.loops]
    assert r.n_yarns == len(rows)
    assert [len(y) for y in r.yarns] == [8 * len(row.loops) + 3 for row in rows]
    assert len(r.stitch_loop) == len(t.loops)           # one stitch per loop
    assert r.bonding_points.shape == (len(t.loops), 4, 3)


def test_stitch_length_matches_the_parameter(jersey20):
    L = 10.5e-3
    p = GeometryParams.from_stitch_length(L, yarn_mode="per_row")
    r = build_rest_state(jersey20, p)
    basis = catmull_rom(p.tension)
    lengths = np.array([polyline_length(basis, r.yarns[r.stitch_yarn[k]], int(r.stitch_segment_begin[k]),
                                        int(r.stitch_segment_end[k])) for k in range(len(r.stitch_loop))])
    # interior stitches (not first/last row or column) are exactly the plain stitch
    interior = [l.id for l in jersey20.loops if 0 < l.row < 19 and 0 < l.needle < 19]
    np.testing.assert_allclose(lengths[interior], L, rtol=1e-6)
    assert abs(lengths.mean() - L) / L < 0.03


def test_geometry_follows_pitch_and_course_spacing(jersey20):
    p = GeometryParams(needle_pitch=3.0e-3, course_spacing=2.2e-3, yarn_mode="per_row")
    r = build_rest_state(jersey20, p)
    bp = r.bonding_points
    for l in jersey20.loops:
        bl, tl, tr, br = bp[l.id]
        assert bl[1] == pytest.approx(l.row * p.course_spacing)      # feet on the row line
        assert tl[1] == pytest.approx((l.row + 1) * p.course_spacing)  # tops where the next row's feet are
        assert bl[0] < tl[0] < tr[0] < br[0]
        assert 0.5 * (bl[0] + br[0]) == pytest.approx(l.needle * p.needle_pitch, abs=1e-12)
    assert np.all(r.bonding_bed == 0)


def test_reverse_stitches_show_head_and_feet_face_stitches_legs():
    rib = build_rest_state(kt.load_named("rib2x2"), GeometryParams(yarn_mode="per_row"))
    t = kt.load_named("rib2x2")
    q = rib.points
    for l in t.loops[:8]:
        g1 = rib.point_offsets[rib.stitch_yarn[l.id]] + rib.stitch_segment_begin[l.id] + 1
        z = q[g1: g1 + 9, 2]           # knots 1..9
        legs, head, feet = z[[2, 6]].mean(), z[4], z[[0, 8]].mean()
        if l.bed == kt.Bed.FRONT:       # legs nearest the viewer (+z), head and feet behind
            assert legs > head and legs > feet
        else:                           # reverse stitch: head and feet nearest the viewer
            assert head > legs and feet > legs
        assert list(rib.bonding_bed[l.id]) == [int(l.bed)] * 4


def test_transferred_loop_leans_to_its_new_needle():
    t = kt.load_named("cable")
    r = build_rest_state(t, GeometryParams(relax_iterations=0))   # the layout itself
    moved = [l for l in t.loops if l.final_needle != l.needle]
    assert moved
    p = r.params
    for l in moved:
        bl, tl, tr, br = r.bonding_points[l.id]
        assert 0.5 * (bl[0] + br[0]) == pytest.approx(l.needle * p.needle_pitch, abs=1e-12)
        g1 = r.point_offsets[r.stitch_yarn[l.id]] + r.stitch_segment_begin[l.id] + 1
        head = r.points[g1 + 4]
        assert head[0] == pytest.approx(l.final_needle * p.needle_pitch, abs=1e-12)


def _msg_fields(name):
    out = []
    for line in (MSG_DIR / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[-1]:
            continue
        out.append(line.split()[1])
    return out


def test_to_fields_matches_the_messages():
    r = build_rest_state(kt.load_named("rib1x1"))
    f = to_fields(r)
    stamped = {"header", "generation", "topology_generation"}
    assert set(f) == set(_msg_fields("RestState.msg")) - stamped
    assert set(f["yarns"]) == set(_msg_fields("YarnArray.msg"))
    assert set(f["bindings"]) == set(_msg_fields("Bindings.msg"))
    n = len(r.points)
    assert len(f["yarns"]["points"]) == 3 * n and f["yarns"]["point_offsets"][-1] == n
    assert len(f["bonding_points"]) == 12 * len(r.stitch_loop)
    assert len(f["bonding_bed"]) == 4 * len(r.stitch_loop)
    assert f["yarn_mode"] == "continuous"
    assert all(isinstance(x, float) for x in f["yarns"]["points"][:10])


def test_bad_topology_raises_typed_errors():
    t = kt.load_named("jersey")
    with pytest.raises(GeometryError, match="topology"):
        build_rest_state(object())
    with pytest.raises(GeometryError, match="params"):
        build_rest_state(t, params={"yarn_radius": 1})
    loops = list(t.loops)
    bad = loops[9].__class__(**{**loops[9].__dict__, "through": (999,)})
    loops[9] = bad
    with pytest.raises(GeometryError, match="loop 9"):
        build_rest_state(t.__class__(loops=tuple(loops), rows=t.rows))
    with pytest.raises(GeometryError, match="no loops"):
        build_rest_state(t.__class__(loops=(), rows=()))
