"""knit bench linalg: sparse direct solvers on the engine's own step matrix -- factorization time, solve time,
accuracy.

The matrix is the implicit step's [[M + h_e^2 H, s G^T], [s G, 0]] of the scene at its rest state (BDF2
h_e = 2dt/3), H the PSD Gauss-Newton Hessian the solver factors. --drop bending removes an effect (a
stiffness-deficient J: the case where full partial pivoting fills in without bound). Candidates that are not
project dependencies are measured only when installed (qdldl, cholespy); the engine's own (SuperLU) always is.
Accuracy: relative residual |A x - b| / |b| of a random right-hand side (1 = useless). The chosen form eliminates
the constraints (knit_sim.elimination) and factors the smaller SPD matrix T^T J T; its residual is that system's.
"""
from __future__ import annotations

import importlib
import time

import numpy as np

from . import common
from .common import fmt


def optional(name: str):
    """A candidate solver library when installed, else None (not a dependency of the project)."""
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def kkt(scene_name, drop, size):
    from knit_sim.effects import StepContext
    from knit_sim.scene import load_scene
    scene = load_scene(scene_name)
    fields = common.pattern_fields(scene, size)
    r = common.runner(common.scene_with(scene, drop=[drop] if drop else ()), fields)
    m = r.model
    q = m.disc.rest_q
    h_e = 2.0 / 3.0 * r.sim.dt
    H = m.hessian(q, StepContext.implicit_step(0.0, q, h_e, m.aux_of(m.initial_state())), psd=True)
    J = (m.mass.kron3() + h_e * h_e * H).tocsc()
    return J, m.G, m.G3, float(np.median(np.abs(J.diagonal())))


def timed(f):
    t0 = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t0


def solvers(J, G, G3, s, drop, progress):
    """Rows (solver, factor s, solve s, residual, note) for each candidate."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    from knit_sim.elimination import build
    n, k = J.shape[0], G3.shape[0]
    A = sp.bmat([[J, s * G3.T], [s * G3, None]], format="csc")
    Aq = sp.bmat([[J, s * G3.T], [s * G3, -1e-10 * s * sp.identity(k)]], format="csc")   # quasi-definite
    b = np.random.default_rng(0).random(n + k)
    rows = []

    def report(name, factor_s, solve_s, x, M=A, rhs=b, note=""):
        res = np.linalg.norm(M @ x - rhs) / np.linalg.norm(rhs)
        rows.append((name, fmt(factor_s), fmt(1e3 * solve_s), f"{res:.1e}", note))
        progress(f"{name}: factor {factor_s:.3f} s, solve {1e3 * solve_s:.2f} ms, residual {res:.1e} {note}")

    for thr in (0.1, 1.0):
        if thr == 1.0 and drop:
            rows.append((f"SuperLU COLAMD, pivot threshold {thr}", "—", "—", "—", "not run without a stiffness: "
                         "full partial pivoting fills in without bound there"))
            continue
        lu, tf = timed(lambda: spla.splu(A, permc_spec="COLAMD", diag_pivot_thresh=thr))
        x, ts = timed(lambda: lu.solve(b))
        report(f"SuperLU COLAMD on the KKT matrix, pivot threshold {thr}" +
               (" (the fallback without elimination)" if thr == 0.1 else ""), tf, ts, x,
               note=f"nnz(L+U) {lu.L.nnz + lu.U.nnz}")
    e, tb = timed(lambda: build(G))
    if e is None:
        rows.append(("constraints eliminated", "—", "—", "—", "this G allows no elimination"))
    else:
        Jr, tr = timed(lambda: e.reduce(J))
        lu, tf = timed(lambda: spla.splu(Jr, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                                         options={"SymmetricMode": True}))
        br = np.random.default_rng(1).random(Jr.shape[0])
        x, ts = timed(lambda: lu.solve(br))
        report("constraints eliminated, SPD T^T J T, MMD (the engine's choice)", tr + tf, ts, x, M=Jr, rhs=br,
               note=f"nnz(L+U) {lu.L.nnz + lu.U.nnz}, {Jr.shape[0]} rows, elimination built in {tb:.3f} s")
    lu, tf = timed(lambda: spla.splu(Aq, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                     options={"SymmetricMode": True}))
    x, ts = timed(lambda: lu.solve(b))
    report("SuperLU symmetric mode, no pivoting (LDL^T-like)", tf, ts, x)
    qdldl = optional("qdldl")
    if qdldl is not None:
        S, tf = timed(lambda: qdldl.Solver(Aq))
        _, tu = timed(lambda: S.update(Aq))
        x, ts = timed(lambda: S.solve(b))
        report("qdldl (AMD once; numeric update)", tf, ts, x, note=f"numeric refactor {tu:.3f} s")
    else:
        rows.append(("qdldl", "—", "—", "—", "not installed"))
    cholespy = optional("cholespy")
    if cholespy is not None:
        P = (J + 1e4 * s * (G3.T @ G3)).tocoo()            # SPD penalty form: constraints only to ~|lambda|/rho
        C, tf = timed(lambda: cholespy.CholeskySolverD(n, P.row.astype(np.int32), P.col.astype(np.int32),
                                                       P.data, cholespy.MatrixType.COO))
        xx = np.zeros(n)
        _, ts = timed(lambda: C.solve(b[:n].copy(), xx))
        report("CHOLMOD via cholespy, SPD penalty form J+rho G^T G", tf, ts, xx, M=P.tocsr(), rhs=b[:n],
               note="constraints inexact")
    else:
        rows.append(("CHOLMOD via cholespy", "—", "—", "—", "not installed"))
    return rows


def add_arguments(p):
    p.add_argument("--scene", default="hanging_swatch", help="shipped scene (default hanging_swatch)")
    p.add_argument("--size", type=int, default=None, help="an n x n jersey in place of the scene's pattern "
                   "(default: its own; --quick 5)")
    p.add_argument("--drop", default="", help="leave this effect out of the scene (e.g. bending)")


def run(args, argv) -> int:
    size = args.size or (5 if args.quick else None)
    rep = common.Report("linalg", args.out, argv)
    label = args.scene + (f" ({size}x{size} jersey)" if size else "") + (f" without {args.drop}" if args.drop else "")
    rep.progress(f"{label}: the step matrix at the rest state")
    J, G, G3, s = kkt(args.scene, args.drop, size)
    n, k = J.shape[0], G3.shape[0]
    rep.progress(f"KKT {n} + {k} rows, nnz(J) {J.nnz}")
    rows = solvers(J, G, G3, s, args.drop, rep.progress)
    rep.section(f"## {label}\n\nKKT matrix: {n} + {k} rows, nnz(J) {J.nnz}; right-hand side random.\n\n" +
                rep.table(["solver", "factor (s)", "one solve (ms)", "relative residual", "note"], rows))
    rep.finish()
    return 0
