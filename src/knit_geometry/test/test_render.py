import shutil

import numpy as np
import pytest

import knit_topology as kt
from knit_geometry import build_rest_state
from knit_geometry.render import render_png, strips, write_rrd


def test_strips_cover_every_stitch_and_turn():
    t = kt.load_named("rib2x2")
    r = build_rest_state(t)
    s, c, rad = strips(r)
    n_turns = len([row for row in t.rows if row.loops]) - 1
    assert len(s) == len(t.loops) + n_turns
    assert c.shape == (len(s), 3) and np.all(rad == r.params.yarn_radius)
    # front and back stitches get different colours
    assert len({tuple(x) for x in c}) >= 4


def test_write_rrd(tmp_path):
    r = build_rest_state(kt.load_named("jersey"))
    p = write_rrd(r, tmp_path / "jersey.rrd")
    assert p.exists() and p.stat().st_size > 10_000


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (environment)")
def test_render_png(tmp_path):
    r = build_rest_state(kt.load_named("jersey"))
    p = render_png(r, tmp_path / "jersey.png")
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and 5_000 < len(data) < 300_000
