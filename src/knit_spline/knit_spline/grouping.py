"""Rows of coordinates that agree to a tolerance (numpy only): the rest state searches each distinct stitch shape
once, and an edit's new model finds the control points the old one had."""
from __future__ import annotations

import numpy as np


def same_rows(values: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Classes of the rows of values (k, m) that are equal once rounded to multiples of tol: (first (n,), the
    first row of each class in the order of their keys; inverse (k,), each row's class). One 64-bit hash per
    row sorts 6-8x faster than whole rows (800 x 72 and 6683 x 3 keys); a collision (checked) falls back to
    sorting the rows."""
    v = np.asarray(values, dtype=float)
    if not len(v):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    key = np.round(v.reshape(len(v), -1) / tol).astype(np.int64)
    weights = np.random.default_rng(20261218).integers(-2**62, 2**62, key.shape[1])  # wraps mod 2^64 by design
    _, first, inverse = np.unique(key @ weights, return_index=True, return_inverse=True)
    if not np.array_equal(key[first[inverse]], key):
        _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return first, inverse.ravel()
