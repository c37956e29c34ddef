"""knit relax: the relaxed shape against the as-knitted one, and exit statuses a script can use."""
from knit_cli import main

SCENE = """
pattern: {tying: jersey}
geometry: {needle_pitch: 2.54e-3, yarn_radius: 2.5e-4, course_spacing: 2.0e-3}
material: {EA: 20.0, EI: 5.0e-8}
effects: [gravity, stretching, bending, bindings, orientation_springs, {pins: {select: top_row}}]
integrator: {name: bdf2, dt: 0.05}
"""


def test_relax_prints_the_shape_before_and_after(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SCENE)
    # a cap, not a speed goal: this tight fabric relaxes in ~5 s wall (8 proximal steps, 2 rejected; 17 s while
    # relaxation took the projected stretching and spring Hessians)
    assert main.main(["relax", str(tmp_path / "s.yaml"), "--set", "0.7", "--force-tol", "1e-6", "--budget", "120"]) == 0
    out = capsys.readouterr()
    assert "courses / cm" in out.out and "wales / cm" in out.out and "(converged)" in out.out
    assert "5.000" in out.out                           # as knitted: 2.0 mm course spacing
    assert "step 1: residual" in out.err                # progress on stderr


def test_an_unfinished_relaxation_exits_1_and_a_bad_scene_2(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SCENE)
    assert main.main(["relax", str(tmp_path / "s.yaml"), "--set", "0.5", "--max-steps", "1"]) == 1
    assert "NOT converged" in capsys.readouterr().out
    assert main.main(["relax", str(tmp_path / "s.yaml"), "--set", "1.5"]) == 2
    assert "set" in capsys.readouterr().err
    assert main.main(["relax", str(tmp_path / "nope.yaml")]) == 2
