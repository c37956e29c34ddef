"""Vectorized scatter/assembly helpers: a fixed sparse pattern is analysed once, then every assembly is one
np.bincount (no Python loop, no scipy coo->csr sort on the hot path)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class SparseAssembler:
    """COO pattern (rows, cols) of a fixed shape, analysed once; assemble(values) -> csr_matrix."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]):
        rows = np.asarray(rows, dtype=np.int64).ravel()
        cols = np.asarray(cols, dtype=np.int64).ravel()
        self.shape = shape
        keys = rows * shape[1] + cols
        ukeys, self.inverse = np.unique(keys, return_inverse=True)
        self.nnz = ukeys.size
        urows = ukeys // shape[1]
        self.indices = (ukeys % shape[1]).astype(np.int32)
        self.indptr = np.searchsorted(urows, np.arange(shape[0] + 1)).astype(np.int32)
        self.n_entries = keys.size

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
