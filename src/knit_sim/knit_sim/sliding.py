"""Sliding bindings: the yarn pulled through a loop slides through it (the paper's fixed bindings cannot).

A binding row holds the contact point P(sigma) of the pulled-through yarn a (Catmull-Rom segment floor(sigma),
parameter sigma - floor(sigma), the row's first four entries) at fixed affine coordinates in the frame of the held
loop (the other five). With sliding on, sigma is a state of the binding that moves between steps:

- the binding's force lambda_k (N) comes from the quasi-static multipliers, (G G^T) lambda = -G Q;
- it splits into the part along the yarn's tangent, f_t = lambda . t, and the normal part N = |lambda - f_t t|;
- Coulomb friction with coefficient mu: below the cone (|f_t| <= mu N) the binding sticks; above it, the contact
  point moves along the yarn by the slip that brings |f_t| back to the cone, (|f_t| - mu N) / k_t, where k_t is the
  tangential stiffness of the yarn held between this contact and its neighbours on the same yarn
  (EA / l_prev + EA / l_next). That is a return mapping: the stick phase is regularized by the yarn's own
  elasticity, the slip is rate-independent, and half of the predicted slip is taken per step (a Jacobi update of
  coupled contacts converges, a full one can overshoot);
- sigma stays on its yarn: it moves on to the next segment (the row's point indices shift), and stops a quarter of a
  segment before either end; a slip is at most MAX_SLIP_RATE * h per step.

A new sigma is a new constraint matrix: `slide` returns a re-bound Model (everything else shared) that the
Simulator swaps in; the solver refactors its stored Hessian for it (no reassembly). With sliding off nothing here
runs.
"""
from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import lsqr, splu

from .discretization import yarn_basis
from .errors import ModelError

RELAX = 1.0          # fraction of the predicted slip taken per step (the prediction is the linearized response)
MAX_SLIP = 0.25      # segments per step: the next step's constraint correction stays a small move
MAX_SLIP_RATE = 2.0  # segments per second (about 2 mm/s): the yarn is pulled through at a finite speed, so the
                     # correction a slip asks of the next step shrinks with the step (no velocity jump)
MIN_PIECE = 1e-6     # m: a piece of yarn between two contacts is at least this long (coincident contacts)
MAX_RESPONSE = 1500  # contacts: up to this many, a slip's force change is solved through the whole fabric
RESPONSE_EVERY = 10  # steps a fabric response is reused for
MIN_SLIP = 1e-2      # segments: a smaller slip waits (its force excess grows) rather than cost a refactorization
END_MARGIN = 0.25    # segments kept free at either end of a yarn


class Side:
    """One yarn of a contact, per binding row: its yarn, sigma (segment + u along it), the yarn's basis and EA; sign
    +1 for the pulled-through yarn a (its contact point enters the row with +weights), -1 for the held loop's yarn b."""

    def __init__(self, model, yarn, segment, u, sign: float, what: str):
        disc = model.disc
        yarn = np.asarray(yarn, dtype=np.int64).reshape(-1)
        segment = np.asarray(segment, dtype=np.int64).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        if not (yarn.size == segment.size == u.size):
            raise ModelError(f"bindings: sliding needs contact_yarn_{what}, contact_segment_{what}, contact_u_{what} "
                             f"of equal length, got {yarn.size}, {segment.size}, {u.size}")
        if yarn.size and (yarn.max() >= len(disc.yarns) or yarn.min() < 0):
            raise ModelError(f"bindings: contact_yarn_{what} names a yarn the model does not have")
        self.yarn, self.sign = yarn, float(sign)
        self.offset = disc.yarn_offsets[yarn]
        self.n_seg = (np.diff(disc.yarn_offsets) - 3)[yarn]
        if np.any(segment >= self.n_seg):
            raise ModelError(f"bindings: contact_segment_{what} past the end of its yarn")
        self.coeffs = np.stack([yarn_basis(y).coeffs for y in disc.yarns])[yarn]      # (n, 4, 4)
        self.sigma = (segment + u).astype(float)
        self.EA = model.EA[np.minimum(disc.yarn_offsets[yarn] - 3 * yarn + segment, model.EA.size - 1)]

    def subset(self, keep):
        new = copy.copy(self)
        for name in ("yarn", "offset", "n_seg", "coeffs", "sigma", "EA"):
            setattr(new, name, getattr(self, name)[keep])
        return new

    def split(self, sigma):
        """sigma -> (segment, u in [0, 1])."""
        seg = np.minimum(np.floor(sigma).astype(np.int64), self.n_seg - 1)
        return seg, sigma - seg

    def weights(self, u, derivative: int = 0) -> np.ndarray:
        """Basis weights (n, 4) at local parameters u (n,) of each row's yarn."""
        one = np.ones_like(u)
        if derivative == 0:
            pw = np.stack([one, u, u * u, u * u * u], axis=-1)
        else:
            pw = np.stack([0 * u, one, 2 * u, 3 * u * u], axis=-1)
        return np.einsum("np,nkp->nk", pw, self.coeffs)

    def points(self, sigma):
        seg, _ = self.split(sigma)
        return self.offset[:, None] + seg[:, None] + np.arange(4)

    def gather(self, q, sigma, derivative=0):
        _, u = self.split(sigma)
        return np.einsum("nk,nkd->nd", self.weights(u, derivative), q[self.points(sigma)])


class Slider:
    """The sliding part of a Bindings effect: its sides (the pulled-through yarn a, and with held_slides also the
    held loop's yarn b), sigma (n, sides) and the frame part of each row.

    One side (a row is  P_a(sigma_a) - sum_k w_k F_k = 0, the contact point at fixed affine coordinates in the held
    loop's frame of knots 1, 9, 3, 5, 7): only yarn a slides; the held loop cannot slide round the yarn pulled
    through it. Two sides (held_slides): the row becomes  P_a(sigma_a) - P_b(sigma_b) - sum_k mu_k (F_k - F_0) = 0,
    yarn a's contact point at a fixed offset from yarn b's, the offset (the two yarns' centre distance) held in the
    same frame so it turns with the loop; each yarn slides along itself past the contact."""

    def __init__(self, model, idx: np.ndarray, w: np.ndarray, yarn, segment, u, friction: float,
                 held: tuple | None = None):
        n = idx.shape[0]
        if yarn is None or segment is None or u is None:
            raise ModelError("bindings: sliding needs the rest state's contact_yarn_a, contact_segment_a and "
                             "contact_u_a (where each row's contact point is)")
        if not (np.isfinite(friction) and friction >= 0):
            raise ModelError(f"bindings: friction must be >= 0, got {friction!r}")
        if idx.shape[1] < 5:
            raise ModelError("bindings: sliding needs rows of the contact point (4 entries) and its frame")
        a = Side(model, yarn, segment, u, +1.0, "a")
        if a.yarn.size != n:
            raise ModelError(f"bindings: sliding needs contact_yarn_a, contact_segment_a, contact_u_a per "
                             f"constraint ({n}), got {a.yarn.size}")
        self.friction = float(friction)
        seg_a = np.asarray(segment, dtype=np.int64).reshape(-1)
        u_a = np.asarray(u, dtype=float).reshape(-1)
        bad = np.any(idx[:, :4] != a.offset[:, None] + seg_a[:, None] + np.arange(4), axis=1) | \
            ~np.all(np.isclose(w[:, :4], a.weights(u_a), atol=1e-9), axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ModelError(f"bindings: sliding needs each row to start with its contact point on yarn a "
                             f"(segment {seg_a[k]}, u {u_a[k]:.3g}); row {k} does not")
        self.frame_idx, self.frame_w = idx[:, 4:], w[:, 4:]
        self.sides = (a,)
        if held is not None:
            if any(x is None for x in held):
                raise ModelError("bindings: held_slides needs the rest state's contact_yarn_b, contact_segment_b "
                                 "and contact_u_b (where each row's contact point is on the held loop)")
            b = Side(model, *held, -1.0, "b")
            if b.yarn.size != n or self.frame_idx.shape[1] != 5:
                raise ModelError(f"bindings: held_slides needs contact_*_b per constraint ({n}, got {b.yarn.size}) "
                                 f"and frames of 5 knots")
            q = model.disc.rest_q
            F = q[self.frame_idx]                                                   # (n, 5, 3): K1, K9, K3, K5, K7
            F0 = 0.5 * (F[:, 0] + F[:, 1])
            M = np.stack([F[:, 2] - F0, F[:, 3] - F0, F[:, 4] - F0], axis=-1)      # (n, 3, 3)
            mu = np.linalg.solve(M, (a.gather(q, a.sigma) - b.gather(q, b.sigma))[..., None])[..., 0]
            self.frame_w = np.concatenate([0.5 * mu.sum(axis=1, keepdims=True).repeat(2, axis=1), -mu], axis=1)
            self.sides = (a, b)

    @property
    def sigma(self) -> np.ndarray:
        """(n, sides): each row's contact parameter on each side's yarn (segment + u)."""
        return np.stack([s.sigma for s in self.sides], axis=1)

    def with_sigma(self, sigma) -> "Slider":
        new = copy.copy(self)
        sigma = np.asarray(sigma, dtype=float).reshape(-1, len(self.sides))
        new.sides = tuple(copy.copy(s) for s in self.sides)
        for k, s in enumerate(new.sides):
            s.sigma = sigma[:, k].copy()
        return new

    def subset(self, keep: np.ndarray) -> "Slider":
        new = copy.copy(self)
        new.sides = tuple(s.subset(keep) for s in self.sides)
        new.frame_idx, new.frame_w = self.frame_idx[keep], self.frame_w[keep]
        return new

    def matrix(self, n_points: int) -> sp.csr_matrix:
        idx = np.concatenate([s.points(s.sigma) for s in self.sides] + [self.frame_idx], axis=1)
        w = np.concatenate([s.sign * s.weights(s.split(s.sigma)[1]) for s in self.sides] + [self.frame_w], axis=1)
        rows = np.repeat(np.arange(idx.shape[0]), idx.shape[1])
        return sp.csr_matrix((w.ravel(), (rows, idx.ravel())), shape=(idx.shape[0], n_points))


    def slip(self, q: np.ndarray, lam: np.ndarray, h: float = np.inf, held=None, response=None,
             cache: dict | None = None) -> np.ndarray:
        """New sigma (n, sides) for binding forces lam (n, 3) at positions q, after a step of h s. held (bool per
        point): points clamps move; a binding that touches one, or would slide onto one, stays (a row among
        clamped points only would conflict with the clamps). response(E): the change of these bindings' forces
        (c, n, 3) for constraint violations E (c, n, 3) through the whole fabric (None: the yarn chain alone)."""
        old = self.sigma
        k = len(self.sides)
        ft, normal, speed = np.empty_like(old), np.empty_like(old), np.empty_like(old)
        tangent = np.empty(old.shape + (3,))
        if k == 2:
            # the contact normal is the line between the yarns' centres; each yarn slides along its own tangent
            d = self.sides[0].gather(q, self.sides[0].sigma) - self.sides[1].gather(q, self.sides[1].sigma)
            nrm = d / np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
            normal[:] = np.abs(np.einsum("nd,nd->n", lam, nrm))[:, None]
        for j, s in enumerate(self.sides):
            d1 = s.gather(q, s.sigma, 1)
            speed[:, j] = np.linalg.norm(d1, axis=1)                            # m per unit sigma
            tangent[:, j] = t = d1 / np.maximum(speed[:, j], 1e-300)[:, None]
            along = np.einsum("nd,nd->n", lam, t)
            ft[:, j] = s.sign * along                                            # N along this yarn, on it
            if k == 1:
                normal[:, j] = np.linalg.norm(lam - along[:, None] * t, axis=1)
        stuck = np.zeros(old.shape, dtype=bool)
        if held is not None and held.any():
            touch = held[self.frame_idx].any(axis=1)
            for s in self.sides:
                touch |= held[s.points(s.sigma)].any(axis=1)
            stuck |= touch[:, None]
        cone = self.friction * normal
        if not np.any((np.abs(ft) > cone) & ~stuck):
            return old
        movable = np.flatnonzero(~stuck.ravel())
        if response is not None and movable.size <= MAX_RESPONSE:
            # the force change per unit slip of every contact that may slip, through the fabric (a column per
            # contact); it changes slowly, so it is reused for RESPONSE_EVERY steps (cache: the solver's)
            cache = {} if cache is None else cache
            if cache.get("age", RESPONSE_EVERY) >= RESPONSE_EVERY or not np.array_equal(cache.get("movable"), movable):
                r, j = np.divmod(movable, k)
                sign = np.array([s.sign for s in self.sides])[j]
                E = np.zeros((movable.size, old.shape[0], 3))
                E[np.arange(movable.size), r] = sign[:, None] * tangent[r, j]
                dlam = response(E)                                                # (c, n, 3)
                C = -np.einsum("cd,pcd->cp", sign[:, None] * tangent[r, j], dlam[:, r, :])   # df_c / d(slip p)
                cache.update(movable=movable, C=0.5 * (C + C.T), age=0)
            cache["age"] += 1
            A = cache["C"]
        else:
            A = _chain_matrix(np.stack([s.yarn for s in self.sides], 1).ravel(), old.ravel(),
                              np.stack([s.n_seg for s in self.sides], 1).ravel(),
                              np.stack([s.EA for s in self.sides], 1).ravel(), speed.ravel())[movable][:, movable]
        dist = np.zeros(old.size)                                                   # m along each yarn
        dist[movable] = _active_set(A, ft.ravel()[movable], cone.ravel()[movable])
        dist = dist.reshape(old.shape)
        cap = min(MAX_SLIP, MAX_SLIP_RATE * h)
        new = old + np.clip(RELAX * dist / np.maximum(speed, 1e-12), -cap, cap)
        new = np.clip(new, END_MARGIN, np.stack([s.n_seg for s in self.sides], 1) - END_MARGIN)
        if held is not None and held.any():
            touch = np.zeros(old.shape[0], dtype=bool)
            for j, s in enumerate(self.sides):
                touch |= held[s.points(new[:, j])].any(axis=1)
            new = np.where(touch[:, None], old, new)
        return new


def _chain_matrix(yarn, sigma, n_seg, EA, speed):
    """The force change per unit slip of contacts along their yarns alone: moving contact c by d_c shifts yarn
    between its two pieces, which changes their tensions by the pieces' stiffness EA / L, so
    df_c = -(k_prev + k_next) d_c + k_prev d_prev + k_next d_next (a weighted Laplacian per yarn, its ends held)."""
    m = sigma.size
    order = np.lexsort((sigma, yarn))
    ys, ss, sp_ = yarn[order], sigma[order], speed[order]
    same_next = np.r_[ys[1:] == ys[:-1], False]
    same_prev = np.r_[False, same_next[:-1]]
    L_next = np.where(same_next, (np.r_[ss[1:], ss[-1]] - ss) * 0.5 * (sp_ + np.r_[sp_[1:], sp_[-1]]),
                      (n_seg[order] - ss) * sp_)
    L_prev = np.where(same_prev, np.r_[0.0, L_next[:-1]], ss * sp_)
    k_next = EA[order] / np.maximum(L_next, MIN_PIECE)
    k_prev = EA[order] / np.maximum(L_prev, MIN_PIECE)
    up = np.where(same_next[:-1], -k_next[:-1], 0.0)
    A = sp.diags([k_prev + k_next, up, up], [0, 1, -1], shape=(m, m), format="csr")
    P = sp.csr_matrix((np.ones(m), (order, np.arange(m))), shape=(m, m))       # sorted -> original order
    return (P @ A @ P.T).tocsr()


def _active_set(A, f, cone, rounds: int = 6):
    """Slips d (m along each yarn) that bring the contacts past their Coulomb cone (|f| > cone) back onto it at
    once, for the linearized tangential force after the slips f - A d (A dense or sparse); the others do not move
    this step (one that these slips push out of its cone slips in the next). A slipping contact that would move
    against its force sticks, and the rest are solved again (a few rounds)."""
    slipping = np.abs(f) > cone
    d = np.zeros(f.size)
    for _ in range(rounds):
        if not slipping.any():
            return np.zeros(f.size)
        S = np.flatnonzero(slipping)
        b = np.sign(f[S]) * (np.abs(f[S]) - cone[S])
        d = np.zeros(f.size)
        d[S] = _solve(A[S][:, S], b)
        back = slipping & (d * np.sign(f) < 0)
        if not back.any():
            break
        slipping &= ~back
    return d


def _solve(A, b):
    """A x = b; where nothing resists a slip (A singular), least squares."""
    if sp.issparse(A):
        try:
            return splu(A.tocsc()).solve(b)
        except RuntimeError:
            return lsqr(A, b, atol=1e-14, btol=1e-14)[0]
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=1e-12)[0]


def constraint_multipliers(model, q, v, t, aux, cache: dict) -> np.ndarray:
    """Quasi-static constraint forces lambda (m, 3) in N: (G G^T) lambda = -G Q(q, v, t). G G^T is factored once per
    model (cache: {model: factor})."""
    return multipliers_for(model, model.force(q, v, t, aux), cache)


def multipliers_for(model, F: np.ndarray, cache: dict) -> np.ndarray:
    """lambda (m, 3) with (G G^T) lambda = -G F: the least-squares constraint forces against generalized forces F
    (N, 3), so F + G^T lambda is the part of F the constraints cannot hold."""
    lu = cache.get("lu") if cache.get("model") is model else None
    if lu is None:
        lu = splu((model.G @ model.G.T).tocsc())
        cache.update(model=model, lu=lu)
    return lu.solve(np.asarray(model.G @ (-F)))


def fabric_response(model, kkt, row: int, n: int, cache: dict):
    """response(E) for Slider.slip: the change of binding rows row..row+n's forces (c, n, 3) in N when the next
    step closes constraint violations E (c, n, 3) in m, through the step's factored iteration matrix kkt (its
    stiffness, inertia and every other constraint); all columns in one solve."""
    N, m, h2 = model.n_points, model.n_constraints, kkt.h_e * kkt.h_e

    def response(E):
        c = E.shape[0]
        viol = np.zeros((m, 3, c))
        viol[row:row + n] = -np.moveaxis(E, 0, -1)                               # (m, 3, c): c - G x
        dx = kkt.solve_batch(np.zeros((N, 3, c)), viol).reshape(3 * N, c)
        # the constraints hold the fabric displaced by dx: their force changes by +J dx / h^2
        F = -(kkt.J @ dx).reshape(N, 3 * c) / h2
        lam = multipliers_for(model, F, cache)                                     # (m, 3 c)
        return np.moveaxis(lam[row:row + n].reshape(n, 3, c), -1, 0)
    return response


def slide(model, state, h: float, cache: dict, kkt=None):
    """The model re-bound after a step of h s of sliding, or `model` itself when no binding slips. kkt: the step's
    factored iteration matrix (the slips are then solved through the whole fabric, else along the yarns alone)."""
    b = model.sliding
    lam = constraint_multipliers(model, state.q, state.v, state.t, model.aux_of(state), cache)
    row = 0
    for c in model.constraints:
        if c is b:
            break
        row += c.G.shape[0]
    n = b.G.shape[0]
    response = None if kkt is None else fabric_response(model, kkt, row, n, cache)
    sigma = b.slider.slip(state.q, lam[row:row + n], h, getattr(model, "held", None), response,
                          cache.setdefault("response", {}))
    if np.max(np.abs(sigma - b.slider.sigma), initial=0.0) < MIN_SLIP:
        return model
    return model.rebound(b, b.slid(sigma, model.n_points))
