"""Elimination of the linear constraints G x = c from the implicit step's linear systems.

Every constraint row gets one point of its own (a "slave", chosen by a weighted bipartite matching that prefers
points in no other row and large coefficients); the other points ("masters") are free. With G = [G_M G_S]:

    x_S = G_S^-1 (c - G_M x_M),     i.e.   x = T x_M + E c,    T = [I; -G_S^-1 G_M],  G T = 0.

The step's KKT system [[J, G^T], [G, 0]] [dx; mu] = [-r; viol] becomes the symmetric positive definite

    (T^T J T) dy = -T^T (r + J d0),   dx = T dy + d0,   d0 = E viol,

a smaller system without the zero block, so it factors with a symmetric fill-reducing order and no pivoting
across the constraint rows. Measured on the default scene (3,260 points, 923 binding rows): 7,011 unknowns
instead of 12,549; the factor holds 4.6 M entries instead of 6.6 M, one solve takes 12.8 ms instead of 21.3 ms and
a factorization 0.48 s instead of 0.85 s (one run on the step matrix at t = 0.06 s, tests on the other core). The constraints hold to round-off whatever the
accuracy of the solve (G T = 0 by construction).

Not every G allows it (a row whose points all belong to other rows and are matched there, or a matching only
through tiny coefficients: an ill-conditioned G_S); `build` then returns None and the solver keeps the KKT form.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, min_weight_full_bipartite_matching

MIN_PIVOT = 0.01     # |g_slave| / max |g| of its row, at least: below it the slave's coordinate is ill-defined
MAX_GAIN = 1e4       # largest |entry| of G_S^-1 G_M allowed (how much a master moves a slave, per unit)
MAX_BLOCK = 2000     # rows of one coupled block of G_S, at most (inverted densely)
SHARED_COST = 3.0    # matching weight per other row a candidate slave belongs to (log units of coefficient)


@dataclass(frozen=True)
class Elimination:
    slaves: np.ndarray        # (m,) the point eliminated by each constraint row
    masters: np.ndarray       # (N - m,) the free points, in order
    T: sp.csr_matrix          # (N, N - m): x = T y for G x = 0
    T3: sp.csr_matrix         # (3N, 3(N - m)), interleaved DoFs (3 i + axis)
    T3t: sp.csr_matrix        # its transpose
    Gs_inv: sp.csr_matrix     # (m, m) G_S^-1

    @property
    def n_free(self) -> int:
        return int(self.masters.size)

    def particular(self, viol: np.ndarray, n_points: int) -> np.ndarray:
        """d0 (N, k) with G d0 = viol (m, k; k = 3, or 3 per right-hand side): only slaves move."""
        viol = np.asarray(viol, dtype=float)
        d0 = np.zeros((n_points, viol.shape[1]))
        d0[self.slaves] = self.Gs_inv @ viol
        return d0

    def reduce(self, J: sp.spmatrix) -> sp.csc_matrix:
        """T^T J T in interleaved DoFs."""
        return (self.T3t @ (J @ self.T3)).tocsc()


def build(G: sp.spmatrix) -> Elimination | None:
    """The elimination for constraint matrix G (m, N), or None where G does not allow a well-conditioned one."""
    G = sp.csr_matrix(G)
    G.eliminate_zeros()
    m, n = G.shape
    if m == 0 or m >= n:
        return None
    rows = np.repeat(np.arange(m), np.diff(G.indptr))
    mag = np.abs(G.data)
    row_max = np.zeros(m)
    np.maximum.at(row_max, rows, mag)
    if np.any(row_max == 0):
        return None
    shared = np.bincount(G.indices, minlength=n)[G.indices] - 1
    cost = -np.log(mag / row_max[rows]) + SHARED_COST * shared + 1e-3      # > 0: every entry stays a candidate
    try:
        r, c = min_weight_full_bipartite_matching(sp.csr_matrix((cost, G.indices, G.indptr), shape=G.shape))
    except ValueError:                      # no full matching: some rows share all their points
        return None
    slaves = np.empty(m, dtype=np.int64)
    slaves[r] = c
    if np.any(np.abs(np.asarray(G[np.arange(m), slaves]).ravel()) < MIN_PIVOT * row_max):
        return None
    is_slave = np.zeros(n, bool)
    is_slave[slaves] = True
    masters = np.flatnonzero(~is_slave)
    Gs_inv = _block_inverse(G[:, slaves].tocsr())
    if Gs_inv is None:
        return None
    X = (Gs_inv @ G[:, masters]).tocsr()        # G_S^-1 G_M, as sparse as G_M for binding rows (measured)
    if X.nnz:
        X.data[np.abs(X.data) < 1e-14 * np.abs(X.data).max()] = 0.0
        X.eliminate_zeros()
        if not np.all(np.isfinite(X.data)) or np.abs(X.data).max() > MAX_GAIN:
            return None
    # x = T y: master k is y[k]; slave i is -X[i] y
    Xc = X.tocoo()
    t_rows = np.concatenate([masters, slaves[Xc.row]])
    t_cols = np.concatenate([np.arange(masters.size), Xc.col])
    t_vals = np.concatenate([np.ones(masters.size), -Xc.data])
    T = sp.csr_matrix((t_vals, (t_rows, t_cols)), shape=(n, masters.size))
    T3 = sp.kron(T, sp.identity(3), format="csr")
    return Elimination(slaves, masters, T, T3, T3.T.tocsr(), Gs_inv)


def _block_inverse(Gs: sp.csr_matrix) -> sp.csr_matrix | None:
    """G_S^-1 by its independent blocks (connected rows): the slaves of most binding rows are private, so most
    blocks are 1x1 (measured on the default scene: 722 of 723; the largest holds 201 rows)."""
    m = Gs.shape[0]
    n_blocks, label = connected_components(Gs, directed=False)
    sizes = np.bincount(label, minlength=n_blocks)
    if sizes.max() > MAX_BLOCK:
        return None
    single = sizes[label] == 1
    one = np.flatnonzero(single)
    rows, cols, vals = [one], [one], [1.0 / Gs.diagonal()[one]]
    order = np.argsort(label[~single], kind="stable")
    multi = np.flatnonzero(~single)[order]
    bounds = np.flatnonzero(np.diff(label[multi])) + 1
    for idx in np.split(multi, bounds) if multi.size else ():
        try:
            inv = np.linalg.inv(Gs[idx][:, idx].toarray())
        except np.linalg.LinAlgError:
            return None
        rows.append(np.repeat(idx, idx.size))
        cols.append(np.tile(idx, idx.size))
        vals.append(inv.ravel())
    vals = np.concatenate(vals)
    if not np.all(np.isfinite(vals)):
        return None
    return sp.csr_matrix((vals, (np.concatenate(rows), np.concatenate(cols))), shape=(m, m))
