from knit_topology.__main__ import main


def test_cli_summary_and_error(tmp_path, capsys):
    good = tmp_path / "a.knit"
    good.write_text("{(ge)*3}*4\n")
    bad = tmp_path / "b.knit"
    bad.write_text("gg\ngxg\n")
    assert main([str(good)]) == 0
    out = capsys.readouterr().out
    assert "4 rows, 24 loops (12 back, 12 front" in out and "18 pull-throughs" in out
    assert main([str(good), str(bad)]) == 1
    assert f"{bad}:2:2: unknown symbol 'x'" in capsys.readouterr().err
    assert main(["--named", "cable"]) == 0
    assert "8 transfers" in capsys.readouterr().out
