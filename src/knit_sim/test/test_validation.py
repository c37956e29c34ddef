"""Physical validation of the DMS engine with stated tolerances (small systems: the whole file runs in seconds)."""
import numpy as np
import pytest
import scipy.linalg as sla

from knit_sim import (IntegratorOptions, Material, Model, SimulationError, Simulator, State, StepContext, Yarn,
                      step)

G = 9.81


def straight(n, L0=1.0, tension=0.5):
    """n control points, the spline spans q1..q_{n-2} = [0, L0] on the x axis (uniform spacing)."""
    dx = L0 / (n - 3)
    x = (np.arange(n) - 1) * dx
    return np.stack([x, np.zeros(n), np.zeros(n)], 1)


def test_total_mass_is_lambda_L_for_a_curved_yarn():
    s = np.linspace(0, 2 * np.pi, 25)
    pts = np.stack([0.01 * np.cos(s), 0.01 * np.sin(s), 0.002 * s], 1)
    lam = 2e-4
    m = Model([Yarn(pts, 0.5, 1e-4, lam)], Material(EA=1.0, EI=1e-6), [])
    from knit_spline import catmull_rom
    dense = catmull_rom(0.5).sample(pts, 4000)
    L = np.sum(np.linalg.norm(np.diff(dense, axis=0), axis=1))
    assert m.mass.total == pytest.approx(lam * L, rel=1e-6)
    # consistent, not lumped: the end row sums are negative, and M is positive definite
    assert m.mass.row_sum[0] < 0
    assert np.all(np.linalg.eigvalsh(m.mass.csr.toarray()) > 0)


@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler", "bdf2", "implicit_midpoint"])
def test_free_fall_equals_g(integrator):
    pts = straight(12)
    pts[:, 1] = 0.1 * np.sin(pts[:, 0] * 5)
    m = Model([Yarn(pts, 0.4, 1e-3, 0.01)], Material(EA=10.0, EI=1e-3),
              ["gravity", "stretching", "bending"], integrator)
    weight = Model([Yarn(pts, 0.4, 1e-3, 0.01)], Material(EA=10.0, EI=1e-3), ["gravity"], integrator)
    acc = weight.mass.solve(weight.force(pts, np.zeros_like(pts)))
    assert np.abs(acc - [0, 0, -G]).max() < 1e-12 * G      # M^-1 (M 1 g) = g to round-off
    # the elastic forces vanish at rest to round-off (~1e-17 N here), which M^-1 turns into ~1e-11 m/s^2
    acc = m.mass.solve(m.force(pts, np.zeros_like(pts)))
    assert np.abs(acc - [0, 0, -G]).max() < 1e-10 * G
    s = m.initial_state()
    for _ in range(20):
        s, info = step(m, s, 2e-4)      # within the explicit limit (~7e-4 s) for symplectic Euler
    assert np.abs(s.v - [0, 0, -G * s.t]).max() < 1e-9 * G * s.t


def transverse_frequency(n, strain=0.01):
    L0, lam, EA = 1.0, 0.01, 100.0
    pts = straight(n, L0)
    targets = pts * (1 + strain)
    ends = [0, 1, n - 2, n - 1]
    m = Model([Yarn(pts, 0.5, 1e-3, lam)], Material(EA=EA, EI=0.0),
              ["stretching", {"name": "pins", "points": ends, "targets": targets[ends]}])
    q = targets                                   # uniform stretch is the equilibrium
    F = m.force(q, np.zeros_like(q))
    assert np.abs(F[2:-2]).max() < 1e-9 * EA
    K = m.hessian(q, StepContext.explicit(0.0, q * 0)).toarray()
    free = np.arange(2, n - 2)
    Kyy = K[np.ix_(3 * free + 1, 3 * free + 1)]
    M = m.mass.csr.toarray()[np.ix_(free, free)]
    w2 = sla.eigh(Kyy, M, eigvals_only=True)[0]
    e = strain
    T = EA * ((1 + e) ** 2 - 1) / 2 * (1 + e)           # Green-Lagrange axial force (N)
    f_exact = 1 / (2 * L0 * (1 + e)) * np.sqrt(T / (lam / (1 + e)))
    return np.sqrt(w2) / (2 * np.pi), f_exact


def test_taut_yarn_fundamental_frequency_and_refinement():
    errs = []
    for n in (8, 16, 32):
        f, f_exact = transverse_frequency(n)
        errs.append(abs(f / f_exact - 1))
    assert errs[-1] < 0.01 and errs[1] < 0.01
    assert errs[0] > errs[1] > errs[2]            # converges with refinement


def test_hanging_yarn_settles_to_a_catenary():
    n, D = 24, 1.0
    x = np.linspace(0, D, n - 2)
    z = -0.3 * np.sin(np.pi * x / D)
    pts = np.stack([x, np.zeros_like(x), z], 1)
    pts = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])   # phantom end points
    lam = 0.01
    # EA moderate: a nearly inextensible string LOCKS with 4 Gauss points per segment (more stretch
    # conditions than DoFs), so compare with the catenary of the settled arc length instead
    m = Model([Yarn(pts, 0.5, 1e-3, lam)], Material(EA=1e2, EI=0.0),
              ["gravity", "stretching", {"name": "air_drag", "rate": 4.0},
               {"name": "pins", "points": [0, 1, n - 2, n - 1]}], "implicit_euler")
    sim = Simulator(m, dt=0.02)
    sim.advance(8.0)
    L = float(np.sum(np.linalg.norm(m.disc.tangent(sim.state.q), axis=-1) * m.disc.gauss_w))
    assert m.kinetic_energy(sim.state.v) < 1e-10
    # catenary of length L between (0,0) and (D,0): 2a sinh(D/2a) = L
    from scipy.optimize import brentq
    a = brentq(lambda a: 2 * a * np.sinh(D / (2 * a)) - L, 0.05, 100.0)
    xs = sim.state.q[1:-1, 0]
    zc = a * np.cosh((xs - D / 2) / a) - a * np.cosh(D / (2 * a))
    sag = -zc.min()
    assert np.abs(sim.state.q[1:-1, 2] - zc).max() < 0.01 * sag


def stiff_catenary_sag_error(stretching):
    """A stiff yarn (EA 50 N, 10 mg/m: physical strain ~1e-6) knitted as a sine arc, 30 segments, 4 Gauss points,
    settles between two pins; its sag against the inextensible catenary of its rest length (relative)."""
    from scipy.optimize import brentq
    n, D = 33, 1.0
    x = np.linspace(0, D, n - 2)
    pts = np.stack([x, np.zeros_like(x), -0.3 * np.sin(np.pi * x / D)], 1)
    pts = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
    m = Model([Yarn(pts, 0.5, 1e-3, 1e-5)], Material(EA=50.0, EI=0.0),
              ["gravity", stretching, {"name": "air_drag", "rate": 4.0},
               {"name": "pins", "points": [0, 1, n - 2, n - 1]}], "implicit_euler")
    sim = Simulator(m, dt=0.02)
    sim.advance(8.0)
    assert m.kinetic_energy(sim.state.v) < 1e-20
    L = float(np.sum(m.disc.dl))
    a = brentq(lambda a: 2 * a * np.sinh(D / (2 * a)) - L, 0.05, 100.0)
    sag = a * np.cosh(D / (2 * a)) - a
    return -float(m.disc.position(sim.state.q)[..., 2].min()) / sag - 1


def test_a_stiff_hanging_yarn_matches_the_catenary_at_the_default_law():
    """At the default discretization (4 Gauss points, 30 segments) the default, mean-strain stretching does not lock
    (measured: +0.31 %); the old law, the whole energy at every Gauss point, does (measured: +3.8 %: the yarn
    cannot bend into the catenary without spurious strains of ~1e-4)."""
    assert abs(stiff_catenary_sag_error("stretching")) < 0.005
    assert stiff_catenary_sag_error({"name": "stretching", "pointwise": 1.0}) > 0.02


def test_clamped_yarn_tip_deflection_matches_beam_theory():
    n, L, EI = 34, 0.2, 1e-4
    pts = straight(n, L)
    F = 1e-6 * 3 * EI / L ** 3 * L               # tip deflection ~1e-6 L: linear regime
    m = Model([Yarn(pts, 0.5, 1e-3, 1e-3)], Material(EA=1e3, EI=EI),
              ["stretching", "bending", {"name": "pins", "clamp": [1]},
               {"name": "load", "points": [n - 2], "force": [0, 0, -F]}], "implicit_euler",
              IntegratorOptions(rtol=0.0, atol=1e-15))
    s = m.initial_state()
    for _ in range(3):                            # huge dt: implicit Euler becomes a static Newton solve
        s, info = step(m, State(s.q, 0 * s.v, 0.0), 1e6)
        assert info.ok
    delta = -s.q[n - 2, 2]
    assert delta == pytest.approx(F * L ** 3 / (3 * EI), rel=0.01)


def swinging(integrator, tol=1e-13, n=8):
    pts = straight(n, 0.5)
    m = Model([Yarn(pts, 0.5, 1e-3, 0.01)], Material(EA=2.0, EI=2e-4),
              ["gravity", "stretching", "bending", {"name": "pins", "points": [0, 1]}], integrator,
              IntegratorOptions(rtol=0.0, atol=tol))
    return m


def test_a_free_end_of_mean_strain_yarn_keeps_newton_converging():
    """With one mean strain in its last segment the free phantom end point was a near-zero-energy mode: this yarn's
    Newton stalled at step 103 (16 iterations, increments still 9e-5 m). Two mean strains there hold it."""
    m = Model([Yarn(straight(8, 0.5), 0.5, 1e-3, 0.01)], Material(EA=2.0, EI=2e-4),
              ["gravity", {"name": "stretching", "pointwise": 0.003}, "bending", {"name": "pins", "points": [0, 1]}],
              "implicit_euler", IntegratorOptions(rtol=0.0, atol=1e-12))
    s = m.initial_state()
    for _ in range(150):
        s, info = step(m, s, 0.01)
        assert info.ok, info.reason
    assert np.abs(s.q - m.disc.rest_q).max() > 0.1                 # it swung


def omega_max(m):
    q = m.disc.rest_q
    K = m.hessian(q, StepContext.explicit(0.0, q * 0)).toarray()
    free = np.setdiff1d(np.arange(q.size), [0, 1, 2, 3, 4, 5])
    M3 = np.kron(m.mass.csr.toarray(), np.eye(3))
    return np.sqrt(sla.eigh(K[np.ix_(free, free)], M3[np.ix_(free, free)], eigvals_only=True)[-1])


@pytest.mark.parametrize("integrator,order", [("symplectic_euler", 1), ("implicit_euler", 1), ("bdf2", 2),
                                              ("implicit_midpoint", 2)])
def test_measured_convergence_order(integrator, order):
    m = swinging(integrator)
    h0 = 0.5 / omega_max(m)
    T = 160 * h0
    finals = []
    for k in range(3):
        h = h0 / 2 ** k
        s = m.initial_state()
        for _ in range(int(round(T / h))):
            s, info = step(m, s, h, check_energy=False)
            assert info.ok, info.reason
        finals.append(s.q)
    p = np.log2(np.abs(finals[0] - finals[1]).max() / np.abs(finals[1] - finals[2]).max())
    assert abs(p - order) < 0.25, p


def test_symplectic_energy_bounded_and_implicit_euler_never_adds_energy():
    m = swinging("symplectic_euler")
    h = 0.5 / omega_max(m)
    s = m.initial_state()
    E0 = m.total_energy(s)
    scale = m.mass.total * G * 0.5
    Emax = 0.0
    for _ in range(10000):
        s, info = step(m, s, h, check_energy=False)
    for _ in range(200):
        s, info = step(m, s, h)
        Emax = max(Emax, abs(info.total_energy - E0))
    assert Emax < 0.02 * scale and np.isfinite(s.q).all()
    mi = swinging("implicit_euler", tol=1e-12)
    s = mi.initial_state()
    E = mi.total_energy(s)
    for _ in range(150):
        s, info = step(mi, s, 0.01)
        assert info.total_energy <= E + 1e-12 * scale
        E = info.total_energy


def test_binding_residual_stays_below_1e9_over_1e4_steps():
    from knit_sim.synthetic import binding_spec, jersey_like
    yarns, b = jersey_like(rows=2, stitches=2, row_height=3e-3)
    m = Model(yarns, Material(EA=0.05, EI=1e-9), ["gravity", "stretching", "bending", binding_spec(b),
                                                    {"name": "pins", "points": [0, 1, 17, 18]}],
              "symplectic_euler")
    h = 0.5 / omega_max_dense(m)
    s = m.initial_state()
    worst = 0.0
    for k in range(10000):
        s, info = step(m, s, h, check_energy=False)
        if k % 100 == 0:
            worst = max(worst, m.constraint_residual(s.q, s.t))
    worst = max(worst, m.constraint_residual(s.q, s.t))
    assert np.abs(s.q - m.disc.rest_q).max() > 1e-6          # it moved
    assert worst < 1e-9


def omega_max_dense(m):
    q = m.disc.rest_q
    K = m.hessian(q, StepContext.explicit(0.0, q * 0)).toarray()
    M3 = np.kron(m.mass.csr.toarray(), np.eye(3))
    return np.sqrt(np.abs(sla.eigh(K, M3, eigvals_only=True)).max())


def test_step_floor_raises_with_last_good_state():
    m = swinging("implicit_euler")
    m.options.energy_jump_rtol = -1.0            # every step counts as an energy jump
    m.options.dt_min = 1e-3
    sim = Simulator(m, dt=0.01)
    with pytest.raises(SimulationError) as exc:
        sim.advance(0.05)
    assert exc.value.state.t == 0.0 and np.all(np.isfinite(exc.value.state.q))
