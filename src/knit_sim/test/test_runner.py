"""Scene runner: scene validation, only the named effects are built and called, state carry-over on edits."""
import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt
from knit_sim import effects as fx
from knit_sim.live import LiveSim
from knit_sim.rest_input import RestInput, build_model
from knit_sim.runner import SimRunner
from knit_sim.scene import SceneError, builtin_scenes, load_scene, node_parameters, parse_scene

TINY = """
pattern: {tying: jersey}
material: {EA: 20.0, EI: 5.0e-8}
effects:
  - gravity: {g: [0.0, -9.81, 0.0]}
  - stretching
  - bindings
  - pins: {select: top_row}
integrator: {name: implicit_euler, dt: 0.01}
run: {duration: 0.05, output_rate: 20, real_time_factor: 0}
"""


def fields(text, **geometry):
    return kg.to_fields(kg.build_rest_state(kt.parse(text), kg.GeometryParams(**geometry)))


def test_builtin_scenes_load_and_name_only_known_effects():
    assert {"hanging_swatch", "rib_stretch", "drape_jersey", "drape_rib1x1", "cable_swatch"} <= set(builtin_scenes())
    for name in builtin_scenes():
        s = load_scene(name)
        assert s.effects and s.output_rate > 0
        params = node_parameters(s)
        assert params["sim"]["ros__parameters"]["scene"] == s.source
        # the machine node knits the scene's pattern, whether the scene follows a machine or the pattern node
        machine = params.get("ayab", params.get("virtual_machine"))["ros__parameters"]
        assert {k: machine[k] for k in params["pattern"]["ros__parameters"]} == params["pattern"]["ros__parameters"]
    assert load_scene(None).name == "hanging_swatch"  # the embedded default


def test_scene_chooses_the_machine_profile(tmp_path):
    (tmp_path / "scene.yaml").write_text("pattern: {file: p.k, machine: kniterate}\n")
    params = node_parameters(load_scene(str(tmp_path / "scene.yaml")))["pattern"]["ros__parameters"]
    assert params == {"pattern_file": str(tmp_path / "p.k"), "machine": "kniterate"}
    (tmp_path / "scene.yaml").write_text("pattern: {tying: rib2x2, machine: profiles/mine.yaml}\n")
    params = node_parameters(load_scene(str(tmp_path / "scene.yaml")))["pattern"]["ros__parameters"]
    assert params["machine"] == str(tmp_path / "profiles" / "mine.yaml") and params["tying"] == "rib2x2"
    assert "machine" not in node_parameters(load_scene("hanging_swatch"))["pattern"]["ros__parameters"]


@pytest.mark.parametrize("text, key", [
    ("pattern: {tying: jersey}\ncolour: red\n", "colour"),
    ("effects: [gravity, warp_drive]\n", "effects[1]"),
    ("pattern: {tying: jersey20, machine: 5}\n", "pattern.machine"),
    ("pattern: {machine: kniterate}\n", "pattern"),
    ("effects: [gravity, gravity]\n", "effects[1]"),
    ("run: {output_rate: 0}\n", "run.output_rate"),
    ("run: {duration: .nan}\n", "run.duration"),
    ("run: {speed: 2}\n", "run.speed"),
    ("pattern: {tying: jersey, file: x.knit}\n", "pattern"),
    ("integrator: {name: rk99}\n", "integrator.name"),
    ("integrator: {dt: 0}\n", "integrator.dt"),
    ("integrator: {rtol: -1.0}\n", "integrator: integrator option rtol"),
    ("integrator: {rtol: 0.1}\n", "integrator: integrator option rtol must be <= 0.01"),
    ("integrator: {refresh: sometimes}\n", "integrator: unknown refresh policy"),
    ("integrator: {newton: 3}\n", "integrator: unknown key"),
    ("effects: {gravity: 1}\n", "effects"),
    ("pattern: [\n", "line 2"),
])
def test_scene_errors_name_the_key(text, key):
    with pytest.raises(SceneError) as err:
        parse_scene(text, source="s.yaml")
    assert key in str(err.value) and "s.yaml" in str(err.value)


def test_non_physical_material_and_bad_selector_are_scene_errors():
    rest = RestInput.from_fields(fields("ggg\nggg\n"))
    with pytest.raises(SceneError, match="material.*EA"):
        build_model(rest, parse_scene(TINY.replace("EA: 20.0", "EA: -1")))
    with pytest.raises(Exception, match="selector"):
        build_model(rest, parse_scene(TINY.replace("top_row", "left_edge")))


def test_an_effect_left_out_is_never_built_nor_called(monkeypatch):
    calls = {}
    for name, cls in fx.EFFECTS.items():
        for method in ("__init__", "evaluate", "hessian", "energy", "target"):
            if method in vars(cls):
                orig = vars(cls)[method]

                def counted(self, *a, _orig=orig, _key=(name, method), **k):
                    calls[_key] = calls.get(_key, 0) + 1
                    return _orig(self, *a, **k)
                monkeypatch.setattr(cls, method, counted)
    runner = SimRunner(parse_scene(TINY))
    runner.load_rest(fields("gggg\ngggg\ngggg\n"))
    runner.advance(0.05)
    used = {n for n, _ in calls}
    assert used == {"gravity", "stretching", "bindings", "pins"}
    assert calls[("stretching", "evaluate")] > 0
    names = [e.name for e in runner.model.effects + runner.model.constraints]
    assert sorted(names) == ["bindings", "gravity", "pins", "stretching"]
    d = runner.diagnostics()
    assert d["effect_names"][:4] == ["gravity", "stretching", "bindings", "pins"]
    assert d["effect_time"][1] > 0 and d["steps"] >= 5  # adaptive steps may be smaller than dt


@pytest.mark.parametrize("slides", [False, True])
def test_diagnostics_report_the_energies_of_the_published_state(slides):
    """Outputs reuse the energies the step evaluated (not re-evaluated 30 times a second): they must be the
    energies of the state and binding set published, also after a slide re-binds the model."""
    from knit_sim.scene import load_scene
    if slides:   # frictionless, so that loops slide at once
        text = open(load_scene("tensile_jersey_wale").source).read().replace("friction: 0.3", "friction: 0.0")
        scene = parse_scene(text)
    else:
        scene = load_scene("hanging_swatch")
    runner = SimRunner(scene)
    runner.load_rest(fields("gggggg\n" * 6, **scene.geometry))

    def check():
        st, m = runner.sim.state, runner.sim.model
        d = runner.diagnostics(st, m)
        fresh = m.potential_energies(st.q, st.t, st.aux)
        names = [e.name for e in m.effects]
        assert d["effect_names"][:len(names)] == names
        np.testing.assert_allclose(d["effect_energy"][:len(names)], [fresh[n] for n in names], rtol=1e-9,
                                   atol=1e-12 * max(abs(v) for v in fresh.values()))
        return fresh
    check()                                             # the state the simulator started from
    energies = []
    for _ in range(10):
        runner.advance(0.4)
        energies.append(check())
    assert any(abs(e["stretching"] - energies[0]["stretching"]) > 0 for e in energies[1:])   # it moved
    assert (runner.sim.counters["rebinds"] > 0) == slides


@pytest.mark.parametrize("mode", ["per_row", "continuous"])
def test_edit_keeps_the_state_of_the_unchanged_fabric(mode):
    scene = parse_scene(TINY.replace("top_row", "bottom_row").replace("duration: 0.05", "duration: 0"))
    runner = SimRunner(scene)
    runner.load_rest(fields("gggg\ngggg\ngggg\n", yarn_mode=mode))
    runner.advance(0.1)
    before, rest_before = runner.sim.state.q.copy(), runner.model.disc.rest_q.copy()
    moved = np.abs(before - rest_before).max()
    assert moved > 1e-6
    # Add a row on top: the old rows' rest geometry is unchanged, so their points keep their state.
    carried = runner.load_rest(fields("gggg\ngggg\ngggg\ngggg\n", yarn_mode=mode))
    assert runner.sim.state.t == pytest.approx(0.1)
    new_rest = runner.model.disc.rest_q
    same = np.flatnonzero(np.all(np.abs(new_rest[:, None] - rest_before[None]) < 1e-9, axis=2).any(axis=1))
    assert carried == same.size and carried >= (0.9 if mode == "continuous" else 1.0) * len(rest_before)
    if mode == "per_row":  # the old rows are the first three yarns, point for point
        np.testing.assert_allclose(runner.sim.state.q[:len(before)], before, atol=1e-12)
    assert runner.model.constraint_residual(runner.sim.state.q, runner.sim.state.t) < 1e-9


def test_rest_input_rejects_mismatches():
    f = fields("gg\ngg\n")
    f["yarns"]["points"] = f["yarns"]["points"][:-1]
    with pytest.raises(ValueError, match="points"):
        RestInput.from_fields(f)


def test_reaction_force_of_the_pins_carries_the_weight_once_settled():
    scene = parse_scene(TINY.replace("  - stretching\n", "  - stretching\n  - bending\n"
                                     "  - damping: {relaxation_time: 1.0e-3}\n  - air_drag: {rate: 20.0}\n")
                        .replace("duration: 0.05", "duration: 0, reaction_forces: true"))
    runner = SimRunner(scene)
    runner.load_rest(fields("gggg\ngggg\ngggg\n"))
    runner.advance(1.5)
    weight = runner.model.mass.total * 9.81
    f = runner.reaction_forces()["pins"]
    assert f[1] == pytest.approx(weight, rel=0.02) and abs(f[0]) < 0.02 * weight and abs(f[2]) < 0.02 * weight
    d = runner.diagnostics()
    assert d["reaction_names"] == ["pins"] and d["reaction_force"][1] == pytest.approx(f[1])


def test_bdf2_keeps_stepping_after_an_edit_of_a_sagged_fabric():
    # The default scene (BDF2) on a small swatch. BDF2 needs a previous step; after an edit it is carried over
    # (an extrapolated start from a loaded state used the unconstrained acceleration and could not converge).
    runner = SimRunner(load_scene("hanging_swatch"))
    runner.load_rest(fields("gggggg\n" * 6))
    runner.advance(0.3)
    before = runner.sim.rejections
    assert runner.load_rest(fields("gggggg\n" * 7)) > 0
    runner.advance(0.3)  # raises SimulationError if the steps fail down to the floor
    assert before == 0 and runner.sim.rejections == 0 and runner.sim.state.t == pytest.approx(0.6)


@pytest.mark.parametrize("dense", [True, False])
def test_an_edit_that_removes_the_pinned_row_moves_only_the_fabric_near_the_new_pins(monkeypatch, dense):
    # The swatch hangs from its top row; removing that row pins the sagged row below at its rest place. Only the
    # points around the new pins move (a whole-fabric projection would be ~2x the cost of the edit's model build).
    # dense False: the neighbourhood is solved by lsqr, as one of more than DENSE_LSTSQ points would be.
    import knit_sim.runner as runner_mod
    from knit_sim import integrators
    from knit_sim.effects import constraints
    if not dense:
        monkeypatch.setattr(constraints, "DENSE_LSTSQ", 0)
    runner = SimRunner(load_scene("hanging_swatch"))
    runner.load_rest(fields("gggggg\n" * 7))
    runner.advance(0.3)
    before, rest_before = runner.sim.state.q.copy(), runner.model.disc.rest_q.copy()
    projections = []
    monkeypatch.setattr(runner_mod, "project", lambda *a: projections.append(1) or integrators.project(*a))
    assert runner.load_rest(fields("gggggg\n" * 6)) > 0
    q, rest = runner.sim.state.q, runner.model.disc.rest_q
    assert runner.model.constraint_residual(q, runner.sim.state.t) < 1e-10 and not projections
    pinned = next(c for c in runner.model.constraints if c.name == "pins").G.indices
    np.testing.assert_allclose(q[pinned], rest[pinned], atol=1e-12)             # the new top row at its pins
    match = np.all(np.abs(rest[:, None] - rest_before[None]) < 1e-9, axis=2)     # new point -> old point
    kept = np.flatnonzero(match.any(axis=1))
    moved = np.linalg.norm(q[kept] - before[match[kept].argmax(axis=1)], axis=1) > 0
    below = rest[kept, 1] < rest[pinned, 1].min() - 2.5 * kg.GeometryParams().course_spacing
    assert kept.size > 0.9 * len(q) and below.sum() > 0.25 * kept.size
    assert moved.sum() < 0.4 * kept.size and not moved[below].any()            # the rows below keep their state
    runner.advance(0.3)
    assert runner.sim.rejections == 0


def test_live_sim_swaps_scenes_on_the_last_rest_state_and_refuses_a_bad_one(tmp_path):
    good, bad = tmp_path / "tiny.yaml", tmp_path / "bad.yaml"
    good.write_text(TINY)
    bad.write_text(TINY.replace("EA: 20.0", "EA: -1.0"))
    live = LiveSim(real_time_factor=0.0)
    assert live.set_scene(str(good)) is None and live.scene.output_rate == 20 and live.period == pytest.approx(0.05)
    assert live.tick() is None                       # no rest state yet: nothing to do
    verdict = live.load_rest(fields("gggg\ngggg\n"), "/rest")
    assert verdict.level == "ok" and "model for rest state" in verdict.text and live.runner.ready
    runner = live.runner
    refused = live.set_scene(str(bad))
    assert refused.level == "error" and "refused" in refused.text and "EA" in refused.text
    assert live.runner is runner                     # the current scene and state stay
    assert live.set_scene(str(good)) is None and live.runner is not runner and live.runner.ready  # rebuilt
    assert live.runner.real_time_factor == 0.0       # the override outlives a swap


def test_live_sim_ticks_until_the_scene_is_done_and_refuses_what_it_cannot_do(tmp_path):
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY)
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    assert live.step(3) == (False, "no model yet") and live.reset() == (False, "no model yet")
    before = live.runner
    bad = fields("gg\ngg\n")
    bad["yarns"]["points"] = bad["yarns"]["points"][:-1]
    assert live.load_rest(bad).level == "error" and live.runner is before and not live.runner.ready
    live.load_rest(fields("gggg\ngggg\n"))
    assert live.pause(True) == (True, "paused") and live.tick() is None and live.runner.sim.state.t == 0
    live.pause(False)
    ticks = [live.tick() for _ in range(200) if not live.runner.done]
    assert live.runner.done and live.runner.sim.state.t == pytest.approx(0.05)
    assert not [v for vs in ticks for v in vs if v.level == "error"]
    assert ticks[-1][-1].text == "scene duration 0.05 s reached"
    assert not [v for vs in ticks[:-1] for v in vs if "duration" in v.text]
    assert live.tick() is None
    assert live.set_pacing(float("nan"))[0] is False and live.set_pacing(-1)[0] is False
    assert live.set_pacing(2.0) == (True, "real_time_factor 2") and live.runner.real_time_factor == 2.0
    assert live.reset() == (True, "reset to the rest state") and live.runner.sim.state.t == 0
    assert live.step(2)[0] and live.runner.sim.state.t == pytest.approx(2 * live.runner.sim.dt)


@pytest.mark.parametrize("ends", ["steps", "fails", "errs"])
def test_a_new_rest_state_does_not_wait_for_a_step_in_progress_and_supersedes_it(tmp_path, monkeypatch, ends):
    """The sim node steps on a thread of its own: a rest state that arrives during a long step (a first
    factorization) is loaded at once; what the superseded step does afterwards never reaches the new model."""
    import threading

    from knit_sim.errors import SimulationError
    from knit_sim.integrators import Simulator

    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.replace("duration: 0.05", "duration: 10"))
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=1))
    old_sim = live.runner.sim
    entered, release = threading.Event(), threading.Event()
    real_advance = Simulator.advance

    def held(self, duration, budget=None):
        if self is old_sim:
            entered.set()
            assert release.wait(30), "test never released the step"
            if ends == "fails":
                raise SimulationError("the superseded step failed", state=self.state)
            if ends == "errs":
                raise IndexError("a bug in the superseded model")
        return real_advance(self, duration, budget)

    monkeypatch.setattr(Simulator, "advance", held)
    verdicts = []
    ticker = threading.Thread(target=lambda: verdicts.append(live.tick()))
    ticker.start()
    assert entered.wait(30)                                  # the tick is inside the old model's step
    loaded = threading.Thread(target=lambda: verdicts.append(live.load_rest(dict(fields("ggggg\nggggg\n"),
                                                                                 generation=2))))
    loaded.start()
    loaded.join(30)
    assert not loaded.is_alive() and not release.is_set()   # loaded while the old step is still held
    assert live.generation == 2 and live.runner.sim is not old_sim and live.runner.sim.state.t == 0
    release.set()
    ticker.join(30)
    assert not ticker.is_alive()
    runner = live.runner
    assert runner.sim.state.t == 0 and runner.sim.steps == 0 and not runner.failed   # nothing of the old step
    assert not [v for v in verdicts[-1] or [] if v.level == "error"]
    assert all(c.level == "ok" for c in verdicts if hasattr(c, "level"))
    # and the new model steps on (its first step is rejected once at dt 0.01 and retried at 0.005 s, which may
    # fall in the next tick: a tick is bounded by one output period of wall time)
    ticks = [live.tick() for _ in range(100) if runner.sim.state.t == 0]
    assert all(t is not None for t in ticks) and runner.sim.state.t > 0 and not runner.failed
    assert not [v for vs in ticks for v in vs if v.level == "error"]


def test_an_interrupted_step_gives_up_between_newton_iterations_and_counts_no_rejection():
    from knit_sim.integrators import Simulator

    scene = parse_scene(TINY)
    model, meta = build_model(RestInput.from_fields(fields("gggg\ngggg\n")), scene)
    ref = Simulator(model, dt=meta["dt"])
    ref.advance(0.03)
    sim = Simulator(model, dt=meta["dt"])
    asked = []
    sim.data.interrupt = lambda: asked.append(1) or len(asked) > 3    # gives up inside the first step
    first = Simulator(model, dt=meta["dt"])
    first.advance(0.0)                                                 # chooses its first step, takes none
    sim.advance(0.03)
    assert sim.state.t == 0 and sim.steps == 0 and sim.rejections == 0 and sim.h == first.h
    assert sim.data.counters["newton_iterations"] >= 1                # it was inside Newton when asked
    sim.data.interrupt = None
    sim.advance(0.03)                                                  # and goes on as if never asked
    assert sim.state.t == pytest.approx(0.03) and sim.rejections == ref.rejections
    # the same motion to Newton's tolerance (the resumed step starts from the factor the interrupted one left)
    moved = np.abs(ref.state.q - model.initial_state().q).max()
    assert moved > 1e-5 and np.abs(sim.state.q - ref.state.q).max() < 1e-2 * moved


def test_a_rest_state_that_arrives_during_a_step_makes_it_give_up_and_a_refused_one_lets_it_go_on(
        tmp_path, monkeypatch):
    """The build of a new model does not share the CPU with the old model's step: the step gives up at its next
    Newton iteration. The tick here would otherwise run for its whole output period (100 s)."""
    import threading

    import knit_sim.runner as runner_mod
    from knit_sim.integrators import Simulator

    scene = tmp_path / "slow_output.yaml"
    scene.write_text(TINY.replace("duration: 0.05", "duration: 1000").replace("output_rate: 20", "output_rate: 0.01"))
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=1))
    old_sim = live.runner.sim
    stepping, building, release = threading.Event(), threading.Event(), threading.Event()
    real_advance, real_build = Simulator.advance, runner_mod.build_model

    def advance(self, duration, budget=None):
        stepping.set()
        return real_advance(self, duration, budget)

    def build(*a, **kw):
        building.set()
        assert release.wait(60), "test never released the build"
        return real_build(*a, **kw)
    monkeypatch.setattr(Simulator, "advance", advance)
    monkeypatch.setattr(runner_mod, "build_model", build)
    ticker = threading.Thread(target=live.tick)
    ticker.start()
    assert stepping.wait(30)
    loader = threading.Thread(target=lambda: live.load_rest(dict(fields("ggggg\nggggg\n"), generation=2)))
    loader.start()
    assert building.wait(30)
    ticker.join(30)
    assert not ticker.is_alive() and not release.is_set()      # the tick gave up while the build was held
    assert old_sim.rejections == 0
    release.set()
    loader.join(30)
    assert not loader.is_alive() and live.generation == 2 and live.runner.sim is not old_sim
    new_sim = live.runner.sim
    assert not new_sim.data.interrupt()
    monkeypatch.setattr(runner_mod, "build_model", real_build)
    bad = fields("gg\ngg\n")
    bad["yarns"]["points"] = bad["yarns"]["points"][:-1]
    assert live.load_rest(bad).level == "error" and live.runner.sim is new_sim
    assert not new_sim.data.interrupt()                          # a refused rest state lets the current one go on


def test_while_a_new_model_is_built_the_old_one_neither_steps_nor_outputs_so_time_never_runs_backwards(
        tmp_path, monkeypatch):
    import threading

    import knit_sim.runner as runner_mod
    from knit_sim import live as live_mod

    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.replace("duration: 0.05", "duration: 10"))
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=1))
    assert live.tick() is not None
    t_snapshot = live.runner.sim.state.t
    entered, release = threading.Event(), threading.Event()
    real_admissible = runner_mod.admissible

    def held(*a, **kw):
        entered.set()
        assert release.wait(30)
        return real_admissible(*a, **kw)
    monkeypatch.setattr(runner_mod, "admissible", held)
    loader = threading.Thread(target=lambda: live.load_rest(dict(fields("gggg\ngggg\ngggg\n"), generation=2)))
    loader.start()
    assert entered.wait(30)                                  # the new model is being built from the snapshot
    assert live.tick() is None and live.runner.sim.state.t == t_snapshot   # the old one takes no step meanwhile
    release.set()
    loader.join(30)
    assert not loader.is_alive() and live.generation == 2 and live.runner.sim.state.t == t_snapshot
    # the step service does not hold its caller behind a long tick
    monkeypatch.setattr(live_mod, "STEP_WAIT", 0.05)
    with live._stepping:
        ok, why = live.step(1)
    assert not ok and why.startswith("busy")


def test_a_model_error_out_of_a_step_pauses_the_runner_once(tmp_path, monkeypatch):
    from knit_sim.errors import ModelError
    from knit_sim.integrators import Simulator

    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.replace("duration: 0.05", "duration: 10"))
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    live.load_rest(fields("gggg\ngggg\n"))

    def broken(self, duration, budget=None):
        raise ModelError("implicit step matrix is singular")
    monkeypatch.setattr(Simulator, "advance", broken)
    first = live.tick()
    assert [v.code for v in first] == ["integrator_failed"] and "singular" in live.runner.failed
    assert live.tick() is None                               # paused, not retried (and reported) every period
    assert live.reset()[0] and not live.runner.failed


def test_an_announced_edit_holds_the_stepping_until_its_rest_state_arrives(tmp_path, monkeypatch):
    """The sim node hears a new topology beside the rest-state node: the fabric it replaces takes no step (and a
    step in progress gives up) until that topology's rest state arrives, is refused, or EDIT_HOLD s pass."""
    import time

    import knit_sim.runner as runner_mod

    def steps_on():   # a tick is bounded by one output period of wall time: a first step may take a few
        t0 = live.runner.sim.state.t
        ticks = [live.tick() for _ in range(100) if live.runner.sim.state.t == t0]
        return all(v is not None for v in ticks) and live.runner.sim.state.t > t0

    monkeypatch.setattr(runner_mod, "EDIT_HOLD", 60.0)   # a hold ends by itself only where the test says so
    scene = tmp_path / "tiny.yaml"
    scene.write_text(TINY.replace("duration: 0.05", "duration: 10"))
    live = LiveSim(real_time_factor=0.0)
    live.set_scene(str(scene))
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=1, topology_generation=3))
    assert steps_on()
    live.expect_rest(3)                                 # the topology of the model it has: no hold
    assert not live.runner.held and steps_on()
    live.expect_rest(4)
    t, until = live.runner.sim.state.t, live.runner.held_until
    assert live.runner.held and live.runner.sim.data.interrupt()     # a step in progress gives up
    assert live.tick() is None and live.runner.sim.state.t == t
    live.expect_rest(5)                                 # a newer one during the hold does not extend it
    assert live.runner.held_until == until
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=2, topology_generation=4))
    assert live.runner.held and live.tick() is None     # the rest state of 4 does not end the wait for 5
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=3, topology_generation=5))
    assert not live.runner.held and steps_on()
    # a rest state that does not say its topology (a tool's) ends a hold; so does a refused one
    live.expect_rest(6)
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=4))
    assert not live.runner.held and steps_on()
    live.expect_rest(7)
    live.load_rest(dict(fields("gggg\ngggg\n"), generation=5, topology_generation=6))
    assert live.runner.held and live.tick() is None
    live.refused("rest state", ValueError("over budget"), "/knit/rest_state")
    assert not live.runner.held
    live.expect_rest(8)
    bad = fields("gg\ngg\n")
    bad["yarns"]["points"] = bad["yarns"]["points"][:-1]
    assert live.load_rest(bad).level == "error" and not live.runner.held
    # a hold whose rest state never comes (the rest-state node refused the topology) ends by itself
    monkeypatch.setattr(runner_mod, "EDIT_HOLD", 0.2)
    live.expect_rest(9)
    assert live.runner.held
    deadline = time.monotonic() + 30
    while live.runner.held and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not live.runner.held and steps_on()
    # steps asked for through the step service are taken at once, edit or not
    live.expect_rest(10)
    t = live.runner.sim.state.t
    assert live.step(2)[0] and live.runner.sim.state.t == pytest.approx(t + 2 * live.runner.sim.dt)
