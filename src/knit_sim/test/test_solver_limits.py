"""A step matrix the direct solver cannot factor (too large for SuperLU's indices or the machine's memory) ends the
run with a typed error and keeps the last good state; it never escapes as a SystemError."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

import knit_geometry as kg
import knit_topology as kt
from knit_sim import SimulationError
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene


@pytest.mark.parametrize("failure", [SystemError("gstrf was called with invalid arguments"), MemoryError()])
def test_a_factorization_out_of_reach_is_a_typed_error_and_the_runner_pauses(monkeypatch, failure):
    runner = SimRunner(load_scene("hanging_swatch"))
    runner.load_rest(kg.to_fields(kg.build_rest_state(kt.parse("gggg\n" * 4))))
    before = runner.sim.state.q.copy()

    def out_of_reach(*_a, **_k):
        raise failure
    monkeypatch.setattr(spla, "splu", out_of_reach)
    with pytest.raises(SimulationError, match="too large to factor here") as err:
        runner.advance(0.1)
    assert type(failure).__name__ in str(err.value) and "rows" in str(err.value)
    assert runner.failed and np.array_equal(runner.sim.state.q, before)
    assert runner.advance(0.1) is runner.sim.state   # paused: no second attempt until reset or a new rest state
