"""Discretization of the yarns: segment tables, Gauss quadrature with its basis tables, and the mass matrix.

Yarn y has n_y control points and n_y - 3 spline segments; all segments of all yarns are stacked, and every
per-segment quantity is an array over (segment, Gauss point), so energies, forces and Jacobians are evaluated for all
segments at once. Positions q are (N, 3) arrays in m.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from knit_spline import SplineBasis, catmull_rom, uniform_bspline

from .assembly import BlockAssembler, scatter_points
from .errors import ModelError
from .material import Yarn


def gauss_legendre01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    return 0.5 * (x + 1.0), 0.5 * w


def yarn_basis(yarn: Yarn) -> SplineBasis:
    return catmull_rom(yarn.tension) if yarn.basis == "catmull_rom" else uniform_bspline()


class SegmentQuadrature:
    """Basis tables of every segment at n Gauss points (all arrays read-only): W0/W1/W2 (S, G, 4) weights and their
    u-derivatives, a0n (S, G) rest |p'| and dl (S, G) rest arc length of each Gauss point (m). Effects pick the number
    of points their integrand needs (stretching uses fewer than the mass matrix: no locking)."""

    def __init__(self, disc: "Discretization", n: int):
        self.n = int(n)
        if self.n < 1:
            raise ModelError(f"a quadrature needs >= 1 Gauss point, got {n}")
        self._n_points = disc.n_points
        self._ops: dict[int, tuple] = {}
        u, w = gauss_legendre01(self.n)
        self.gauss_u, self.gauss_w = u, w
        self.seg_idx = disc.seg_idx
        W0, W1, W2 = [], [], []
        for k, y in enumerate(disc.yarns):
            b = yarn_basis(y)
            ns = y.points.shape[0] - 3
            for dst, d in ((W0, 0), (W1, 1), (W2, 2)):
                dst.append(np.broadcast_to(b.weights(u, d), (ns, self.n, 4)))
        self.W0, self.W1, self.W2 = (np.ascontiguousarray(np.concatenate(a)) for a in (W0, W1, W2))
        self.W12 = np.ascontiguousarray(np.concatenate([self.W1, self.W2], axis=1))
        a0 = self.tangent(disc.rest_q)
        self.a0 = a0
        self.a0n = np.linalg.norm(a0, axis=-1)
        scale = 1e-12 * max(1.0, float(np.abs(disc.rest_q).max()))
        if np.any(self.a0n <= scale):
            s, g = np.argwhere(self.a0n <= scale)[0]
            raise ModelError(f"degenerate rest tangent (zero length) in segment {s} (yarn {disc.seg_yarn[s]}),"
                             f" Gauss point {g}")
        self.dl = self.a0n * w
        for name in ("W0", "W1", "W2", "W12", "a0", "a0n", "dl"):
            getattr(self, name).setflags(write=False)

    @staticmethod
    def of(disc: "Discretization", n: int) -> "SegmentQuadrature":
        n = int(n)
        if n not in disc._quads:
            disc._quads[n] = SegmentQuadrature(disc, n)
        return disc._quads[n]

    def _operator(self, W):
        """(B, B^T) for one of this quadrature's weight tables W (S, G', 4): B (S G', N) sparse maps positions to
        the per-Gauss-point vectors, built once (a batched (S,G,4)@(S,4,3) matmul plus the fancy-index copy cost
        ~10x more per call than one sparse product with three columns)."""
        op = self._ops.get(id(W))
        if op is None:
            S, G, _ = W.shape
            # four entries per row (a segment's control points), laid out directly: no COO sort
            cols = np.broadcast_to(self.seg_idx[:, None, :], W.shape).reshape(-1)
            B = sp.csr_matrix((W.reshape(-1), cols, np.arange(0, 4 * S * G + 1, 4)), shape=(S * G, self._n_points))
            op = self._ops[id(W)] = (B, B.T.tocsr(), W)      # W kept: its id stays valid
        return op

    def _own(self, W) -> bool:
        return any(W is t for t in (self.W0, self.W1, self.W2, self.W12))

    def _gather(self, q, W):
        if not self._own(W):
            return np.matmul(W, q[self.seg_idx])
        B = self._operator(W)[0]
        return (B @ q).reshape(W.shape[0], W.shape[1], q.shape[-1])

    def position(self, q):
        return self._gather(q, self.W0)

    def tangent(self, q):
        return self._gather(q, self.W1)

    def second(self, q):
        return self._gather(q, self.W2)

    def scatter(self, Wt: np.ndarray, g: np.ndarray, n_points: int) -> np.ndarray:
        """Generalized force from per-Gauss-point vectors: sum_g W[s,g,k] g[s,g,:] scattered to (N, 3)."""
        if self._own(Wt) and n_points == self._n_points:
            return self._operator(Wt)[1] @ g.reshape(-1, 3)
        return scatter_points(self.seg_idx, np.matmul(np.swapaxes(Wt, 1, 2), g), n_points)


class Discretization:
    """Segment tables of all yarns, from the rest state (all arrays read-only after build).

    seg_idx (S, 4) global control points of each segment, seg_yarn (S,) its yarn; the default quadrature (n_gauss
    points, the mass matrix's) is exposed as W0/W1/W2, a0, a0n, dl (see SegmentQuadrature)."""

    def __init__(self, yarns: Sequence[Yarn], n_gauss: int = 4):
        if len(yarns) == 0:
            raise ModelError("a model needs at least one yarn")
        self.yarns = tuple(yarns)
        self.n_gauss = int(n_gauss)
        sizes = np.array([y.points.shape[0] for y in yarns])
        self.yarn_offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.n_points = int(self.yarn_offsets[-1])
        self.rest_q = np.vstack([y.points for y in yarns])
        ns = sizes - 3
        starts = np.repeat(self.yarn_offsets[:-1], ns) + (np.arange(ns.sum()) - np.repeat(np.cumsum(ns) - ns, ns))
        self.seg_idx = starts[:, None] + np.arange(4)
        self.seg_yarn = np.repeat(np.arange(len(yarns)), ns)
        self.n_segments = self.seg_idx.shape[0]
        for name in ("rest_q", "seg_idx", "seg_yarn", "yarn_offsets"):
            getattr(self, name).setflags(write=False)
        self._quads: dict[int, SegmentQuadrature] = {}
        self.quad = SegmentQuadrature.of(self, self.n_gauss)
        qd = self.quad
        self.gauss_u, self.gauss_w = qd.gauss_u, qd.gauss_w
        self.W0, self.W1, self.W2, self.W12 = qd.W0, qd.W1, qd.W2, qd.W12
        self.a0, self.a0n, self.dl = qd.a0, qd.a0n, qd.dl

    def position(self, q):
        return self.quad.position(q)

    def tangent(self, q):
        return self.quad.tangent(q)

    def second(self, q):
        return self.quad.second(q)

    def _gather(self, q, W):
        return self.quad._gather(q, W)

    def scatter(self, Wt: np.ndarray, g: np.ndarray) -> np.ndarray:
        return self.quad.scatter(Wt, g, self.n_points)

    def yarn_of_point(self) -> np.ndarray:
        return np.repeat(np.arange(len(self.yarns)), np.diff(self.yarn_offsets))

    def segment_assembler(self):
        """The sparse pattern of 4-point segment Hessian blocks (3N x 3N), analysed once and shared by every
        segment energy (stretching, bending, damping)."""
        if getattr(self, "_seg_asm", None) is None:
            self._seg_asm = BlockAssembler.dense_blocks(self.seg_idx, self.n_points)
        return self._seg_asm


class MassMatrix:
    """Consistent mass matrix M_il = sum_j int rho_j(u) b_l b_i du (kg), rho_j(u) = lambda |p0'(u)| the density per
    unit PARAMETER (constant in time, so M is constant). Gauss quadrature over all segments at once.
    Stored as one symmetric banded matrix (bandwidth 3: yarns are concatenated, segments never cross yarns),
    Cholesky-factored once; the same factor serves x, y and z. Never lumped (the end row sums are negative)."""

    def __init__(self, disc: Discretization, weight_per_segment: np.ndarray):
        N = disc.n_points
        # element matrices (S, 4, 4): sum_g w_s dl_sg W0[k] W0[l]
        Me = np.einsum("sg,sgk,sgl->skl", weight_per_segment[:, None] * disc.dl, disc.W0, disc.W0)
        self.element = Me
        k, l = np.triu_indices(4)
        i = disc.seg_idx[:, k]
        j = disc.seg_idx[:, l]
        ab = np.bincount(((3 + i - j) * N + j).ravel(), weights=Me[:, k, l].ravel(), minlength=4 * N)
        self.banded = ab.reshape(4, N)
        rows = np.broadcast_to(disc.seg_idx[:, :, None], Me.shape).ravel()
        cols = np.broadcast_to(disc.seg_idx[:, None, :], Me.shape).ravel()
        self.csr = sp.csr_matrix((Me.ravel(), (rows, cols)), shape=(N, N))
        self.csr.sum_duplicates()
        try:
            self.chol = sla.cholesky_banded(self.banded, lower=False)
        except np.linalg.LinAlgError as exc:
            raise ModelError(f"mass matrix is not positive definite: {exc}") from None
        self.row_sum = np.asarray(self.csr.sum(axis=1)).ravel()   # kg, exact gravity weights (sum_i b_i = 1)
        self.total = float(self.row_sum.sum())

    def solve(self, b: np.ndarray) -> np.ndarray:
        """M^-1 b for b of shape (N,) or (N, 3): one banded factor, three right-hand sides."""
        return sla.cho_solve_banded((self.chol, False), b, check_finite=False)

    def dot(self, x: np.ndarray) -> np.ndarray:
        return self.csr @ x

    def kron3(self) -> sp.csr_matrix:
        """M (x) I3 in interleaved DoF ordering (3*i + axis)."""
        return sp.kron(self.csr, sp.identity(3), format="csr")
