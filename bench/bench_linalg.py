"""Sparse direct solvers on the DMS engine's own KKT matrices: factorization time, solve time, accuracy.

Usage: tools/run.sh python bench/bench_linalg.py [--scene hanging_swatch] [--drop EFFECT]
The matrix is the implicit step's [[M + h_e^2 H, s G^T], [s G, 0]] of the scene at its rest state (BDF2 h_e = 2dt/3),
H the PSD Gauss-Newton Hessian the solver factors. --drop bending removes an effect (a stiffness-deficient J: the
case where full partial pivoting fills in without bound). Candidates that are not project dependencies are measured
only when installed (pip install qdldl==0.1.9.post1 cholespy==2.2.0); the chosen one (SuperLU) always is.
Accuracy: relative residual |A x - b| / |b| of a random right-hand side (1 = useless). The chosen form eliminates
the constraints (knit_sim.elimination) and factors the smaller SPD matrix T^T J T; its residual is that system's.
"""
import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import yaml

import knit_geometry as kg
import knit_topology as kt
from knit_sim.effects import StepContext
from knit_sim.elimination import build
from knit_sim.runner import SimRunner
from knit_sim.scene import load_scene, parse_scene


def kkt(scene_name, drop):
    base = load_scene(scene_name)
    doc = yaml.safe_load(open(base.source))
    doc["effects"] = [e for e in doc["effects"] if (e if isinstance(e, str) else next(iter(e))) != drop]
    r = SimRunner(parse_scene(yaml.safe_dump(doc)))
    r.load_rest(kg.to_fields(kg.build_rest_state(kt.load_named(base.pattern["tying"]),
                                                 kg.GeometryParams(**base.geometry))))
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="hanging_swatch")
    ap.add_argument("--drop", default="", help="leave this effect out of the scene")
    args = ap.parse_args()
    J, G, G3, s = kkt(args.scene, args.drop)
    n, k = J.shape[0], G3.shape[0]
    A = sp.bmat([[J, s * G3.T], [s * G3, None]], format="csc")
    Aq = sp.bmat([[J, s * G3.T], [s * G3, -1e-10 * s * sp.identity(k)]], format="csc")   # quasi-definite
    b = np.random.default_rng(0).random(n + k)
    print(f"{args.scene}{' without ' + args.drop if args.drop else ''}: KKT {n} + {k} rows, nnz(J) {J.nnz}")
    rows = []

    def report(name, factor_s, solve_s, x, M=A, rhs=b, extra=""):
        res = np.linalg.norm(M @ x - rhs) / np.linalg.norm(rhs)
        rows.append((name, factor_s, solve_s, res))
        print(f"  {name:44s} factor {factor_s:7.3f} s  solve {1e3 * solve_s:7.2f} ms  residual {res:.1e} {extra}",
              flush=True)

    for thr in (0.1, 1.0):
        if thr == 1.0 and args.drop:
            print("  SuperLU COLAMD, threshold 1.0: skipped without a stiffness (measured: > 60 s, fill-in)")
            continue
        lu, tf = timed(lambda: spla.splu(A, permc_spec="COLAMD", diag_pivot_thresh=thr))
        x, ts = timed(lambda: lu.solve(b))
        report(f"SuperLU COLAMD, pivot threshold {thr}" + (" (chosen without elimination)" if thr == 0.1 else ""),
               tf, ts, x,
               extra=f"nnz(L+U) {lu.L.nnz + lu.U.nnz}")
    e, tb = timed(lambda: build(G))
    if e is None:
        print("  constraints eliminated: this G allows no elimination")
    else:
        Jr, tr = timed(lambda: e.reduce(J))
        lu, tf = timed(lambda: spla.splu(Jr, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                                         options={"SymmetricMode": True}))
        br = np.random.default_rng(1).random(Jr.shape[0])
        x, ts = timed(lambda: lu.solve(br))
        report("constraints eliminated, SPD T^T J T, MMD (chosen)", tr + tf, ts, x, M=Jr, rhs=br,
               extra=f"nnz(L+U) {lu.L.nnz + lu.U.nnz}, {Jr.shape[0]} rows, elimination built in {tb:.3f} s")
    lu, tf = timed(lambda: spla.splu(Aq, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                     options={"SymmetricMode": True}))
    x, ts = timed(lambda: lu.solve(b))
    report("SuperLU symmetric mode, no pivoting (LDL^T-like)", tf, ts, x)
    try:
        import qdldl
        S, tf = timed(lambda: qdldl.Solver(Aq))
        _, tu = timed(lambda: S.update(Aq))
        x, ts = timed(lambda: S.solve(b))
        report("qdldl (AMD once; numeric update)", tf, ts, x, extra=f"numeric refactor {tu:.3f} s")
    except ImportError:
        print("  qdldl: not installed")
    try:
        from cholespy import CholeskySolverD, MatrixType
        P = (J + 1e4 * s * (G3.T @ G3)).tocoo()            # SPD penalty form: constraints only to ~|lambda|/rho
        C, tf = timed(lambda: CholeskySolverD(n, P.row.astype(np.int32), P.col.astype(np.int32), P.data,
                                              MatrixType.COO))
        xx = np.zeros(n)
        _, ts = timed(lambda: C.solve(b[:n].copy(), xx))
        report("CHOLMOD via cholespy, SPD penalty form J+rho G^T G", tf, ts, xx, M=P.tocsr(), rhs=b[:n],
               extra="(constraints inexact)")
    except ImportError:
        print("  cholespy: not installed")


if __name__ == "__main__":
    main()
