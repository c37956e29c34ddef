"""Generalized forces and Jacobians of every effect against central finite differences."""
import numpy as np
import pytest

from knit_sim import Material, Model, StepContext, Yarn

GAUSS_NEWTON = {"name": "bending", "hessian": "gauss_newton"}   # the PSD iteration matrix (the default is exact)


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


@pytest.mark.parametrize("basis", ["catmull_rom", "uniform_bspline"])
@pytest.mark.parametrize("pointwise", [None, 0.0, 0.3, 1.0])
def test_stretching_gradient_and_hessian(basis, pointwise):
    spec = "stretching" if pointwise is None else {"name": "stretching", "pointwise": pointwise}
    m, q, _ = curved_model([spec], basis)
    fd_check(m, q, StepContext.explicit(0.0, np.zeros_like(q)))


def fd_gradient(m, q, ctx, eps=1e-7):
    g = np.zeros(q.size)
    for k in range(q.size):
        dq = np.zeros(q.size); dq[k] = eps
        dq = dq.reshape(q.shape)
        g[k] = (m.evaluate(q + dq, ctx)[0] - m.evaluate(q - dq, ctx)[0]) / (2 * eps)
    return g


def fd_hessian(m, q, ctx, eps=1e-7):
    H = np.zeros((q.size, q.size))
    for k in range(q.size):
        dq = np.zeros(q.size); dq[k] = eps
        dq = dq.reshape(q.shape)
        H[:, k] = -(m.evaluate(q + dq, ctx)[1] - m.evaluate(q - dq, ctx)[1]).ravel() / (2 * eps)
    return H


@pytest.mark.parametrize("basis", ["catmull_rom", "uniform_bspline"])
def test_bending_gradient_with_a_carried_frame_and_exact_hessian_at_rest(basis):
    m, q, rng = curved_model([GAUSS_NEWTON], basis)
    b = m.effects[0]
    # a frame carried from another configuration: the energy is a smooth function of q for any frame
    aux = {"bending": b.init_aux(m.disc.rest_q + 3e-4 * rng.standard_normal(q.shape))}
    ctx = StepContext.explicit(0.0, np.zeros_like(q), aux)
    g = -m.evaluate(q, ctx)[1].ravel()
    assert np.abs(g - fd_gradient(m, q, ctx)).max() <= 1e-6 * np.abs(g).max()
    # Gauss-Newton Hessian: exact where the residual vanishes (the rest state with its own frame) ...
    q0 = m.disc.rest_q.copy()
    ctx0 = StepContext.explicit(0.0, np.zeros_like(q0), {"bending": b.rest_aux()})
    H0 = m.hessian(q0, ctx0).toarray()
    assert np.abs(H0 - fd_hessian(m, q0, ctx0)).max() <= 1e-5 * np.abs(H0).max()
    # ... and positive semi-definite everywhere
    H = m.hessian(q, ctx).toarray()
    assert np.linalg.eigvalsh(H).min() >= -1e-10 * np.abs(H).max()
    assert np.abs(H - H.T).max() <= 1e-12 * np.abs(H).max()


@pytest.mark.parametrize("basis", ["catmull_rom", "uniform_bspline"])
def test_exact_bending_hessian_matches_finite_differences_away_from_rest(basis):
    """hessian: exact is the whole second derivative with a carried frame, where Gauss-Newton's is not; its strict
    projection (the solver's fallback 2) is Gauss-Newton's again, PSD."""
    m, q, rng = curved_model([{"name": "bending", "hessian": "exact"}], basis)
    gn, _, _ = curved_model([GAUSS_NEWTON], basis)
    b = m.effects[0]
    aux = {"bending": b.init_aux(m.disc.rest_q + 3e-4 * rng.standard_normal(q.shape))}
    ctx = StepContext.explicit(0.0, np.zeros_like(q), aux)
    fd_check(m, q, ctx)
    H_gn = gn.hessian(q, ctx).toarray()
    H = m.hessian(q, ctx).toarray()
    assert np.abs(H - H_gn).max() > 1e-2 * np.abs(H).max()          # the residual term is there
    assert np.abs(m.hessian(q, ctx, psd="strict").toarray() - H_gn).max() <= 1e-12 * np.abs(H_gn).max()


@pytest.mark.parametrize("offset", [1e-4, 1e-6, 0.0])
def test_exact_bending_hessian_is_exact_and_bounded_through_straight_yarn(offset):
    rest, q = _three_point_stencil(offset)
    m = Model([Yarn(rest, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), [{"name": "bending", "hessian": "exact"}])
    ctx = StepContext.explicit(0.0, np.zeros_like(q), {"bending": m.effects[0].init_aux(q)})
    H = m.hessian(q, ctx).toarray()
    H_fd = fd_hessian(m, q, ctx, eps=1e-9)
    assert np.abs(H - H_fd).max() <= 1e-4 * np.abs(H).max()
    assert np.abs(H).max() < 1e9                                      # no 1/offset growth


def _three_point_stencil(offset, turn=0.5, h=1e-3):
    """A curved rest yarn (turning angle `turn` per segment) and the same yarn pulled straight but for `offset` m."""
    ang = turn * np.arange(7)
    rest = np.cumsum(h * np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1), axis=0)
    straight = np.stack([h * np.arange(7), np.zeros(7), np.zeros(7)], 1)
    straight[3, 1] += offset
    return rest, straight


@pytest.mark.parametrize("offset", [1e-4, 1e-6, 1e-8, 0.0, -1e-8])
def test_bending_is_smooth_through_straight_and_inflected_yarn(offset):
    """The unsigned-curvature energy had a cusp here (Hessian eigenvalue -2e11 at 1e-8 m from straight); the
    curvature-vector energy has a gradient that matches finite differences and a bounded PSD Hessian."""
    rest, q = _three_point_stencil(offset)
    m = Model([Yarn(rest, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), [GAUSS_NEWTON])
    ctx = StepContext.explicit(0.0, np.zeros_like(q), {"bending": m.effects[0].init_aux(q)})
    g = -m.evaluate(q, ctx)[1].ravel()
    assert np.abs(g - fd_gradient(m, q, ctx, eps=1e-9)).max() <= 1e-5 * np.abs(g).max()
    ev = np.linalg.eigvalsh(m.hessian(q, ctx).toarray())
    assert ev.min() >= -1e-9 * ev.max()
    assert ev.max() < 1e9                      # bounded: no 1/offset growth
    q2 = q.copy(); q2[3, 1] += 1e-9            # and the force is continuous across straight
    g2 = -m.evaluate(q2, ctx)[1].ravel()
    assert np.abs(g2 - g).max() <= 1e-3 * np.abs(g).max()


def test_bending_straight_rest_is_smooth():
    pts = np.stack([np.linspace(0, 0.01, 8), np.zeros(8), np.zeros(8)], 1)
    m = Model([Yarn(pts, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), ["bending"])
    assert np.all(m.effects[0].k0n == 0.0)
    q = pts + 1e-4 * np.random.default_rng(1).standard_normal(pts.shape)
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    g = -m.evaluate(q, ctx)[1].ravel()
    assert np.abs(g - fd_gradient(m, q, ctx)).max() <= 1e-6 * np.abs(g).max()


def test_bending_frame_follows_rigid_motions_that_spin_no_tangent():
    """A planar loop turned 1.1 rad in its own plane in 20 steps, and moved: its tangents turn about the plane's
    normal, parallel transport follows exactly, so the moved loop stores no bending energy (a twist-free rotation)."""
    s = np.linspace(0, 1.5, 12)
    pts = np.stack([0.02 * np.cos(3 * s), 0.02 * np.sin(3 * s), 0 * s], 1)
    m = Model([Yarn(pts, 0.5, 5e-4, 1e-4)], Material(EA=50.0, EI=2e-5), ["bending"])
    b = m.effects[0]
    q0 = m.disc.rest_q

    def rz(th):
        c, s_ = np.cos(th), np.sin(th)
        return np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    aux, q = b.rest_aux(), q0
    for k in range(1, 21):
        qk = q0 @ rz(1.1 * k / 20).T + 0.3
        aux, q = b.update_aux(aux, q, qk, 0.01), qk
    assert b.energy(q, 0.0, aux) < 1e-12 * b.energy(1.01 * q0, 0.0, b.rest_aux())


