"""Vectorized scatter/assembly helpers: a fixed sparse pattern is analysed once, then every assembly is one
np.bincount (no Python loop, no scipy coo->csr sort on the hot path)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class BlockAssembler:
    """A fixed pattern of 3x3 point blocks at point pairs (prow, pcol) of an (3N x 3N) matrix, analysed once;
    assemble(values (..., 3, 3), one block per pair) -> csr_matrix with sorted indices. The analysis sorts
    the point pairs, not the 9x more scalar entries, and lays each block row out directly: row 3I + a holds
    block row I's blocks in column order, 3 entries each."""

    def __init__(self, prow: np.ndarray, pcol: np.ndarray, n_points: int):
        prow = np.asarray(prow, dtype=np.int64).ravel()
        pcol = np.asarray(pcol, dtype=np.int64).ravel()
        N = int(n_points)
        self.shape = (3 * N, 3 * N)
        ukeys, binv = np.unique(prow * N + pcol, return_inverse=True)
        bi, bj = ukeys // N, ukeys % N
        bptr = np.searchsorted(bi, np.arange(N + 1))
        per_row = np.diff(bptr)                                  # blocks in each block row
        ax = np.arange(3)
        start = 9 * bptr[:-1, None] + 3 * ax[None, :] * per_row[:, None]   # where row 3I + a starts
        slot = (start[bi][:, :, None] + 3 * (np.arange(ukeys.size) - bptr[bi])[:, None, None]
                + ax[None, None, :])                             # (blocks, a, b) -> position in data
        self.nnz = 9 * ukeys.size
        self.indptr = np.append(start.ravel(), self.nnz).astype(np.int32)
        self.indices = np.empty(self.nnz, dtype=np.int32)
        self.indices[slot.ravel()] = np.broadcast_to(3 * bj[:, None, None] + ax[None, None, :], slot.shape).ravel()
        self.inverse = slot[binv].ravel()

    @classmethod
    def dense_blocks(cls, point_idx: np.ndarray, n_points: int) -> "BlockAssembler":
        """Every (k x k) pair of an element's points, for point_idx (E, k): values (E, k, k, 3, 3)."""
        p = np.asarray(point_idx, dtype=np.int64)
        shape = (p.shape[0], p.shape[1], p.shape[1])
        return cls(np.broadcast_to(p[:, :, None], shape), np.broadcast_to(p[:, None, :], shape), n_points)

    def assemble(self, values: np.ndarray) -> sp.csr_matrix:
        data = np.bincount(self.inverse, weights=np.asarray(values, dtype=float).ravel(), minlength=self.nnz)
        return sp.csr_matrix((data, self.indices.copy(), self.indptr.copy()), shape=self.shape)


def scatter_points(index: np.ndarray, values: np.ndarray, n_points: int) -> np.ndarray:
    """Sum per-entry 3-vectors values (..., 3) into (n_points, 3) at point indices index (...)."""
    idx = np.asarray(index, dtype=np.int64).ravel()
    v = np.asarray(values, dtype=float).reshape(-1, 3)
    flat = (3 * idx[:, None] + np.arange(3)).ravel()
    return np.bincount(flat, weights=v.ravel(), minlength=3 * n_points).reshape(n_points, 3)


def block_pattern(point_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """COO rows/cols in interleaved DoF space (3*i + axis) for dense (k x k) point blocks of 3x3:
    point_idx (E, k) -> rows, cols of shape (E, k, k, 3, 3)."""
    p = np.asarray(point_idx, dtype=np.int64)
    ax = np.arange(3)
    rows = 3 * p[:, :, None, None, None] + ax[None, None, None, :, None]
    cols = 3 * p[:, None, :, None, None] + ax[None, None, None, None, :]
    shape = (p.shape[0], p.shape[1], p.shape[1], 3, 3)
    return np.broadcast_to(rows, shape), np.broadcast_to(cols, shape)
