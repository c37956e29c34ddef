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
