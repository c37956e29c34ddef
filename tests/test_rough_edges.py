"""Issue 13's rough edges, each as a user meets it."""
import subprocess
import sys

import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt


def _run(*argv, cwd=None):
    return subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_demo_lists_no_bag_and_suggests_no_replay_when_the_recorder_died(tmp_path):
    from knit_cli.demo import report
    rrd, bag = tmp_path / "d.rrd", tmp_path / "d"
    rrd.write_bytes(b"rrd")
    bag.mkdir()
    (bag / "d_0.mcap").write_bytes(b"\x89MCAP0\r\n")  # what a killed recorder leaves: no metadata.yaml
    text, ok = report(str(rrd), str(bag))
    assert not ok
    assert "knit replay" not in text and "bag2rrd" not in text
    assert "NOT finalized" in text and "knit bag-recover" in text
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    text, ok = report(str(rrd), str(bag))
    assert ok and "knit replay" in text


def test_demo_names_every_part_of_a_split_rrd(tmp_path):
    from knit_cli.demo import report
    rrd, bag = tmp_path / "d.rrd", tmp_path / "d"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    for name in ("d.rrd", "d_1.rrd", "d_2.rrd", "d_4.rrd"):  # d_4 is no part: d_3 is missing
        (tmp_path / name).write_bytes(b"rrd")
    text, ok = report(str(rrd), str(bag))
    assert ok and "+ 2 more part(s)" in text
    viewer_line = next(line for line in text.splitlines() if line.strip().startswith("rerun "))
    assert [w.rsplit("/", 1)[-1] for w in viewer_line.split("#")[0].split()[1:]] == ["d.rrd", "d_1.rrd", "d_2.rrd"]


def test_knit_render_help_prints_help_and_creates_nothing(tmp_path):
    out = _run("-m", "knit_cli", "render", "--help", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "usage: knit render" in out.stdout and "OUT_DIR" in out.stdout
    assert "Traceback" not in out.stderr and not (tmp_path / "--help").exists()
    bad = _run("-m", "knit_cli", "render", str(tmp_path / "o"), "no_such_tying", cwd=tmp_path)
    assert bad.returncode == 1 and "no_such_tying" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "o").exists()


def test_knit_topology_help_prints_usage():
    out = _run("-m", "knit_topology", "--help")
    assert out.returncode == 0 and "usage: python -m knit_topology" in out.stdout and "--named" in out.stdout
    assert "cannot read" not in out.stderr


def test_bag_recover_help_names_a_command_that_exists():
    from knit_cli.main import commands
    out = _run("-m", "knit_bridge.bag_recover", "--help")
    assert out.returncode == 0 and "knit bag-recover" in out.stdout
    assert "bag-recover" in commands()
    via_knit = _run("-m", "knit_cli", "bag-recover", "--help")
    assert via_knit.returncode == 0 and "usage: knit bag-recover" in via_knit.stdout


@pytest.mark.parametrize("spoil, words", [
    (lambda b: b["point_index"].__setitem__(0, 10 ** 6), "point_index[0] = 1000000"),
    (lambda b: b.__setitem__("row_offsets", b["row_offsets"][:-1]), "row_offsets"),
    (lambda b: b.__setitem__("weight", b["weight"][:-1]), "weight"),
    (lambda b: b["spring_weight"].__setitem__(2, np.nan), "spring_weight[2] is not finite"),
])
def test_a_bad_bindings_array_is_a_bad_rest_state_not_a_bad_scene(spoil, words):
    from knit_sim.errors import ModelError
    from knit_sim.runner import SimRunner
    from knit_sim.scene import SceneError, load_scene

    fields = kg.to_fields(kg.build_rest_state(kt.parse("gggg\ngggg\ngggg\n"), kg.GeometryParams()))
    fields["bindings"] = {k: np.array(v, copy=True) for k, v in fields["bindings"].items()}
    spoil(fields["bindings"])
    with pytest.raises(ModelError) as e:
        SimRunner(load_scene(None)).load_rest(fields)
    assert not isinstance(e.value, SceneError) and getattr(e.value, "code", "bad_rest_state") == "bad_rest_state"
    assert str(e.value).startswith("rest state: bindings.") and words in str(e.value)
