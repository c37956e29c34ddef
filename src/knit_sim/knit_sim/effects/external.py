"""External effects: gravity, air drag and loads on control points."""
from __future__ import annotations

from typing import Optional

import numpy as np
import scipy.sparse as sp

from ..assembly import scatter_points
from ..discretization import MassMatrix
from ..errors import ModelError
from .base import Effect, check_array, check_points, nonneg


class Gravity(Effect):
    """Uniform gravity g (m/s^2). Generalized force Q_i = g int rho b_i = g * (M 1)_i, exact (partition of
    unity), so M^-1 Q = g to round-off."""

    name = "gravity"

    def __init__(self, model, g=(0.0, 0.0, -9.81), ramp: float = 0.0):
        self.g = check_array("g", g, float, 1, self.name)
        if self.g.shape != (3,):
            raise ModelError(f"gravity: g must be a 3-vector, got shape {self.g.shape}")
        self.ramp = nonneg(self.name, "ramp", ramp)   # s: switch on smoothly instead of a step load
        self.w = model.mass.row_sum                          # kg
        self.Fg = self.w[:, None] * self.g
        self.q_ref = model.disc.rest_q                       # energy measured from the rest positions

    def _scale(self, t):
        if self.ramp == 0 or t >= self.ramp:
            return 1.0
        x = max(0.0, t / self.ramp)
        return x * x * (3 - 2 * x)                     # smoothstep: no jerk at either end

    def energy(self, q, t=0.0):
        return -self._scale(t) * float(np.sum(self.Fg * (q - self.q_ref)))

    def evaluate(self, q, ctx, F):
        s = self._scale(ctx.t)
        F += s * self.Fg if s != 1.0 else self.Fg
        return -s * float(np.sum(self.Fg * (q - self.q_ref)))


class AirDrag(Effect):
    """Linear air drag on the yarn's velocity: force per unit rest length -c p_dot (c = coefficient, N s/m^2),
    i.e. Q = -c G v with G the length-weighted Gram matrix; or mass-proportional with rate (1/s): Q = -rate M v."""

    name = "air_drag"
    dissipative = True

    def __init__(self, model, coefficient: Optional[float] = None, rate: Optional[float] = None):
        if (coefficient is None) == (rate is None):
            raise ModelError("air_drag needs exactly one of coefficient (N s/m^2) or rate (1/s)")
        if rate is not None:
            self.D = nonneg(self.name, "rate", rate) * model.mass.csr
        else:
            gram = MassMatrix(model.disc, np.ones(model.disc.n_segments))
            self.D = nonneg(self.name, "coefficient", coefficient) * gram.csr
        self.D = self.D.tocsr()
        self._D3 = None

    def evaluate(self, q, ctx, F):
        if ctx.implicit:
            dq = q - ctx.alpha
            Ddq = self.D @ dq
            F -= Ddq / ctx.h_e
            return 0.5 * float(np.sum(dq * Ddq)) / ctx.h_e
        F -= self.D @ ctx.v
        return 0.0

    def hessian(self, q, ctx, psd=False):
        if not ctx.implicit:
            return None
        if self._D3 is None:
            self._D3 = sp.kron(self.D, sp.identity(3), format="csr")
        return self._D3 / ctx.h_e


class Load(Effect):
    """Constant (optionally ramped) external force on control points: force (3,) for all points or (k, 3),
    N; ramp (s) scales it linearly from 0 at t=0 to full at t=ramp. E = -f(t) . q."""

    name = "load"

    def __init__(self, model, points, force, ramp: float = 0.0):
        self.points = check_points(model, points, self.name)
        f = check_array("force", force, float, 2 if np.ndim(force) == 2 else 1, self.name)
        self.f = np.broadcast_to(f, (self.points.size, 3)).copy()
        self.ramp = nonneg(self.name, "ramp", ramp)
        self.N = model.n_points
        self.Fq = scatter_points(self.points, self.f, self.N)
        self.q_ref = model.disc.rest_q                       # energy measured from the rest positions

    def _scale(self, t):
        return 1.0 if self.ramp == 0 else min(1.0, max(0.0, t / self.ramp))

    def energy(self, q, t=0.0):
        return -self._scale(t) * float(np.sum(self.Fq * (q - self.q_ref)))

    def evaluate(self, q, ctx, F):
        s = self._scale(ctx.t)
        F += s * self.Fq
        return -s * float(np.sum(self.Fq * (q - self.q_ref)))
