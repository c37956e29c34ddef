"""`knit check PROGRAM`: what the twin will do with a program (issue 15), through the real `knit` dispatcher."""
import json

from knit_cli.main import main
from knit_topology.generate import jersey_program


def test_check_reports_a_knitout_program(tmp_path, capsys):
    p = tmp_path / "swatch.k"
    p.write_text(jersey_program(20, 16))
    assert main(["check", str(p)]) == 0
    out = capsys.readouterr().out
    assert "knitout on machine profile 'swg_vbed'" in out
    assert "rows 18; loops 340 (320 knit, 20 tuck" in out
    assert "transfers 20 moving 20 loops (30 transfer operations)" in out
    assert f"{p}:" in out and "warning: transfer from empty needle" in out and "10 times" in out
    assert "settings carried as metadata: x-stitch-number 61; stitch 5 5" in out
    points = 2 + 16 * (8 * 20 + 1) + 2 * (8 * 10 + 1) + 2 * 17     # one yarn: 18 rows, 2 turn points each
    assert f"{points:,} control points" in out and "clearance relaxation" in out
    assert f"{3 * points:,} DoFs" in out and "an estimate" in out and "ms per step" in out
    assert "first step" in out   # the factorization's cost is estimated apart from the steady step's


def test_check_json_alphabet_and_errors(tmp_path, capsys):
    good = tmp_path / "rib.knit"
    good.write_text("@machine kniterate\n{(ge)*10}*10\n")
    bad = tmp_path / "bad.k"
    bad.write_text(";!knitout-2\n;;Carriers: 1\nin 1\nknit + f0 1\nrack 99\n")
    assert main(["check", "--json", str(good), str(bad)]) == 1
    a, b = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert a["ok"] and a["machine"] == "kniterate" and a["loops"] == 200 and a["rows"] == 10
    assert a["rest_state"]["control_points"] == 10 * (8 * 20 + 1) + 2 + 2 * 9 and a["rest_state"]["within_limits"]
    assert not b["ok"] and b["error"].startswith(f"{bad}:5:6: racking 99") and b["error_code"] == "rack-limit"


def test_check_names_the_budget_and_its_option(tmp_path, capsys):
    p = tmp_path / "big.knit"
    p.write_text("{g*200}*2500\n")
    assert main(["check", str(p)]) == 1
    out = capsys.readouterr().out
    assert "500,000 loops, over the limit max_loops=200,000" in out and "--max-loops" in out
    assert main(["check", "--max-loops", "600000", "--max-control-points", "1000", str(tmp_path / "none.knit")]) == 1
    assert "cannot read pattern file" in capsys.readouterr().out
    q = tmp_path / "wide.knit"
    q.write_text("{g*100}*40\n")
    assert main(["check", "--max-control-points", "1000", str(q)]) == 0
    out = capsys.readouterr().out
    assert "over budget" in out and "max_control_points=1,000" in out
