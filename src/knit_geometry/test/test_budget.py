"""Rest-state budgets (issue 13) and imported knitout programs (issue 15): counts before building, refusal
before any geometry work, and real-shaped programs that build."""
import numpy as np
import pytest

import knit_geometry as kg
import knit_topology as kt
from knit_geometry import budget, rest_state
from knit_geometry.checks import min_clearance
from knit_topology.generate import jersey_program


STRIPES = (";!knitout-2\n;;Carriers: A B\nin A\nin B\n" + "".join(   # two carriers, two rows each
    "".join(f"knit {'+' if r % 2 == 0 else '-'} f{n} {'A' if r % 4 < 2 else 'B'}\n"
            for n in (range(10) if r % 2 == 0 else range(9, -1, -1))) for r in range(8)))


@pytest.mark.parametrize("name", ["jersey20", "tuck", "cable", "rib2x2", "derby_rib", "lace_eyelet.k", "stripes"])
@pytest.mark.parametrize("mode", ["continuous", "per_row"])
def test_estimate_is_exact(name, mode, monkeypatch):
    topo = kt.parse(STRIPES) if name == "stripes" else kt.load_named(name)
    p = kg.GeometryParams(yarn_mode=mode)
    est = kg.estimate(topo, p)
    relaxed = []
    real = rest_state.relax_clearance
    monkeypatch.setattr(rest_state, "relax_clearance", lambda *a, **k: (relaxed.append(1), real(*a, **k))[1])
    rest = kg.build_rest_state(topo, p)
    assert est["relaxed"] == bool(relaxed)
    assert est["control_points"] == len(rest.points) and est["yarns"] == rest.n_yarns
    assert est["constraints"] == rest.bindings.n_constraints and est["springs"] == rest.bindings.n_springs
    assert est == budget.estimate_fields(kt.convert.to_fields(topo), p)


def test_oversized_rest_state_is_refused_before_any_geometry(monkeypatch):
    topo = kt.parse_alphabet("{g*200}*500")               # 100,000 loops: inside the pattern budgets
    calls = []
    monkeypatch.setattr(rest_state, "loop_frames", lambda *a: calls.append(a))
    with pytest.raises(kg.RestStateLimitError) as e:
        kg.build_rest_state(topo)
    assert (e.value.limit, e.value.value) == ("max_control_points", 250_000)
    assert e.value.count == 500 * (8 * 200 + 1) + 2 + 2 * 499
    assert "max_control_points" in str(e.value) and "-p max_control_points:=" in str(e.value)
    assert calls == []
    with pytest.raises(kg.RestStateLimitError) as e:        # the node's check, on message arrays only
        budget.check(budget.estimate_fields(kt.convert.to_fields(topo), kg.GeometryParams()), {})
    assert e.value.limit == "max_control_points"


def test_budgets_are_arguments():
    topo = kt.load_named("jersey20")
    with pytest.raises(kg.RestStateLimitError) as e:
        kg.build_rest_state(topo, limits={"max_constraints": 100})
    assert (e.value.limit, e.value.count) == ("max_constraints", 760)
    assert len(kg.build_rest_state(topo, limits={"max_control_points": 3260}).points) == 3260
    with pytest.raises(TypeError):
        kg.build_rest_state(topo, limits={"max_frobs": 1})


def test_stripes_of_two_carriers_are_relaxed_clear():
    # each yarn floats up its selvedge past the other carrier's two rows: relaxed like the other special loops
    rest = kg.build_rest_state(kt.parse(STRIPES))
    assert rest.n_yarns == 2 and min_clearance(rest).ratio > 2.0


def test_imported_knitout_program_builds():
    # tuck cast-on with the hook, releasehook, plain rows, stitch settings, transfers incl. empty needles
    topo = kt.parse(jersey_program(20, 16))
    assert topo.profile == "swg_vbed" and [w.code for w in topo.warnings] == ["empty-transfer"]
    p = kg.GeometryParams()
    est = kg.estimate(topo, p)
    rest = kg.build_rest_state(topo, p)
    assert est["relaxed"] and len(rest.points) == est["control_points"]
    assert np.isfinite(rest.points).all()
    assert np.abs(rest.bindings.residual(rest.points)).max() < 1e-12
    assert min_clearance(rest).ratio > 2.0          # relaxed (to 2.05 radii) where the cast-on tucks crowd
