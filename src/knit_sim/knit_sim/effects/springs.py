"""Orientation springs: the rest state's springs between stitch frames (Bindings.msg spring rows)."""
from __future__ import annotations

from functools import cached_property

import numpy as np

from ..assembly import BlockAssembler, scatter_points
from ..errors import MaterialError, ModelError
from .base import Effect, check_array, rows_from_offsets, nonneg


class OrientationSprings(Effect):
    """Orientation springs: d_k = sum weight * q over spring k's rows, E = 0.5 k (|d_k| - L0_k)^2.
    Takes the Bindings.msg arrays (the binding-row arrays are accepted and ignored).
    hessian: "projected" (default: a compressed spring's negative transverse stiffness is dropped, so the matrix is
    PSD) or "exact" (kept; Newton's fallback 2 projects it where it gives no step). knit_sim.relax takes it exact."""

    name = "orientation_springs"

    def __init__(self, model, spring_offsets, spring_point_index, spring_weight, spring_rest_length,
                 spring_stiffness, stiffness_scale: float = 1.0, hessian: str = "projected", **_binding_rows):
        if hessian not in ("projected", "exact"):
            raise ModelError(f"{self.name}: hessian must be 'projected' or 'exact', got {hessian!r}")
        self.exact = hessian == "exact"
        off, idx, w, row = rows_from_offsets(self.name, spring_offsets, spring_point_index, spring_weight,
                                              model, "spring_")
        n = off.size - 1
        L0 = check_array("spring_rest_length", spring_rest_length, float, 1, self.name)
        k = check_array("spring_stiffness", spring_stiffness, float, 1, self.name)
        if L0.size != n or k.size != n:
            raise ModelError(f"{self.name}: {n} springs but {L0.size} rest lengths and {k.size} stiffnesses")
        if np.any(L0 < 0):
            raise MaterialError(f"{self.name}: spring_rest_length[{int(np.argmax(L0 < 0))}] < 0")
        if np.any(k < 0):
            raise MaterialError(f"{self.name}: spring_stiffness[{int(np.argmax(k < 0))}] < 0")
        self.off, self.idx, self.w, self.row = off, idx, w, row
        self.L0, self.k = L0, k * nonneg(self.name, "stiffness_scale", stiffness_scale)
        self.N = model.n_points

    @cached_property
    def _pattern(self):
        """All (m, n) entry pairs within a spring and their block assembler: built at the first Hessian, so a
        new model's first state is published without waiting for it."""
        off, idx = self.off, self.idx
        n = off.size - 1
        sizes = np.diff(off)
        pair_spring = np.repeat(np.arange(n), sizes * sizes)
        start = np.repeat(off[:-1], sizes * sizes)
        local = np.arange(pair_spring.size) - np.repeat(np.concatenate([[0], np.cumsum(sizes * sizes)[:-1]]),
                                                         sizes * sizes)
        sz = np.repeat(sizes, sizes * sizes)
        pm, pn = start + local // sz, start + local % sz
        return pm, pn, pair_spring, BlockAssembler(idx[pm], idx[pn], self.N)

    def vectors(self, q):
        return np.add.reduceat(self.w[:, None] * q[self.idx], self.off[:-1], axis=0)

    def energy(self, q, t=0.0):
        L = np.linalg.norm(self.vectors(q), axis=1)
        return 0.5 * float(np.sum(self.k * (L - self.L0) ** 2))

    def evaluate(self, q, ctx, F):
        d = self.vectors(q)
        L = np.linalg.norm(d, axis=1)
        f = (self.k * (L - self.L0) / np.maximum(L, 1e-300))[:, None] * d     # dE/dd
        F -= scatter_points(self.idx, self.w[:, None] * f[self.row], self.N)
        return 0.5 * float(np.sum(self.k * (L - self.L0) ** 2))

    def hessian(self, q, ctx, psd=False):
        d = self.vectors(q)
        L = np.maximum(np.linalg.norm(d, axis=1), 1e-300)
        dh = d / L[:, None]
        s = 1 - self.L0 / L
        if psd == "strict" or (psd and not self.exact):
            s = np.maximum(s, 0.0)
        P = np.einsum("ki,kj->kij", dh, dh)
        H3 = self.k[:, None, None] * (P + s[:, None, None] * (np.eye(3) - P))
        pm, pn, pair_spring, asm = self._pattern
        vals = (self.w[pm] * self.w[pn])[:, None, None] * H3[pair_spring]
        return asm.assemble(vals)
