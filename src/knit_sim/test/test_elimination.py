"""The constraint elimination the implicit step solves with (knit_sim.elimination): x = T y + d0 keeps G x = c for
every y, and its reduced SPD solve gives the KKT system's step; where G allows no well-conditioned elimination the
solver keeps the KKT form."""
import numpy as np
import pytest
import scipy.sparse as sp

from knit_sim import Material, Model
from knit_sim.elimination import build
from knit_sim.interop import binding_specs
from knit_sim.newton import KKTFactor, SolverData
from knit_sim.synthetic import jersey_like


def swatch_model(pins=True):
    yarns, b = jersey_like(4, 3)
    effects = ["gravity", "stretching", "bending", *binding_specs(b)]
    if pins:
        effects.append({"name": "pins", "points": list(range(4))})
    return Model(yarns, Material(EA=20.0, EI=5e-8), effects, "implicit_euler")


def test_the_eliminated_points_follow_the_constraints():
    m = swatch_model()
    e = m.elimination()
    assert e is not None
    assert e.slaves.size == m.n_constraints and np.unique(e.slaves).size == e.slaves.size
    assert e.n_free == m.n_points - m.n_constraints
    # G T = 0: any reduced step keeps the constraints
    assert abs(m.G @ e.T).max() < 1e-12
    viol = np.random.default_rng(0).standard_normal((m.n_constraints, 3))
    d0 = e.particular(viol, m.n_points)
    assert np.abs(m.G @ d0 - viol).max() < 1e-12
    assert np.all(d0[e.masters] == 0)


def test_reduced_solve_equals_the_kkt_solve():
    m = swatch_model()
    ctx_q = m.disc.rest_q + 1e-4 * np.random.default_rng(1).standard_normal(m.disc.rest_q.shape)
    from knit_sim import StepContext
    ctx = StepContext.explicit(0.0, np.zeros_like(ctx_q))
    H = m.hessian(ctx_q, ctx, psd=True)
    r = np.random.default_rng(2).standard_normal((m.n_points, 3)) * 1e-6
    viol = np.random.default_rng(3).standard_normal((m.n_constraints, 3)) * 1e-5
    reduced = KKTFactor(SolverData(m), 0.01, H)
    assert reduced.elim is not None
    m._elimination = None                         # the same model solved in KKT form
    kkt = KKTFactor(SolverData(m), 0.01, H)
    assert kkt.elim is None
    a, b = reduced.solve(r, viol), kkt.solve(r, viol)
    assert np.abs(a - b).max() <= 1e-8 * np.abs(b).max()
    assert np.abs(m.G @ a - viol).max() < 1e-14     # exact in the reduced form, whatever the solve's accuracy
    assert np.abs(reduced.solve(r) - kkt.solve(r)).max() <= 1e-8 * np.abs(kkt.solve(r)).max()


@pytest.mark.parametrize("G, why", [
    (sp.csr_matrix(np.array([[1.0, 0, 0], [2.0, 0, 0]])), "two rows on one point: no matching"),
    (sp.csr_matrix(np.array([[1.0, 1.0, 0, 0], [1.0, 1.0, 0, 0]])), "parallel rows: singular G_S"),
    (sp.csr_matrix(np.array([[1.0, 1e-4, 0], [1.0, 0, 0]])), "the second slave's coefficient is tiny"),
    (sp.csr_matrix((0, 5)), "no rows"),
])
def test_no_elimination_where_g_allows_none(G, why):
    assert build(G) is None, why


def test_a_model_without_elimination_still_steps_in_kkt_form():
    from knit_sim.integrators import Simulator
    m = swatch_model()
    m._elimination = None
    sim = Simulator(m, dt=0.01)
    sim.advance(0.05)
    assert sim.rejections == 0 and m.constraint_residual(sim.state.q, sim.state.t) < 1e-9
    assert sim.data.kkt.elim is None and sim.data.counters["factorizations"] >= 1
