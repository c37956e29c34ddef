"""Yarn-yarn contact: a penalty on spline samples closer than the sum of their radii."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from knit_spline import midpoints, segment_weights

from ..assembly import block_pattern, scatter_points
from ..discretization import yarn_basis
from ..errors import ModelError
from .base import Effect, nonneg


class Contact(Effect):
    """Yarn-yarn penalty contact on sample points of the splines: for sample pairs closer than r_a + r_b,
    E = 0.5 k (r_a + r_b - d)^2 (k in N/m). Candidate pairs from scipy.spatial.cKDTree.query_pairs each
    evaluation; pairs on the same yarn within `exclude_neighbors` segments and pairs already overlapping at
    rest (bound contacts, handled by bindings) are skipped. Hessian: Gauss-Newton k n n^T per pair.

    smoothing = delta > 0 (m) starts the law cubically: E = k pen^3 / (6 delta) below pen = delta, then quadratic
    with the same energy, force and stiffness at delta. The energy is then C2 (its Hessian does not jump when a
    pair touches), which Newton needs when many pairs come and go within a step; delta = 0 is the plain law."""

    name = "contact"

    def __init__(self, model, stiffness: float, samples_per_segment: int = 3, exclude_neighbors: int = 2,
                 smoothing: float = 0.0):
        self.model = model
        self.k = nonneg(self.name, "stiffness", stiffness)
        self.delta = nonneg(self.name, "smoothing", smoothing)
        d = model.disc
        ns = int(samples_per_segment)
        if ns < 1:
            raise ModelError("contact: samples_per_segment must be >= 1")
        W = segment_weights([yarn_basis(y) for y in d.yarns], d.seg_yarn, midpoints(ns))   # (S, ns, 4)
        self.W = W.reshape(-1, 4)
        self.sidx = np.repeat(d.seg_idx, ns, axis=0)                                   # (P, 4)
        self.sseg = np.repeat(np.arange(d.n_segments), ns)
        self.syarn = d.seg_yarn[self.sseg]
        self.srad = np.repeat(model.radius, ns)
        self.rmax = 2 * float(self.srad.max())
        self.excl = int(exclude_neighbors)
        self.N = model.n_points
        # pairs that already overlap at rest are bound contacts (held by bindings): never pushed apart
        self.n_samples = self.W.shape[0]
        self.rest_keys = np.zeros(0, np.int64)
        P, x = self._pairs(d.rest_q, use_rest=False)
        if P.size:
            dist = np.linalg.norm(x[P[:, 0]] - x[P[:, 1]], axis=1)
            P = P[dist < (1 - 1e-9) * (self.srad[P[:, 0]] + self.srad[P[:, 1]])].astype(np.int64)
            self.rest_keys = np.sort(P[:, 0] * self.n_samples + P[:, 1])

    def _samples(self, q):
        return np.einsum("pk,pkd->pd", self.W, q[self.sidx])

    def _pairs(self, q, use_rest=True):
        from scipy.spatial import cKDTree   # loaded only by a scene with contact
        x = self._samples(q)
        pr = cKDTree(x).query_pairs(self.rmax, output_type="ndarray")
        if pr.size == 0:
            return np.zeros((0, 2), int), x
        i, j = pr[:, 0], pr[:, 1]
        keep = ~((self.syarn[i] == self.syarn[j]) & (np.abs(self.sseg[i] - self.sseg[j]) <= self.excl))
        pr = pr[keep]
        if use_rest and self.rest_keys.size and pr.size:
            pr = pr[~np.isin(pr[:, 0] * self.n_samples + pr[:, 1], self.rest_keys)]
        return pr, x

    def _geometry(self, q):
        pr, x = self._pairs(q)
        if pr.size == 0:
            return pr, None, None, None
        i, j = pr[:, 0], pr[:, 1]
        dvec = x[i] - x[j]
        dist = np.linalg.norm(dvec, axis=1)
        pen = self.srad[i] + self.srad[j] - dist
        m = pen > 0
        pr, dvec, dist, pen = pr[m], dvec[m], dist[m], pen[m]
        n = dvec / np.maximum(dist, 1e-300)[:, None]
        return pr, n, pen, dist

    def _law(self, pen):
        """(energy, force magnitude, stiffness) per pair of penetration pen (m)."""
        k, d = self.k, self.delta
        if d <= 0:
            return 0.5 * k * pen ** 2, k * pen, np.full_like(pen, k)
        soft = pen < d
        e = np.where(soft, k * pen ** 3 / (6 * d), k * (0.5 * pen ** 2 - 0.5 * d * pen + d * d / 6))
        f = np.where(soft, k * pen ** 2 / (2 * d), k * (pen - 0.5 * d))
        return e, f, np.where(soft, k * pen / d, k)

    def energy(self, q, t=0.0):
        pr, n, pen, _ = self._geometry(q)
        return 0.0 if pr.size == 0 else float(np.sum(self._law(pen)[0]))

    def evaluate(self, q, ctx, F):
        pr, n, pen, _ = self._geometry(q)
        if pr.size == 0:
            return 0.0
        e, fm, _ = self._law(pen)
        f = fm[:, None] * n                                 # force on sample i (pushes apart), -f on j
        i, j = pr[:, 0], pr[:, 1]
        F += scatter_points(self.sidx[i], self.W[i][:, :, None] * f[:, None, :], self.N)
        F -= scatter_points(self.sidx[j], self.W[j][:, :, None] * f[:, None, :], self.N)
        return float(np.sum(e))

    def hessian(self, q, ctx, psd=False):
        pr, n, pen, _ = self._geometry(q)
        n3 = 3 * self.N
        if pr.size == 0:
            return None
        i, j = pr[:, 0], pr[:, 1]
        pts = np.concatenate([self.sidx[i], self.sidx[j]], axis=1)              # (P, 8)
        w = np.concatenate([self.W[i], -self.W[j]], axis=1)                      # (P, 8)
        nn = self._law(pen)[2][:, None, None] * np.einsum("pi,pj->pij", n, n)
        blocks = np.einsum("pk,pl,pij->pklij", w, w, nn)
        r, c = block_pattern(pts)
        return sp.csr_matrix((blocks.ravel(), (r.ravel(), c.ravel())), shape=(n3, n3))
