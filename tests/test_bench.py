"""`knit bench <sub> --quick` once each, into a temporary directory: the command runs, and writes its PNG plots
and its markdown table stamped with the machine and the command (so no benchmark rots between full runs).
Speed figures are the benches' business; nothing here asserts a time. `hosts` needs network namespaces (root, as
in CI): where it cannot make them, it must refuse with the reason instead."""
import subprocess
import sys

import pytest

from knit_ros import netlab

SUBCOMMANDS = {"accuracy": ["accuracy_analytic.png", "accuracy_spatial.png", "accuracy_jersey.png"],
               "perf": ["perf_scaling.png"], "fabric": ["fabric_tensile.png"], "effects": ["effects_share.png"],
               "latency": ["latency_edits.png"], "realtime": [], "linalg": [], "rest": [], "knitout": [],
               "machine": [], "bridge": [], "limits": [], "hosts": []}


@pytest.mark.parametrize("sub", sorted(SUBCOMMANDS))
def test_bench_quick_writes_plots_and_table(sub, tmp_path, child_env, ros):
    out = tmp_path / "bench"
    proc = subprocess.run([sys.executable, "-m", "knit_cli", "bench", sub, "--quick", "--out", str(out)],
                          env=child_env(MPLBACKEND="Agg"), capture_output=True, text=True, timeout=300)
    why_not = netlab.unavailable() if sub == "hosts" else None
    if why_not:
        assert proc.returncode == 2 and why_not in proc.stderr and not out.exists(), proc.stderr[-2000:]
        return
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert f"[{sub}" in proc.stdout                       # progress on the terminal
    for png in SUBCOMMANDS[sub]:
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000, png
    md = (out / f"{sub}.md").read_text()
    assert f"Command: `knit bench {sub} --quick --out {out}`" in md
    assert "cores, load average" in md and "| ---" not in md.split("\n")[0]
    assert md.count("|---|") >= 1                          # at least one table


def test_frame_errors_at_the_end_and_largest_over_the_frames():
    import numpy as np
    from knit_bench.accuracy import frame_errors
    rest = np.zeros((4, 3))
    ref = np.zeros((3, 4, 3))
    ref[:, :, 1] = [[1.0], [2.0], [2.0]]                   # RMS displacement 2 at the last frame
    run = ref.copy()
    run[0, :, 1] += 0.5                                     # off by 0.5 at the first frame, by 0.1 at the last
    run[2, :, 1] += 0.1
    at_end, largest = frame_errors(run, ref, rest)
    assert at_end == pytest.approx(0.05) and largest == pytest.approx(0.25)
    assert all(np.isnan(frame_errors(None, ref, rest)))   # a run that did not finish measures nothing


def test_a_jersey_reference_that_fails_is_reported_not_a_crash(tmp_path, monkeypatch):
    import argparse
    from knit_bench import accuracy
    runs = []
    monkeypatch.setattr(accuracy, "jersey_run", lambda *a, **k: runs.append(k) or
                        (None, None, float("nan"), 0, 0, 0.0, "TypeError: x"))
    args = argparse.Namespace(quick=True, out=str(tmp_path), budget=None, sizes="3", skip_analytic=True,
                              skip_jersey=False)
    assert accuracy.run(args, ["accuracy", "--quick"]) == 0
    assert "3x3 jersey: the reference run failed" in (tmp_path / "accuracy.md").read_text()
    assert len(runs) == 1                                   # no check at dt/2, no sweep, against nothing


def test_skip_analytic_keeps_the_analytic_part_of_an_earlier_report(tmp_path):
    from knit_bench.accuracy import KEPT, _kept_analytic
    md = tmp_path / "accuracy.md"
    md.write_text("# knit bench accuracy\n\nCommand: `knit bench accuracy`  \nMachine: M, load 1  \nWall time 9 s\n\n"
                  "![analytic](accuracy_analytic.png)\n\n*A.*\n\n![spatial](accuracy_spatial.png)\n\n*S.*\n\n"
                  "![jersey](accuracy_jersey.png)\n\n*J.*\n\n## Analytic cases\n\n| a |\n|---|\n\n"
                  "## Spatial choices (analytic cases, x)\n\n| b |\n|---|\n\n## 10x10 jersey\n\n| old |\n")
    kept = _kept_analytic(md)
    assert kept.startswith(KEPT) and "Command: `knit bench accuracy`" in kept and "Machine: M" in kept
    assert "![analytic](accuracy_analytic.png)\n\n*A.*" in kept and "![spatial]" in kept
    assert "## Spatial choices" in kept
    assert "jersey" not in kept                             # the jersey part is measured again
    md.write_text("# knit bench accuracy\n\nCommand: `knit bench accuracy --skip-analytic`\n\n" + kept
                  + "\n## 10x10 jersey\n\n| new |\n")
    assert _kept_analytic(md).strip() == kept.strip()      # kept once, with the stamp of the run that made it
    assert _kept_analytic(tmp_path / "none.md") == ""


def test_realtime_compares_integrators_and_refuses_an_unknown_one(tmp_path, child_env, ros):
    out = tmp_path / "bench"
    cmd = [sys.executable, "-m", "knit_cli", "bench", "realtime", "--quick", "--out", str(out), "--integrators"]
    proc = subprocess.run(cmd + ["bdf2,implicit_euler"], env=child_env(MPLBACKEND="Agg"), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    md = (out / "realtime.md").read_text()
    assert "## this tree, bdf2:" in md and "## this tree, implicit_euler:" in md
    assert "\nimplicit_euler, dt 0.05 s" in md
    proc = subprocess.run(cmd + ["rk4"], env=child_env(MPLBACKEND="Agg"), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "rk4" in proc.stderr
    proc = subprocess.run(cmd + ["implicit_euler", "--dt", "0.025"], env=child_env(MPLBACKEND="Agg"),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    md = (out / "realtime.md").read_text()
    assert "\nimplicit_euler, dt 0.025 s" in md and "| steps / rejected | 20 / 0 |" in md   # 0.5 s at dt 0.025
    proc = subprocess.run(cmd + ["bdf2", "--dt", "0"], env=child_env(MPLBACKEND="Agg"), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2 and "--dt" in proc.stderr


def test_fabric_bending_replaces_the_scenes_yarn_stiffness():
    """`knit bench fabric --bending EI`: the fit parameter reaches the model (a loop-bending fabric carries about
    EI-proportional force at small strain: measured 3.9x for 4x EI on the 8x8)."""
    from knit_bench.fabric import at, tensile
    runs = [tensile("course", True, 0.3, 0.03, 4, 0.05, 60.0, lambda msg: None, bending=ei) for ei in (5e-8, 2e-7)]
    assert all(not r["note"] for r in runs), [r["note"] for r in runs]
    assert [r["EI"] for r in runs] == [5e-8, 2e-7]
    soft, stiff = (at(r, 0.03) for r in runs)
    assert soft > 0 and stiff > 2.5 * soft


def test_force_extension_says_where_the_energy_is_and_how_far_the_yarn_is_stretched(tmp_path, child_env, ros):
    """bench/force_extension.py: fixed bindings stretch the yarn itself (a welded lattice), sliding ones far less,
    and --speed sets the clamp's speed (the pull reaches 1 mm in 0.2 s at 5 mm/s, 1 s at 1 mm/s)."""
    import re
    from pathlib import Path
    script = Path(__file__).resolve().parents[1] / "bench" / "force_extension.py"
    runs = {}
    for name, extra in (("fixed", []), ("sliding", ["--bindings", '{"sliding": true, "friction": 0.3}']),
                        ("slow", ["--speed", "1e-3"])):
        csv = tmp_path / f"{name}.csv"
        proc = subprocess.run([sys.executable, str(script), "--to", "1", "--csv", str(csv)] + extra,
                              env=child_env(), capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        assert re.search(r"elastic energy at the end: stretching [\d.e+-]+ J \(\d+ %\), bending", proc.stdout)
        runs[name] = (float(re.search(r"yarn control polygons: ([+-][\d.]+) %", proc.stdout).group(1)),
                      csv.read_text().strip().splitlines())
    assert runs["fixed"][0] > 2 * runs["sliding"][0] > 0
    assert float(runs["fixed"][1][-1].split(",")[0]) == pytest.approx(0.2)
    assert float(runs["slow"][1][-1].split(",")[0]) == pytest.approx(1.0)
