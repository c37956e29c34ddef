"""The iteration matrices the Newton solver factors: model.hessian(q, ctx, psd=True), per effect.

Each must be symmetric positive semi-definite at stretched, compressed and bent states (the KKT factor and the
line search rely on it), and must equal the exact Hessian (central finite differences of the force) where the
Gauss-Newton part is the whole Hessian: at rest, and in tension for the strain-based energies. The exact
Hessian being indefinite in compression shows the PSD form is doing work there."""
import numpy as np
import pytest

from knit_sim import Material, Model, StepContext, Yarn
from knit_sim.errors import ModelError
from knit_sim.synthetic import jersey_like, spring_spec


def helix_yarns():
    s = np.linspace(0, 1, 9)
    pts = np.stack([0.02 * np.cos(4 * s), 0.02 * np.sin(4 * s), 0.01 * s], 1)
    return [Yarn(pts, 0.5, 5e-4, 1e-4), Yarn(pts[::-1] + np.array([0.0, 0.0, 0.004]), 0.3, 5e-4, 2e-4)]


def scaled(q, s):
    """q stretched (s > 1) or compressed (s < 1) uniformly about its centroid, then turned: every length times s."""
    c = q.mean(axis=0)
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]])
    return c + s * (q - c) @ R.T


def bent(q, amount=2e-3):
    """q with a smooth transverse bow (lengths and curvatures change)."""
    u = np.linspace(0, np.pi, q.shape[0])
    return q + amount * np.stack([0 * u, np.sin(u), np.sin(2 * u)], 1)


def dense(m, q, ctx, psd):
    H = m.hessian(q, ctx, psd=psd)
    return np.zeros((q.size, q.size)) if H is None else H.toarray()


def fd_hessian(m, q, ctx, eps=1e-7):
    """-dF/dq by central differences of the model's generalized force."""
    H = np.zeros((q.size, q.size))
    for k in range(q.size):
        dq = np.zeros(q.size)
        dq[k] = eps
        dq = dq.reshape(q.shape)
        H[:, k] = -(m.evaluate(q + dq, ctx)[1] - m.evaluate(q - dq, ctx)[1]).ravel() / (2 * eps)
    return H


def assert_symmetric_psd(H, what):
    scale = np.abs(H).max()
    assert scale > 0, f"{what}: empty iteration matrix"
    assert np.abs(H - H.T).max() <= 1e-12 * scale, f"{what}: not symmetric"
    assert np.linalg.eigvalsh(H).min() >= -1e-9 * scale, f"{what}: not positive semi-definite"


def assert_exact(m, q, ctx, what, rtol=1e-5):
    H, H_fd = dense(m, q, ctx, psd=True), fd_hessian(m, q, ctx)
    assert np.abs(H - H_fd).max() <= rtol * np.abs(H_fd).max(), f"{what}: differs from the exact Hessian"


def indefinite(H):
    return np.linalg.eigvalsh(H).min() < -1e-6 * np.abs(H).max()


def test_stretching_matrix_is_exact_at_rest_and_in_tension_and_psd_in_compression():
    m = Model(helix_yarns(), Material(EA=50.0, EI=2e-5), ["stretching"])
    q0 = m.disc.rest_q
    ctx = StepContext.explicit(0.0, np.zeros_like(q0))
    assert_exact(m, q0, ctx, "rest")
    assert_exact(m, scaled(q0, 1.03), ctx, "stretched")
    for what, q in {"compressed": scaled(q0, 0.97), "bent": bent(q0),
                    "mixed": q0 + 1e-3 * np.random.default_rng(0).standard_normal(q0.shape)}.items():
        assert_symmetric_psd(dense(m, q, ctx, psd=True), what)
    assert indefinite(fd_hessian(m, scaled(q0, 0.97), ctx))


def test_bending_matrix_is_exact_at_rest_and_psd_when_stretched_compressed_or_bent():
    """Gauss-Newton's matrix is PSD everywhere; the default (exact) one's projection (fallback 2's) is too."""
    gn = Model(helix_yarns(), Material(EA=50.0, EI=2e-5), [{"name": "bending", "hessian": "gauss_newton"}])
    exact = Model(helix_yarns(), Material(EA=50.0, EI=2e-5), ["bending"])
    b, q0 = gn.effects[0], gn.disc.rest_q
    assert_exact(gn, q0, StepContext.explicit(0.0, np.zeros_like(q0), {"bending": b.rest_aux()}), "rest")
    for what, q in {"stretched": scaled(q0, 1.03), "compressed": scaled(q0, 0.97), "bent": bent(q0)}.items():
        ctx = StepContext.explicit(0.0, np.zeros_like(q), {"bending": b.init_aux(q)})
        assert_symmetric_psd(dense(gn, q, ctx, psd=True), what)
        assert_symmetric_psd(dense(exact, q, ctx, psd="strict"), what)


def test_orientation_spring_matrix_is_exact_in_tension_and_psd_in_compression():
    yarns, bindings = jersey_like(3, 2)
    m = Model(yarns, Material(EA=20.0, EI=5e-8), [spring_spec(bindings)])
    q0 = m.disc.rest_q
    ctx = StepContext.explicit(0.0, np.zeros_like(q0))
    assert_exact(m, q0, ctx, "rest")
    assert_exact(m, scaled(q0, 1.05), ctx, "stretched")
    for what, q in {"compressed": scaled(q0, 0.9), "bent": bent(q0, 5e-4)}.items():
        assert_symmetric_psd(dense(m, q, ctx, psd=True), what)
    assert indefinite(fd_hessian(m, scaled(q0, 0.9), ctx))


def test_exact_orientation_springs_keep_the_compressed_term_and_fallback_2_drops_it():
    yarns, bindings = jersey_like(3, 2)
    m = Model(yarns, Material(EA=20.0, EI=5e-8), [{**spring_spec(bindings), "hessian": "exact"}])
    q = scaled(m.disc.rest_q, 0.9)
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    assert m.exact_hessian
    assert_exact(m, q, ctx, "compressed")
    assert_symmetric_psd(dense(m, q, ctx, psd="strict"), "compressed, strict")
    with pytest.raises(ModelError, match="hessian"):
        Model(yarns, Material(EA=20.0, EI=5e-8), [{**spring_spec(bindings), "hessian": "exakt"}])


def test_damping_matrix_is_exact_while_stretching_and_psd_while_compressing():
    # implicit step: the dissipation potential of eps_dot = (eps(q) - eps(alpha)) / h_e
    m = Model(helix_yarns(), Material(EA=50.0, EI=2e-5), [{"name": "damping", "relaxation_time": 1e-3}])
    q0 = m.disc.rest_q
    ctx = StepContext.implicit_step(0.0, q0, 0.01)
    assert_exact(m, scaled(q0, 1.03), ctx, "stretching")
    assert_symmetric_psd(dense(m, scaled(q0, 0.97), ctx, psd=True), "compressing")
    assert indefinite(fd_hessian(m, scaled(q0, 0.97), ctx))


def test_contact_matrix_is_psd_and_exact_along_the_contact_normal():
    # two parallel straight yarns 3 r apart at rest (no bound contact), pushed to 1.9 r: every pair of aligned
    # samples overlaps by 0.1 r along y; the sample spacing (1.33 mm) keeps other pairs apart (2 r = 1 mm)
    r, n = 5e-4, 8
    x = np.linspace(0.0, 4e-3 * (n - 1), n)
    a = np.stack([x, 0 * x, 0 * x], 1)
    m = Model([Yarn(a, 0.5, r, 1e-4), Yarn(a + [0.0, 3 * r, 0.0], 0.5, r, 1e-4)], Material(EA=50.0, EI=2e-5),
              [{"name": "contact", "stiffness": 100.0}])
    q = m.disc.rest_q.copy()
    q[n:, 1] -= 1.1 * r
    ctx = StepContext.explicit(0.0, np.zeros_like(q))
    H = dense(m, q, ctx, psd=True)
    assert_symmetric_psd(H, "in contact")
    H_fd = fd_hessian(m, q, ctx, eps=1e-9)
    for axis, exact in ((1, True), (2, False)):  # yarn B moved along the normal (y), then across it (z)
        v = np.zeros_like(q)
        v[n:, axis] = 1.0
        gn, ex = v.ravel() @ H @ v.ravel(), v.ravel() @ H_fd @ v.ravel()
        if exact:   # along the normal the Gauss-Newton term is the whole stiffness: k per overlapping pair
            assert gn > 0 and abs(gn - ex) <= 1e-4 * abs(ex)
        else:       # across it the exact stiffness is negative (-k pen/d per pair); Gauss-Newton drops it
            assert ex < 0 and abs(gn) <= 1e-9 * np.abs(H).max()
    assert np.abs(dense(m, m.disc.rest_q, ctx, psd=True)).max() == 0.0   # apart: no contact stiffness


@pytest.mark.parametrize("state", ["stretched", "compressed"])
def test_the_model_matrix_is_the_sum_of_the_effects_psd_matrices(state):
    yarns, bindings = jersey_like(3, 2)
    specs = ["stretching", "bending", spring_spec(bindings), {"name": "damping", "relaxation_time": 1e-3},
             {"name": "air_drag", "rate": 5.0}]
    m = Model(yarns, Material(EA=20.0, EI=5e-8), specs)
    q0 = m.disc.rest_q
    q = scaled(q0, 1.03 if state == "stretched" else 0.97)
    ctx = StepContext.implicit_step(0.0, q0, 0.01, {"bending": m.effects[1].init_aux(q)})
    H = dense(m, q, ctx, psd=True)
    parts = sum(e.hessian(q, ctx, psd=True).toarray() for e in m.effects)
    assert np.abs(H - parts).max() <= 1e-12 * np.abs(H).max()
    assert_symmetric_psd(H, state)
    assert indefinite(dense(m, q, ctx, psd=False)) == (state == "compressed")
