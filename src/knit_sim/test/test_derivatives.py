"""Generalized forces and Jacobians of every effect against central finite differences."""
import numpy as np
import pytest

from knit_sim import Material, Model, StepContext, Yarn


def curved_model(effects, basis="catmull_rom", seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, 9)
    pts = np.stack([0.02 * np.cos(4 * s), 0.02 * np.sin(4 * s), 0.01 * s], 1)
    pts2 = pts + np.array([0.0, 0.0, 0.004])
    yarns = [Yarn(pts, 0.5, 5e-4, 1e-4, basis=basis), Yarn(pts2[::-1].copy(), 0.3, 5e-4, 2e-4, basis=basis)]
    m = Model(yarns, Material(EA=50.0, EI=2e-5), effects)
    q = m.disc.rest_q + 1e-3 * rng.standard_normal(m.disc.rest_q.shape)
    return m, q, rng


def fd_check(m, q, ctx, rtol=1e-5):
    P, F, _ = m.evaluate(q, ctx)
    H = m.hessian(q, ctx).toarray()
    eps = 1e-7
    n = q.size
    g_fd = np.zeros(n)
    H_fd = np.zeros((n, n))
    for k in range(n):
        dq = np.zeros(n); dq[k] = eps
        dq = dq.reshape(q.shape)
        Pp, Fp, _ = m.evaluate(q + dq, ctx)
        Pm, Fm, _ = m.evaluate(q - dq, ctx)
        g_fd[k] = (Pp - Pm) / (2 * eps)
        H_fd[:, k] = -(Fp - Fm).ravel() / (2 * eps)
    g = -F.ravel()
    assert np.abs(g - g_fd).max() <= rtol * np.abs(g).max()
    assert np.abs(H - H_fd).max() <= 1e-4 * np.abs(H).max()
    assert np.abs(H - H.T).max() <= 1e-10 * np.abs(H).max()


@pytest.mark.parametrize("name", ["stretching", "bending"])
@pytest.mark.parametrize("basis", ["catmull_rom", "uniform_bspline"])
def test_elastic_gradient_and_hessian(name, basis):
    m, q, _ = curved_model([name], basis)
    fd_check(m, q, StepContext.explicit(0.0, np.zeros_like(q)))


def test_bending_straight_rest_is_smooth():
    pts = np.stack([np.linspace(0, 0.01, 8), np.zeros(8), np.zeros(8)], 1)
    m = Model([Yarn(pts, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), ["bending"])
    assert np.all(m.effects[0].kappa0 == 0.0)
    q = pts + 1e-4 * np.random.default_rng(1).standard_normal(pts.shape)
    fd_check(m, q, StepContext.explicit(0.0, np.zeros_like(q)))


def test_dissipation_potentials_are_exact_gradients():
    m, q, rng = curved_model([{"name": "damping", "relaxation_time": 1e-3},
                              {"name": "air_drag", "coefficient": 1e-3}])
    alpha = q + 1e-4 * rng.standard_normal(q.shape)
    fd_check(m, q, StepContext.implicit_step(0.0, alpha, 1e-3))


def test_orientation_springs_gradient_and_hessian():
    m0, q, rng = curved_model([])
    rq = m0.disc.rest_q
    # two springs: q3 - q12 and 0.5 (q1 + q2) - q14
    off, idx, w = np.array([0, 2, 5]), np.array([3, 12, 1, 2, 14]), np.array([1.0, -1, 0.5, 0.5, -1])
    L0 = np.array([np.linalg.norm(rq[3] - rq[12]), 0.7 * np.linalg.norm(0.5 * (rq[1] + rq[2]) - rq[14])])
    spec = {"name": "orientation_springs", "spring_offsets": off, "spring_point_index": idx,
            "spring_weight": w, "spring_rest_length": L0, "spring_stiffness": np.array([10.0, 20.0])}
    m = Model(m0.disc.yarns, m0.materials[0], [spec])
    fd_check(m, q, StepContext.explicit(0.0, np.zeros_like(q)))


def test_gravity_and_load_forces_are_energy_gradients():
    m, q, _ = curved_model(["gravity", {"name": "load", "points": [2, 5], "force": [0.1, 0.0, -0.2]}])
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    P, F, _ = m.evaluate(q, ctx)
    dq = 1e-3 * np.random.default_rng(3).standard_normal(q.shape)
    P2, _, _ = m.evaluate(q + dq, ctx)
    assert P2 - P == pytest.approx(-np.sum(F * dq), rel=1e-10)   # linear potentials
