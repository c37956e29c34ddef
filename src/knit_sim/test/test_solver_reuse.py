"""Factorization reuse, BDF2 start-up, Anderson acceleration and the shape-matching regularizer."""
import numpy as np
import pytest

from knit_sim import IntegratorOptions, Material, Model, StepContext, Yarn, step
from knit_sim.synthetic import hanging_swatch



def curved_model(effects, seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, 9)
    pts = np.stack([0.02 * np.cos(4 * s), 0.02 * np.sin(4 * s), 0.01 * s], 1)
    m = Model([Yarn(pts, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), effects)
    return m, m.disc.rest_q + 1e-3 * rng.standard_normal(m.disc.rest_q.shape), rng


def swatch(integrator="implicit_euler", **opt):
    # slow_ratio 2: the refresh-on-slow-contraction policy (a refactorization by design) stays out of the counts
    m, _ = hanging_swatch(6, 6, integrator=integrator)
    m.options = IntegratorOptions(**{"newton_tol": 1e-10, "slow_ratio": 2.0, "max_newton": 50, **opt})
    return m


def test_round_off_in_dt_does_not_refactorize():
    m = swatch()
    s = m.initial_state()
    s, info = step(m, s, 0.01)
    assert info.ok, info.reason
    n0 = m.counters["factorizations"]
    for h in (0.01 * (1 - 3e-15), 0.01 * (1 + 2e-15), 0.01):     # t_end - t accumulates round-off
        s, info = step(m, s, h)
        assert info.ok, info.reason
    assert m.counters["factorizations"] == n0


def test_one_factorization_per_step_size_no_mass_kkt():
    """The projection of the predictor shares the step's KKT factor: a constant-dt run factors once."""
    m = swatch()
    s = m.initial_state()
    for _ in range(10):
        s, info = step(m, s, 0.01)
        assert info.ok, info.reason
        assert info.constraint_residual < 1e-12
    assert m.counters["factorizations"] == 1
    assert ("mass_kkt",) not in m.cache


def test_bdf2_extrapolated_start_uses_one_jacobian_and_matches_ie_start():
    runs = {}
    for start in ("extrapolate", "implicit_euler"):
        m = swatch("bdf2", bdf2_start=start, newton_tol=1e-12)
        s = m.initial_state()
        for _ in range(20):
            s, info = step(m, s, 0.005)
            assert info.ok, info.reason
        runs[start] = (s.q, m.counters["factorizations"])
    assert runs["extrapolate"][1] == 1 and runs["implicit_euler"][1] == 2
    scale = np.abs(runs["implicit_euler"][0] - swatch().disc.rest_q).max()
    assert np.abs(runs["extrapolate"][0] - runs["implicit_euler"][0]).max() < 0.05 * scale


def test_fused_first_step_and_anderson_converge_to_the_same_solution():
    finals = []
    for opt in ({"fused_first_step": False}, {}, {"anderson": 4}):
        m = swatch(newton_tol=1e-13, max_newton=40, **opt)
        s = m.initial_state()
        for _ in range(5):
            s, info = step(m, s, 0.02)
            assert info.ok, info.reason
        finals.append(s.q)
    ref = finals[0]
    scale = np.abs(ref - m.disc.rest_q).max()
    for q in finals[1:]:
        assert np.abs(q - ref).max() < 1e-6 * scale


def test_shape_matching_gradient_rotation_invariance_and_rest_hessian():
    m, q, rng = curved_model([{"name": "shape_matching", "scale": 2.0}])
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    eff = m.effects[0]
    P, F, _ = m.evaluate(q, ctx)
    assert P > 0 and eff.energy(m.disc.rest_q) < 1e-25
    eps = 1e-7
    g_fd = np.zeros(q.size)
    for k in range(q.size):
        dq = np.zeros(q.size); dq[k] = eps
        dq = dq.reshape(q.shape)
        g_fd[k] = (m.evaluate(q + dq, ctx)[0] - m.evaluate(q - dq, ctx)[0]) / (2 * eps)
    assert np.abs(-F.ravel() - g_fd).max() <= 1e-6 * np.abs(F).max()
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    assert eff.energy(q @ Q.T + 0.01) == pytest.approx(P, rel=1e-10)
    # exact Hessian at the rest shape (zero residual): FD of the forces
    r = m.disc.rest_q
    H = m.hessian(r, ctx).toarray()
    H_fd = np.zeros_like(H)
    for k in range(r.size):
        dq = np.zeros(r.size); dq[k] = eps
        dq = dq.reshape(r.shape)
        H_fd[:, k] = -(m.evaluate(r + dq, ctx)[1] - m.evaluate(r - dq, ctx)[1]).ravel() / (2 * eps)
    assert np.abs(H - H_fd).max() <= 1e-5 * np.abs(H).max()
    # PSD everywhere, rigid motions carry no stiffness
    Hq = m.hessian(q, ctx).toarray()
    assert np.linalg.eigvalsh(0.5 * (Hq + Hq.T)).min() > -1e-9 * np.abs(Hq).max()
    assert np.abs(H @ np.tile([1.0, 0, 0], r.shape[0])).max() < 1e-9 * np.abs(H).max()
