"""Relaxation to equilibrium (knit_sim.relax) and the bending `set` that makes a rest state stressed."""
import dataclasses

import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt
from knit_sim.errors import KnitSimError, ModelError
from knit_sim.relax import fabric_model, fabric_shape, relax
from knit_sim.rest_input import RestInput, build_model
from knit_sim.runner import SimRunner
from knit_sim.scene import SceneError, parse_scene

SWATCH = """
pattern: {tying: jersey}
geometry: {needle_pitch: 2.54e-3, yarn_radius: 2.5e-4, course_spacing: 2.0e-3}
material: {EA: 20.0, EI: 5.0e-8}
effects:
  - gravity: {g: [0.0, -9.81, 0.0]}
  - stretching
  - bending: {set: SET}
  - damping: {relaxation_time: 1.0e-3}
  - air_drag: {rate: 5.0}
  - bindings
  - orientation_springs
  - pins: {select: top_row}
integrator: {name: bdf2, dt: 0.05}
run: {duration: 1.0, output_rate: 20, real_time_factor: 0}
"""
PATTERN = "gggg\ngggg\ngggg\ngggg\n"


def swatch(set_=0.7, extra=""):
    scene = parse_scene(SWATCH.replace("SET", str(set_)) + extra)
    fields = kg.to_fields(kg.build_rest_state(kt.parse(PATTERN), kg.GeometryParams(**scene.geometry)))
    rest = RestInput.from_fields(fields)
    model, _ = build_model(rest, scene)
    return scene, fields, rest, model


def test_a_set_yarn_is_at_equilibrium_and_a_straight_wanting_one_is_not():
    _, _, _, set1 = swatch(1.0)
    s, rep = relax(set1, force_tol=1e-6)
    assert rep.converged and rep.steps == 0 and rep.initial_residual < 1e-6   # the rest state is in equilibrium
    _, _, _, m = swatch(0.7)
    _, rep = relax(m, force_tol=1e-6, max_steps=0)
    assert not rep.converged and rep.initial_residual > 1e-3 and "0 steps" in rep.reason


def test_relax_reaches_the_force_tolerance_with_the_constraints_held():
    _, _, rest, m = swatch(0.7)
    s, rep = relax(m, force_tol=1e-7)
    assert rep.converged and rep.residual <= 1e-7 < 1e-4 * rep.initial_residual
    assert np.isfinite(s.q).all() and not s.v.any()
    assert m.constraint_residual(s.q, 0.0) < 1e-9                    # bindings and pins hold
    assert rep.moved > 1e-5                                           # the loops changed shape
    pins = next(c for c in m.constraints if c.name == "pins")
    held = np.unique(pins.G.indices)
    np.testing.assert_allclose(s.q[held], rest.points[held], atol=1e-12)


def test_relax_leaves_the_surroundings_out():
    _, _, _, m = swatch(0.7)
    fm = fabric_model(m)
    assert {e.name for e in m.effects} - {e.name for e in fm.effects} == {"gravity", "air_drag"}
    assert fm.integrator == "implicit_euler" and m.integrator == "bdf2"           # the scene's model is untouched
    assert fm.mass is m.mass and fm.constraints == m.constraints


def test_an_unfinished_relaxation_says_so_and_keeps_a_finite_state():
    _, _, _, m = swatch(0.3)
    s, rep = relax(m, force_tol=1e-12, max_steps=2)
    assert not rep.converged and rep.steps == 2 and "not converged in 2 steps" in rep.reason
    assert rep.residual < rep.initial_residual and np.isfinite(s.q).all()


def test_fabric_shape_reads_the_design_gauge_from_the_rest_state():
    _, _, rest, m = swatch(1.0)
    shape = fabric_shape(rest, rest.points)
    assert shape["courses_per_cm"] == pytest.approx(5.0, rel=1e-6)          # 2.0 mm course spacing
    assert shape["wales_per_cm"] == pytest.approx(1 / 0.254, rel=1e-3)      # 2.54 mm needle pitch
    assert shape["rows"] == 4 and shape["stitches"] == 16
    assert 0 < shape["loop_width"] < 3 * 2.54e-3 and 0 < shape["loop_height"] < 3 * 2.0e-3
    stretched = rest.points * np.array([1.0, 1.1, 1.0])                       # wales run along +y
    assert fabric_shape(rest, stretched)["courses_per_cm"] == pytest.approx(5.0 / 1.1, rel=1e-6)


@pytest.mark.parametrize("bad", [{"force_tol": 0.0}, {"dt": float("nan")}, {"max_steps": -1}])
def test_bad_relax_options_are_model_errors(bad):
    _, _, _, m = swatch(0.7)
    with pytest.raises(ModelError):
        relax(m, **bad)


def test_bending_set_outside_zero_one_is_refused():
    for bad in (-0.1, 1.5):
        with pytest.raises((KnitSimError, SceneError), match="set"):
            swatch(bad)


def test_a_scene_that_asks_for_it_starts_relaxed_and_stays_there():
    """With gravity off the relaxed fabric has nothing to do: it stays put, with no rejected step, where the same
    stressed fabric started from its rest state springs towards its relaxed shape (and its steps get rejected on
    the way: the release is violent)."""
    runs = {}
    for relax_on in (False, True):
        scene, fields, rest, _ = swatch(0.7, "relax: {force_tol: 1.0e-8}\n" if relax_on else "")
        scene = dataclasses.replace(scene, effects=tuple(e for e in scene.effects if e.name != "gravity"))
        r = SimRunner(scene)
        r.load_rest(fields)
        start = r.sim.state.q.copy()
        r.advance(0.5)
        runs[relax_on] = (start, r)
    start, r = runs[True]
    assert r.sim.rejections == 0
    assert r.relax_report.converged and r.relax_report.shape["relaxed"]["rows"] == 4
    assert np.abs(start - rest.points).max() > 1e-5                                 # it did start relaxed
    moved_relaxed = np.abs(r.sim.state.q - start).max()
    moved_stressed = np.abs(runs[False][1].sim.state.q - runs[False][0]).max()
    assert moved_stressed > 1e-5 and moved_relaxed < 1e-3 * moved_stressed
    assert runs[False][1].relax_report is None


@pytest.mark.parametrize("text, key", [
    ("relax: {tol: 1}\n", "relax.tol"),
    ("relax: {budget: 0}\n", "relax.budget"),
    ("relax: {max_steps: .nan}\n", "relax.max_steps"),
    ("relax: 3\n", "relax"),
])
def test_relax_scene_errors_name_the_key(text, key):
    with pytest.raises(SceneError) as err:
        parse_scene(text, source="s.yaml")
    assert key in str(err.value)


def test_relax_true_takes_the_defaults_and_absent_is_off():
    assert parse_scene("relax: true\n").relax == {"force_tol": 1e-6, "max_steps": 200, "budget": 10.0}
    assert parse_scene("relax: {force_tol: 1.0e-5}\n").relax["force_tol"] == 1e-5
    assert parse_scene("name: x\n").relax == {} and parse_scene("relax: false\n").relax == {}


def test_the_sim_verdict_says_how_the_relaxation_went(tmp_path):
    from knit_sim.live import LiveSim
    scene = tmp_path / "s.yaml"
    _, fields, _, _ = swatch(0.7)
    texts = []
    for extra in ("relax: {force_tol: 1.0e-7}\n", "relax: {max_steps: 1, force_tol: 1.0e-12}\n"):
        scene.write_text(SWATCH.replace("SET", "0.7") + extra)
        live = LiveSim(real_time_factor=0.0)
        assert live.set_scene(str(scene)) is None
        verdict = live.load_rest(fields)
        assert verdict.level == "ok" and "relaxed in" in verdict.text and "courses/cm" in verdict.text
        texts.append(verdict.text)
    assert "not below" not in texts[0] and "not below 1e-12 N: not converged in 1 steps" in texts[1], texts
    again = live.load_rest(fields)                    # the same rest state again: the fabric keeps its own state
    assert again.level == "ok" and "relaxed" not in again.text and "kept their state" in again.text


def test_a_tight_stressed_fabric_relaxes_with_the_exact_hessians():
    """With the projected stretching and spring Hessians Newton stalled here at ~8 um increments (19 steps, 6 of
    them rejected); relax takes every exact Hessian there is (the scene's model keeps its own)."""
    scene = parse_scene(SWATCH.replace("SET", "0.7").replace("  - damping: {relaxation_time: 1.0e-3}\n", "")
                        .replace("  - air_drag: {rate: 5.0}\n", ""))
    fields = kg.to_fields(kg.build_rest_state(kt.load_named("jersey"), kg.GeometryParams(**scene.geometry)))
    model, _ = build_model(RestInput.from_fields(fields), scene)
    state, rep = relax(model, force_tol=1e-6, budget=120)
    assert rep.converged and rep.rejections <= 3, rep
    assert not next(e for e in model.effects if e.name == "orientation_springs").exact
    assert fabric_model(model).exact_hessian
