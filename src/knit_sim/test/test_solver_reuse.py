"""The Newton solver's mechanisms, each asserted on what it does: factorization reuse and refresh policy (counted),
the scale-aware stopping test, BDF2's constrained start and variable step, PSD iteration matrices."""
import numpy as np
import scipy.sparse as sp

from knit_sim import IntegratorOptions, Model, Simulator, State, StepContext, step
from knit_sim.newton import SolverData
from knit_sim.synthetic import hanging_swatch


def swatch(integrator="implicit_euler", **opt):
    m, _ = hanging_swatch(6, 6, integrator=integrator, options=IntegratorOptions(**opt))
    return m


def pulled(m, factor):
    """The swatch's rest state stretched (factor > 1) or compressed downwards from its top row, made admissible:
    released from there, the step starts far from its quasi-static solution."""
    from knit_sim.integrators import project
    q = m.disc.rest_q.copy()
    top = q[:, 2].max()
    q[:, 2] = top + factor * (q[:, 2] - top)
    q = project(m, q, m.constraint_target(0.0))
    return State(q, np.zeros_like(q), 0.0)


def test_round_off_in_dt_does_not_refactorize():
    m = swatch()
    data = SolverData(m)
    s, info = step(m, m.initial_state(), 0.01, data)
    assert info.ok, info.reason
    n0 = data.counters["factorizations"]
    for h in (0.01 * (1 - 3e-15), 0.01 * (1 + 2e-15), 0.01):     # t_end - t accumulates round-off
        s, info = step(m, s, h, data)
        assert info.ok, info.reason
    assert data.counters["factorizations"] == n0


def test_constant_dt_factors_once_and_a_new_dt_reuses_the_hessian():
    m = swatch()
    data = SolverData(m)
    s = m.initial_state()
    for _ in range(10):
        s, info = step(m, s, 0.01, data)
        assert info.ok, info.reason
        assert info.constraint_residual < 1e-12
    assert data.counters["factorizations"] == 1 and data.counters["refreshes"] == 1
    s, info = step(m, s, 0.005, data)                      # an h_e change refactors M + h_e^2 H, no reassembly
    assert info.ok and data.counters["factorizations"] == 2 and data.counters["refreshes"] == 1


def test_a_slow_contraction_refreshes_the_factor_unless_the_policy_says_never():
    runs = {}
    for policy in ("slow", "never", "always"):
        m = swatch(refresh=policy, rtol=1e-8)
        data = SolverData(m)
        _, info = step(m, pulled(m, 1.002), 0.01, data)
        runs[policy] = info, data.counters
    (slow, c_slow), (never, c_never), (always, c_always) = runs["slow"], runs["never"], runs["always"]
    # slow: the reused factor contracts too slowly here, so it is rebuilt at the iterate, and the step converges
    assert slow.ok and slow.jacobian_refreshes > 0 and c_slow["refreshes"] == 1 + slow.jacobian_refreshes
    assert c_slow["factorizations"] == c_slow["refreshes"]
    # never: the first factor is the only one, whatever the contraction
    assert c_never["refreshes"] == 1 and c_never["factorizations"] == 1 and never.jacobian_refreshes == 0
    # always: one reassembly and factorization per iteration after the first, fused one
    assert always.ok and c_always["refreshes"] == always.newton_iterations
    assert c_always["factorizations"] == c_always["refreshes"]


def test_the_factored_matrix_is_m_plus_h2_times_the_psd_hessian_at_the_step_start():
    from scipy.sparse.linalg import lsqr
    m = swatch(refresh="never")
    start, h = pulled(m, 0.998), 0.01              # compressed: the exact Hessian is not the PSD one
    data = SolverData(m)
    _, info = step(m, start, h, data)
    assert info.ok, info.reason
    ctx = StepContext.implicit_step(h, start.q, h, m.aux_of(start))   # implicit Euler's context of this step
    psd, exact = m.hessian(start.q, ctx, psd=True), m.hessian(start.q, ctx, psd=False)
    scale = np.abs(psd).max()
    assert np.abs(exact - psd).max() > 1e-6 * scale
    assert np.abs(data.H - psd).max() <= 1e-12 * scale
    # the KKT factor solves [[M + h^2 H, G^T], [G, 0]] [dx; mu] = [-r; 0] with that H
    r = np.random.default_rng(0).standard_normal(start.q.shape)
    dx = data.kkt.solve(r).ravel()
    J = m.mass.kron3() + h * h * psd
    assert np.abs(m.G3 @ dx).max() <= 1e-12 * np.abs(dx).max()
    res = J @ dx + r.ravel()                       # = G^T mu: in the range of G^T
    mu = lsqr(m.G3.T, res, atol=1e-15, btol=1e-15, iter_lim=10000)[0]
    assert np.abs(res - m.G3.T @ mu).max() <= 1e-8 * np.abs(r).max()


def test_a_settled_step_is_one_fused_iteration_one_solve_and_no_new_factor():
    m = swatch()
    sim = Simulator(m, dt=0.02)
    sim.advance(2.0)                                       # settle
    data, s = SolverData(m), sim.state
    s, info = step(m, s, 0.02, data)
    before = dict(data.counters)
    for _ in range(3):
        s, info = step(m, s, 0.02, data)
        assert info.ok and info.newton_iterations == 1, info.reason
    done = {k: data.counters[k] - before[k] for k in before}
    assert done["solves"] == 3 and done["factorizations"] == 0 and done["refreshes"] == 0


def test_the_first_solve_also_moves_the_prescribed_points_to_their_target():
    # the predictor q0 + h v0 of a fabric at rest leaves the prescribed points where they were: the fused first
    # iteration carries the constraint correction, so every step ends exactly on the moving target
    from knit_sim import Material
    from knit_sim.synthetic import binding_spec, jersey_like
    yarns, b = jersey_like(3, 3)
    n0 = yarns[0].points.shape[0]
    m = Model(yarns, Material(EA=20.0, EI=5e-8), ["stretching", "bending", binding_spec(b),
              {"name": "prescribed_motion", "points": list(range(n0)), "velocity": [0.0, 0.0, 0.05]}])
    data, s = SolverData(m), m.initial_state()
    for _ in range(3):
        solves = data.counters["solves"]
        s, info = step(m, s, 0.01, data)
        assert info.ok, info.reason
        assert info.constraint_residual < 1e-12
        assert data.counters["solves"] - solves <= info.newton_iterations + 1   # no separate projection solve
    np.testing.assert_allclose(s.q[:n0, 2] - m.disc.rest_q[:n0, 2], 3 * 0.01 * 0.05, atol=1e-12)


def test_stopping_test_is_relative_to_the_step_displacement():
    """The same motion at two scales (a sag of ~0.2 um and the same fabric 10x heavier) is
    converged to the same RELATIVE accuracy: the error against a tight solve is below a few rtol of the step."""
    for g in (9.81, 98.1):
        errs = []
        for rtol in (1e-3, 1e-8):
            m, _ = hanging_swatch(4, 4, options=IntegratorOptions(rtol=rtol))
            m.effects[0].Fg *= g / 9.81
            sim = Simulator(m, dt=0.02)
            sim.advance(0.2)
            errs.append(sim.state.q - m.disc.rest_q)
        disp = np.abs(errs[1]).max()
        assert disp > 0 and np.abs(errs[0] - errs[1]).max() < 2e-2 * disp


def test_bdf2_constrained_start_keeps_a_settled_pinned_swatch_at_rest():
    m = swatch("bdf2", rtol=1e-10)
    sim = Simulator(m, dt=0.02)
    sim.advance(2.0)                                       # settle
    settled = State(sim.state.q, np.zeros_like(sim.state.q), sim.state.t, aux=sim.state.aux)   # no history
    s, info = step(m, settled, 0.05, sim.data)
    assert info.ok, info.reason
    assert np.abs(s.q - settled.q).max() < 1e-3 * np.abs(settled.q - m.disc.rest_q).max()


def test_bdf2_variable_step_needs_no_restart_and_is_as_accurate_as_a_constant_step_run():
    runs = []
    for dts in ([0.01] * 40, [0.01] * 10 + [0.005] * 20 + [0.01] * 20, [0.0025] * 160):
        m = swatch("bdf2", rtol=1e-8)
        data = SolverData(m)
        s = m.initial_state()
        for k, h in enumerate(dts):
            s, info = step(m, s, h, data)
            assert info.ok, info.reason
            assert ("start" in info.method) == (k == 0)       # only the very first step starts BDF2
        runs.append(s.q)
    err_const, err_var = (np.abs(r - runs[2]).max() for r in runs[:2])
    assert err_var < 1.2 * err_const


def test_iteration_matrices_are_psd_where_the_energy_is_not_convex():
    """The projected stretching's matrix is PSD; the exact bending's (the default) is not, fallback 2's is."""
    m = swatch()
    q = m.disc.rest_q + 2e-4 * np.random.default_rng(3).standard_normal(m.disc.rest_q.shape)
    q[:, 0] *= 0.9                                      # compressed yarn: the exact stretching Hessian is indefinite
    ctx = StepContext.implicit_step(0.0, q, 0.01, {"bending": m.effects[2].init_aux(q)})
    exact = m.hessian(q, ctx, psd=False).toarray()
    strict = m.hessian(q, ctx, psd="strict").toarray()
    stretching = m.effects[1].hessian(q, ctx, psd=True).toarray()
    assert m.effects[1].name == "stretching" and m.effects[2].exact
    assert np.linalg.eigvalsh(exact).min() < -1e-6 * np.abs(exact).max()
    assert np.linalg.eigvalsh(strict).min() >= -1e-9 * np.abs(strict).max()
    assert np.linalg.eigvalsh(stretching).min() >= -1e-9 * np.abs(stretching).max()


def test_a_scene_shifted_by_kilometres_moves_the_same_and_a_settled_one_stays_put():
    from knit_sim import Material, Yarn
    from knit_sim.synthetic import binding_spec, jersey_like, spring_spec
    yarns, b = jersey_like(4, 4)

    def model(shift, integrator="bdf2"):
        ys = [Yarn(y.points + shift, y.tension, y.radius, y.linear_density) for y in yarns]
        return Model(ys, Material(EA=20.0, EI=5e-8),
                     ["gravity", "stretching", "bending", binding_spec(b), spring_spec(b),
                      {"name": "damping", "relaxation_time": 1e-3}, {"name": "air_drag", "rate": 5.0},
                      {"name": "pins", "points": list(range(yarns[0].points.shape[0]))}], integrator)
    motions = {}
    for shift in (0.0, 5e3):                                 # m: 5 km from the origin
        m = model(shift)
        sim = Simulator(m, dt=0.02)
        sim.advance(0.5)
        assert sim.rejections == 0
        motions[shift] = sim.state.q - m.disc.rest_q
    d0, d1 = motions[0.0], motions[5e3]
    # the same motion, up to the round-off of positions 5e3 m from the origin
    assert np.abs(d0).max() > 1e-7 and np.abs(d1 - d0).max() < 1e-3 * np.abs(d0).max()
    m = model(0.0)
    sim = Simulator(m, dt=0.02)
    sim.advance(3.0)                                         # settle
    for integrator in ("implicit_euler", "bdf2", "implicit_midpoint"):
        mi = model(0.0, integrator)
        settled = State(sim.state.q, np.zeros_like(sim.state.q), 0.0, aux=sim.state.aux)
        si = Simulator(mi, settled, dt=0.02)
        si.advance(0.2)
        assert si.rejections == 0 and np.abs(si.state.q - settled.q).max() < 1e-2 * np.abs(d0).max(), integrator


def test_projection_fallback_rescues_an_indefinite_exact_hessian_and_only_where_one_is_kept(monkeypatch):
    """Fallback 2: a fresh factor of an exact Hessian that gives no descent direction is rebuilt strictly PSD once."""
    outcomes = {}
    for exact in (True, False):
        m = swatch()
        true_hessian = m.hessian
        asked = []

        def hessian(q, ctx, psd=False, timers=None):
            asked.append(psd)
            H = true_hessian(q, ctx, psd=psd, timers=timers)
            if psd == "strict":
                return H
            return H - 1e6 * sp.identity(H.shape[0], format="csr")   # M + h^2 H negative definite: an ascent direction

        monkeypatch.setattr(m, "hessian", hessian)
        object.__setattr__(m, "exact_hessian", exact)
        data = SolverData(m)
        _, info = step(m, pulled(m, 1.002), 0.01, data)
        outcomes[exact] = info, asked
    (rescued, asked_exact), (failed, asked_projected) = outcomes[True], outcomes[False]
    assert rescued.ok, (rescued.reason, asked_exact)
    assert "strict" in asked_exact
    assert not failed.ok and failed.reason == "Newton direction is not a descent direction"
    assert "strict" not in asked_projected


def test_block_assembler_sums_duplicate_blocks_like_scipy_and_keeps_sorted_csr():
    import scipy.sparse as sp
    from knit_sim.assembly import BlockAssembler
    rng = np.random.default_rng(11)
    for N, E, k in ((1, 3, 2), (7, 40, 4), (30, 200, 3), (5, 0, 4)):
        idx = rng.integers(0, N, (E, k))
        vals = rng.normal(size=(E, k, k, 3, 3))
        A = BlockAssembler.dense_blocks(idx, N).assemble(vals)
        rows = (3 * idx[:, :, None, None, None] + np.arange(3)[:, None]).repeat(k, 2).repeat(3, 4)
        cols = np.broadcast_to(3 * idx[:, None, :, None, None] + np.arange(3), vals.shape)
        ref = sp.coo_matrix((vals.ravel(), (np.broadcast_to(rows, vals.shape).ravel(), cols.ravel())),
                            shape=(3 * N, 3 * N)).toarray()
        assert np.allclose(A.toarray(), ref, rtol=0, atol=1e-12)
        assert A.has_sorted_indices and A.shape == (3 * N, 3 * N)
        pi, pj, v = rng.integers(0, N, 60), rng.integers(0, N, 60), rng.normal(size=(60, 3, 3))
        B = BlockAssembler(pi, pj, N).assemble(v)
        ref = np.zeros((3 * N, 3 * N))
        for a, b, blk in zip(pi, pj, v):
            ref[3 * a:3 * a + 3, 3 * b:3 * b + 3] += blk
        assert np.allclose(B.toarray(), ref, rtol=0, atol=1e-12)
