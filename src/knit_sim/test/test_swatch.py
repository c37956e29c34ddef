"""A 20x20 jersey-like swatch (synthetic bindings) hangs from its top row under gravity and settles."""
import numpy as np

from knit_sim import Simulator
from knit_sim.synthetic import hanging_swatch


def test_20x20_swatch_hangs_and_settles_without_nan_drift_or_interpenetration():
    m, b = hanging_swatch(20, 20)
    assert 3 * m.n_points == 9780
    sim = Simulator(m, dt=0.02)
    pairs = b["bound_pairs"]
    rest = m.disc.rest_q
    d0 = np.linalg.norm(rest[pairs[:, 0]] - rest[pairs[:, 1]], axis=1)
    worst_res, worst_gap = 0.0, np.inf
    E_grav = []
    for _ in range(8):
        sim.advance(0.1)
        q = sim.state.q
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(sim.state.v))
        worst_res = max(worst_res, m.constraint_residual(q, sim.state.t))
        d = np.linalg.norm(q[pairs[:, 0]] - q[pairs[:, 1]], axis=1)
        worst_gap = min(worst_gap, float(np.min(d / d0)))
        E_grav.append(sim.last_info.potential_energy["gravity"])
    disp = np.abs(sim.state.q - rest).max()
    assert disp > 1e-6                                   # it sagged (about 2 um)
    assert worst_res < 1e-9                              # no constraint drift (m)
    assert worst_gap > 0.5                               # bound contacts keep at least half their rest gap
    # settled: kinetic energy negligible against the gravity work done
    work = -(E_grav[-1] - m.potential_energies(rest)["gravity"])
    assert work > 0 and m.kinetic_energy(sim.state.v) < 1e-6 * work
    assert abs(E_grav[-1] - E_grav[-2]) < 1e-4 * work
