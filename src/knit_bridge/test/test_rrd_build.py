"""Pure tests of the Rerun building code (no ROS graph, in-memory recordings)."""
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

import synth
from knit_bridge import rrd_build, rrd_sinks
from knit_spline import catmull_rom

rr.set_strict_mode(True)


def test_vectorized_polylines_equal_reference_spline_per_yarn():
    msg = synth.yarn_state(4, [20, 160, 37, 4], 0.3)
    tension = np.array([0.5, 0.3, 1.0, 2.0])
    msg.yarns.tension = tension.tolist()
    geo = rrd_build.YarnGeometry(msg.yarns, 'test')
    flat, offs = geo.polylines(5)
    pts = np.asarray(msg.yarns.points).reshape(-1, 3)
    po = np.asarray(msg.yarns.point_offsets)
    for i in range(4):
        ref = catmull_rom(tension[i]).sample(pts[po[i]:po[i + 1]], 5)
        np.testing.assert_allclose(flat[offs[i]:offs[i + 1]], ref, atol=1e-15)
    seg = geo.sample_segments(5)
    assert seg.shape == (17 + 157 + 34 + 1, 6, 3)
    # evaluate() at u=0 interpolates q_{j+1}
    np.testing.assert_allclose(geo.evaluate(geo.seg_start, geo.seg_yarn, np.zeros(len(geo.seg_start))),
                               pts[geo.seg_start + 1])


@pytest.mark.parametrize('mutate, match', [
    (lambda y: setattr(y, 'points', list(y.points)[:-1]), 'expected 3'),
    (lambda y: setattr(y, 'points', [np.nan] + list(y.points)[1:]), 'non-finite control point 0'),
    (lambda y: setattr(y, 'point_offsets', [0, 2, 60]), 'yarn 0 has 2 control points'),
    (lambda y: setattr(y, 'radius', [0.001]), 'one value per yarn'),
    (lambda y: setattr(y, 'tension', [0.5, 3.0]), 'tension'),
    (lambda y: setattr(y, 'point_offsets', [1, 20, 60]), 'start at 0'),
])
def test_bad_yarn_arrays_raise_input_error_naming_the_problem(mutate, match):
    msg = synth.yarn_state(2, [20, 40], 0.0)
    mutate(msg.yarns)
    with pytest.raises(rrd_build.InputError, match=match):
        rrd_build.YarnGeometry(msg.yarns, '/knit/yarn_state')


def test_strain_colors_diverge_from_grey():
    c = rrd_build.strain_colors(np.array([0.0, 0.05, -0.05, 1.0]), 0.05)
    assert c[0] == 0xDCDCDCFF and c[1] == c[3] == 0xD62728FF and c[2] == 0x1F77B4FF


def test_strip_array_has_exact_rerun_type():
    flat = np.arange(12, dtype=float).reshape(4, 3)
    arr = rrd_build.strip_array(flat, [0, 1, 4])
    assert arr.type == rr.components.LineStrip3DBatch._ARROW_DATATYPE
    rr.LineStrips3D(arr)  # strict mode: a nullability mismatch would raise


def _rows(data: bytes):
    """{entity: [record batches]} of the data store of an .rrd."""
    out = {}
    import tempfile
    with tempfile.NamedTemporaryFile(suffix='.rrd') as f:
        f.write(data)
        f.flush()
        for c in RrdReader(f.name).stream():
            out.setdefault(str(c.entity_path), []).append(c)
    return out


def _log_run(color_mode, n_frames=4, bad=False):
    rec = rrd_sinks.new_recording('rec_test')
    mem = rec.memory_recording()
    lg = rrd_build.SceneLogger(rec, color_mode=color_mode)
    lg.log('/knit/topology', synth.topology())
    lg.log('/knit/rest_state', synth.rest_state(3, [20, 40, 30]))
    for i in range(n_frames):
        lg.log('/knit/yarn_state', synth.yarn_state(3, [20, 40, 30], 0.1 * i))
        lg.log('/knit/sim_diagnostics', synth.diagnostics(0.1 * i, i))
    lg.log('/knit/status', synth.status(level=2, message='boom', code='x'))
    if bad:
        m = synth.yarn_state(3, [20, 40, 30], 9.0)
        m.yarns.points = [float('nan')] * len(m.yarns.points)
        with pytest.raises(rrd_build.InputError):
            lg.log('/knit/yarn_state', m)
    rec.flush()
    return lg, _rows(mem.drain_as_bytes())


def _count(chunks):
    return sum(c.num_rows for c in chunks if not c.is_static)


def test_scene_logger_entities_rows_and_timelines():
    lg, rows = _log_run('yarn', bad=True)
    assert lg.frame == 3 and lg.counts['/knit/yarn_state'] == 4
    assert _count(rows['/world/yarns']) == 4
    assert _count(rows['/world/contacts']) == 4
    assert _count(rows['/world/rest/bonding_points']) == 1
    assert _count(rows['/world/rest/yarns']) == 1
    for e in synth.EFFECTS + ['kinetic']:
        assert _count(rows[f'/stats/energy/{e}']) == 4
    assert _count(rows['/stats/residual/constraint']) == 4
    assert _count(rows['/status']) == 2           # the Status message and the bridge's own error
    assert _count(rows['/topology']) == 1
    assert any(c.is_static for c in rows['/world'])
    c = rows['/world/yarns'][0]
    assert {'frame', 'sim_time'} <= set(c.timeline_names)
    batch = c.to_record_batch()
    strips_col = [n for n in batch.schema.names if 'LineStrips3D:strips' in n][0]
    first = batch.column(strips_col)[0].values            # list of strips of row 0
    assert len(first) == 3                                # one strip per yarn
    assert len(first[1].values) == (40 - 3) * 6 + 1       # polyline samples of yarn 1
    status = rows['/status'][0].to_record_batch()
    text = [n for n in status.schema.names if n.endswith('TextLog:text')][0]
    texts = [t for b in rows['/status'] for t in b.to_record_batch().column(text).flatten().to_pylist()]
    assert any('boom' in t for t in texts) and any('non-finite control point' in t for t in texts)


def test_strain_mode_colours_per_segment():
    lg, rows = _log_run('strain', n_frames=3)
    batch = rows['/world/yarns'][0].to_record_batch()
    strips_col = [n for n in batch.schema.names if 'LineStrips3D:strips' in n][0]
    colors_col = [n for n in batch.schema.names if 'LineStrips3D:colors' in n][0]
    n_seg = (20 - 3) + (40 - 3) + (30 - 3)
    assert len(batch.column(strips_col)[0].values) == n_seg
    colors = np.array(batch.column(colors_col)[-1].values.to_pylist(), dtype=np.uint32)
    assert len(colors) == n_seg
    # frame 0 is the rest shape (grey), later frames have a larger wave -> stretched (reddish)
    first = np.array(batch.column(colors_col)[0].values.to_pylist(), dtype=np.uint32)
    assert np.all(first == 0xDCDCDCFF)
    assert np.all((colors >> 24) >= (colors >> 8 & 0xFF))


def test_blueprint_and_file_sink_write_verified_rrd(tmp_path):
    from bridge_testutil import rerun_cli
    path = tmp_path / 'x.rrd'
    rec = rrd_sinks.new_recording()
    sinks = rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(path))
    lg = rrd_build.SceneLogger(rec)
    lg.log('/knit/yarn_state', synth.yarn_state(2, 20, 0.0))
    sinks.close()
    res = rerun_cli('rrd', 'verify', path)
    assert res.returncode == 0, res.stderr


def test_viewer_mode_resolution():
    assert rrd_sinks.resolve_mode('auto', {'DISPLAY': ':0'}) == 'spawn'
    assert rrd_sinks.resolve_mode('auto', {}) == 'serve'
    with pytest.raises(ValueError):
        rrd_sinks.resolve_mode('web', {})
    cmd = rrd_sinks.viewer_command('serve', 9876, 9090)
    assert cmd[cmd.index('--bind') + 1] == '127.0.0.1' and '--serve-web' in cmd


def test_bindings_toggle_hides_bonding_points_and_contacts():
    rec = rrd_sinks.new_recording('rec_toggle')
    mem = rec.memory_recording()
    lg = rrd_build.SceneLogger(rec, show_bindings=False)
    lg.log('/knit/rest_state', synth.rest_state(3, 20))
    lg.log('/knit/yarn_state', synth.yarn_state(3, 20, 0.0))
    rec.flush()
    rows = _rows(mem.drain_as_bytes())
    assert '/world/yarns' in rows
    assert '/world/contacts' not in rows and '/world/rest/bonding_points' not in rows


def test_bad_binding_contact_is_rejected_with_index():
    m = synth.rest_state(3, 20)
    seg = list(m.bindings.contact_segment_b)
    seg[1] = 99
    m.bindings.contact_segment_b = seg
    rec = rrd_sinks.new_recording('rec_bad')
    rec.memory_recording()
    with pytest.raises(rrd_build.InputError, match='binding contact 1 names segment 99 of yarn'):
        rrd_build.SceneLogger(rec).log('/knit/rest_state', m)


def test_rrd_splits_by_size_into_parts_of_one_recording(tmp_path):
    from bridge_testutil import rerun_cli
    path = tmp_path / 'x.rrd'
    rec = rrd_sinks.new_recording('split_test')
    sinks = rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(path), max_size=1)
    lg = rrd_build.SceneLogger(rec)
    lg.log('/knit/rest_state', synth.rest_state(2, 20))
    lg.log('/knit/yarn_state', synth.yarn_state(2, 20, 0.0))
    rec.flush()
    assert sinks.maybe_split() == tmp_path / 'x_1.rrd'
    lg.new_part()
    lg.log('/knit/yarn_state', synth.yarn_state(2, 20, 0.1))
    sinks.close()
    assert sinks.parts == [path, tmp_path / 'x_1.rrd']
    for part in sinks.parts:
        assert rerun_cli('rrd', 'verify', part).returncode == 0
    first = {str(c.entity_path) for c in RrdReader(str(path)).stream()}
    second = {str(c.entity_path) for c in RrdReader(str(tmp_path / 'x_1.rrd')).stream()}
    assert {'/world/rest/yarns', '/world/yarns'} <= first
    assert '/world/yarns' in second and '/world' in second and '/world/rest/yarns' not in second
    assert [[e.recording_id for e in RrdReader(str(p)).recordings()] for p in sinks.parts] == [['split_test']] * 2


def test_rrd_split_limits_are_checked(tmp_path):
    rec = rrd_sinks.new_recording()
    with pytest.raises(ValueError, match='max_size'):
        rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(tmp_path / 'x.rrd'), max_size=-1)
    sinks = rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(tmp_path / 'y.rrd'))
    assert sinks.maybe_split() is None  # 0 = one file
    sinks.close()
