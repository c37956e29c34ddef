"""Rest state: yarns (Dynamic Material Spline control points), stitches and stitch bindings.

Field names follow knit_interfaces/msg/RestState.msg, YarnArray.msg and Bindings.msg exactly
(units in the field comments).  See the package README for the exact constraint form.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from knit_spline import catmull_rom, params, same_rows

from . import budget
from .params import GeometryError, GeometryParams
from .relax import relax_clearance
from .stitch import LoopFrames, loop_frames, loop_knots

TURN_POINTS = 2          # control points added at each selvedge turn in continuous mode
TURN_REACH = 0.38        # how far (needle pitches) a turn bulges outside the last foot


@dataclass(frozen=True)
class BindingRows:
    """Stitch bindings: the rows of Bindings.msg (knit_sim's Bindings effect is the constraint made of them).
    Constraint k: sum_m weight[m] q[point_index[m]] = 0 (m), same weights for x, y and z,
    m in [row_offsets[k], row_offsets[k+1]).  Spring k: d_k = sum weight q (m)."""

    row_offsets: np.ndarray         # uint32 (n_constraints + 1)
    point_index: np.ndarray         # uint32, GLOBAL control point index
    weight: np.ndarray              # float64, dimensionless, sums to 0 per constraint
    constraint_pull: np.ndarray     # uint32, index in Topology.pull_through_pairs() order
    contact_yarn_a: np.ndarray      # uint32: a = the pulled-through (child) yarn
    contact_segment_a: np.ndarray   # uint32, segment index within yarn a
    contact_u_a: np.ndarray         # float64 in [0, 1]
    contact_yarn_b: np.ndarray      # uint32: b = the held (parent) loop's yarn
    contact_segment_b: np.ndarray
    contact_u_b: np.ndarray
    spring_offsets: np.ndarray      # uint32 (n_springs + 1)
    spring_point_index: np.ndarray  # uint32, global
    spring_weight: np.ndarray       # float64 (+basis on a, -basis on b)
    spring_rest_length: np.ndarray  # m
    spring_stiffness: np.ndarray    # N/m
    # not in the message: which pull-through each spring belongs to, and its kind (0 head, 1 foot)
    spring_pull: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint32))
    spring_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))

    @property
    def n_constraints(self) -> int:
        return len(self.row_offsets) - 1

    @property
    def n_springs(self) -> int:
        return len(self.spring_offsets) - 1

    def constraint_matrix(self, n_points: int) -> np.ndarray:
        """Dense (n_constraints, n_points) matrix A with A q = 0 (x, y, z separately)."""
        A = np.zeros((self.n_constraints, n_points))
        rows = np.repeat(np.arange(self.n_constraints), np.diff(self.row_offsets))
        np.add.at(A, (rows, self.point_index), self.weight)
        return A

    def residual(self, q: np.ndarray) -> np.ndarray:
        """Constraint values (n_constraints, 3) in m for global control points q (n, 3)."""
        rows = np.repeat(np.arange(self.n_constraints), np.diff(self.row_offsets))
        out = np.zeros((self.n_constraints, 3))
        np.add.at(out, rows, self.weight[:, None] * q[self.point_index])
        return out

    def spring_vectors(self, q: np.ndarray) -> np.ndarray:
        rows = np.repeat(np.arange(self.n_springs), np.diff(self.spring_offsets))
        out = np.zeros((self.n_springs, 3))
        np.add.at(out, rows, self.spring_weight[:, None] * q[self.spring_point_index])
        return out


@dataclass(frozen=True)
class RestState:
    """As-knitted geometry of a topology.  Arrays are numpy; lengths in m."""

    yarn_mode: str
    yarns: tuple                    # of (n_i, 3) float arrays: control points of yarn i, m
    point_offsets: np.ndarray       # uint32 (n_yarns + 1): yarn i owns global points [off[i], off[i+1])
    tension: np.ndarray             # per yarn, Catmull-Rom tau
    radius: np.ndarray              # per yarn, m
    linear_density: np.ndarray      # per yarn, kg/m
    yarn_carrier: np.ndarray        # int32 per yarn
    yarn_row: np.ndarray            # int32 per yarn (-1 for a continuous yarn)
    stitch_loop: np.ndarray         # int32 per stitch (stitch k <-> loop stitch_loop[k]; here k == loop id)
    stitch_yarn: np.ndarray         # uint32
    stitch_row: np.ndarray          # int32, row (course) of the stitch's loop
    stitch_segment_begin: np.ndarray  # uint32, segments [begin, end) of the stitch's yarn
    stitch_segment_end: np.ndarray
    bonding_points: np.ndarray      # (n_stitches, 4, 3) m: bottom-left, top-left, top-right, bottom-right
    bonding_bed: np.ndarray         # (n_stitches, 4) uint8: 0 front, 1 back
    bindings: BindingRows
    needle_pitch: float             # m
    bed_spacing: float              # m
    course_spacing: float           # m
    params: GeometryParams | None = None

    @property
    def points(self) -> np.ndarray:
        """All control points, (n_points, 3) m, global order."""
        return np.concatenate(self.yarns, axis=0)

    @property
    def n_yarns(self) -> int:
        return len(self.yarns)


# ---------------------------------------------------------------------------------------------------
def _yarn_groups(topo, mode: str):
    """Lists of row indices forming one yarn each, plus (carrier, row) per yarn."""
    rows = [r for r in topo.rows if len(r.loops) > 0]
    if mode == "per_row":
        return [[r.index] for r in rows], [(r.yarn, r.index) for r in rows]
    groups: dict[int, list[int]] = {}
    for r in rows:
        groups.setdefault(r.yarn, []).append(r.index)
    keys = sorted(groups, key=lambda y: groups[y][0])
    return [groups[k] for k in keys], [(k, -1) for k in keys]


def _shared(kn: np.ndarray, f: LoopFrames, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The sinker points shared by consecutive loops a (their knot 9) and b (their knot 1), (k, 3)."""
    pa, pb = kn[a, 9], kn[b, 1]
    out = 0.5 * (pa + pb)
    s = np.where(f.bed_low[a] == 0, 1.0, -1.0)
    deeper = np.where(s * pa[:, 2] < s * pb[:, 2], pa[:, 2], pb[:, 2])   # the deeper one (further behind)
    same = f.bed_low[a] == f.bed_low[b]
    out[same, 2] = deeper[same]
    return out


def _assemble(topo, f: LoopFrames, kn: np.ndarray, p: GeometryParams):
    groups, ids = _yarn_groups(topo, p.yarn_mode)
    rows = topo.rows
    n_loops = len(topo.loops)
    stitch_yarn = np.full(n_loops, -1, dtype=np.int64)
    knot1_index = np.full(n_loops, -1, dtype=np.int64)
    yarns = []
    w = TURN_REACH * p.needle_pitch
    for yi, group in enumerate(groups):
        pts = []
        prev_end = None
        for gi, ri in enumerate(group):
            row = rows[ri]
            lp = list(row.loops)
            la = np.asarray(lp, dtype=np.int64)
            unknown = (la < 0) | (la >= n_loops)
            if unknown.any():
                raise GeometryError(f"row lists unknown loop {la[np.argmax(unknown)]}", what="row.loops",
                                    where=f"row {ri}")
            twice = stitch_yarn[la] >= 0
            if twice.any():
                raise GeometryError("loop listed in two rows", what="row.loops", where=f"loop {la[np.argmax(twice)]}")
            if gi == 0:
                pts.append(kn[lp[0], 0][None])          # phantom start point
            else:
                e_pt, e_dir = prev_end
                s_pt = kn[lp[0], 1]
                d_b = float(f.direction[lp[0]])
                dy = s_pt[1] - e_pt[1]
                t1 = e_pt + np.array([e_dir * w, 0.3 * dy, 0.0])
                t2 = s_pt + np.array([-d_b * w, -0.3 * dy, 0.0])
                t1[2] = prev_z10          # elevation of the virtual next loop's knot 2
                t2[2] = kn[lp[0], 0, 2]   # elevation of the virtual previous loop's knot 8
                pts.append(np.stack([t1, t2]))
            base = sum(len(a) for a in pts)
            # knot 1 of the first loop, then knots 2..8 and the shared sinker of each loop
            body = np.empty((1 + 8 * len(lp), 3))
            body[0] = kn[lp[0], 1]
            per_loop = body[1:].reshape(len(lp), 8, 3)
            per_loop[:, :7] = kn[la, 2:9]
            per_loop[:-1, 7] = _shared(kn, f, la[:-1], la[1:])
            per_loop[-1, 7] = kn[la[-1], 9]
            stitch_yarn[la] = yi
            knot1_index[la] = base + 8 * np.arange(len(lp))
            pts.append(body)
            prev_end = (body[-1], float(f.direction[lp[-1]]))
            prev_z10 = kn[lp[-1], 10, 2]
        pts.append(kn[lp[-1], 10][None])                # phantom end point
        yarns.append(np.concatenate(pts, axis=0))
    return yarns, ids, stitch_yarn, knot1_index


# ---------------------------------------------------------------------------------------------------
def _eval_global(basis, q, off, seg, u):
    """Points on yarns: off (k,) global offsets, seg/u (k, m) -> (k, m, 3)."""
    return basis.evaluate(q, off[:, None] + seg, u)


def _d2(A, B):
    """Pairwise squared distances (k, m, n) between A (k, m, 3) and B (k, n, 3)."""
    return (np.einsum("kmd,kmd->km", A, A)[:, :, None] + np.einsum("knd,knd->kn", B, B)[:, None, :]
            - 2.0 * np.einsum("kmd,knd->kmn", A, B))


def _closest(basis, q, off_a, sa, off_b, sb, per=8, refinements=2):
    """Closest pair between segment sets sa (k, na) of yarns at global offsets off_a (k,) and sb (k, nb).

    Returns seg_a, u_a, seg_b, u_b, dist (all (k,)).  Grid search at 1/per of a segment, then
    ``refinements`` zooms by 1/per around the best pair (final resolution 1/per^(1+refinements)).
    """
    k = len(off_a)
    r = np.arange(k)
    g = params(per, end=True)
    A_seg = np.repeat(sa, per + 1, axis=1); A_u = np.tile(g, (k, sa.shape[1]))
    B_seg = np.repeat(sb, per + 1, axis=1); B_u = np.tile(g, (k, sb.shape[1]))
    step = 1.0 / per
    for level in range(refinements + 1):
        A = _eval_global(basis, q, off_a, A_seg, A_u)
        B = _eval_global(basis, q, off_b, B_seg, B_u)
        d2 = _d2(A, B)
        flat = d2.reshape(k, -1).argmin(axis=1)
        ia, ib = np.unravel_index(flat, d2.shape[1:])
        best = (A_seg[r, ia], A_u[r, ia], B_seg[r, ib], B_u[r, ib])
        if level == refinements:
            break
        fine = np.linspace(-step, step, 2 * per + 1)
        A_u = np.clip(best[1][:, None] + fine, 0, 1); B_u = np.clip(best[3][:, None] + fine, 0, 1)
        A_seg = np.repeat(best[0][:, None], A_u.shape[1], axis=1)
        B_seg = np.repeat(best[2][:, None], B_u.shape[1], axis=1)
        step /= per
    A = _eval_global(basis, q, off_a, best[0][:, None], best[1][:, None])[:, 0]
    B = _eval_global(basis, q, off_b, best[2][:, None], best[3][:, None])[:, 0]
    return best[0], best[1], best[2], best[3], np.linalg.norm(A - B, axis=1)


CLOSEST_CHUNK = 256   # distinct shapes searched at once: ~4 MB of temporaries, reused rather than page-faulted anew
                      # (before shapes were shared, a 20x20 jersey built faster in chunks of 256 than of 2048 here)


SAME_SHAPE = 1e-12   # m: pull-throughs whose control points agree to this, up to a translation, share a search


def _closest_chunked(basis, q, off_a, sa, off_b, sb):
    """_closest for every row, searched once per distinct shape: rows whose control points are the same up to
    a translation (the plain stitches of a regular fabric) take the result of the first of them. Any two rows
    that share a search differ by far less than the search's resolution (1/512 of a segment)."""
    k = len(off_a)
    if k == 0:
        return _closest(basis, q, off_a, sa, off_b, sb)
    pts = np.concatenate([(off_a[:, None] + sa)[:, :, None] + np.arange(4),
                          (off_b[:, None] + sb)[:, :, None] + np.arange(4)], axis=1).reshape(k, -1)
    first, inverse = same_rows((q[pts] - q[pts[:, :1]]).reshape(k, -1), SAME_SHAPE)
    parts = [_closest(basis, q, off_a[first[i:i + CLOSEST_CHUNK]], sa[first[i:i + CLOSEST_CHUNK]],
                      off_b[first[i:i + CLOSEST_CHUNK]], sb[first[i:i + CLOSEST_CHUNK]])
             for i in range(0, len(first), CLOSEST_CHUNK)]
    seg_a, u_a, seg_b, u_b = (np.concatenate([p[j] for p in parts]) for j in range(4))
    ja = np.argmax(sa[first] == seg_a[:, None], axis=1)[inverse]    # which of its segments each row's search chose
    jb = np.argmax(sb[first] == seg_b[:, None], axis=1)[inverse]
    r = np.arange(k)
    seg_a, seg_b, u_a, u_b = sa[r, ja], sb[r, jb], u_a[inverse], u_b[inverse]
    A = _eval_global(basis, q, off_a, seg_a[:, None], u_a[:, None])[:, 0]
    B = _eval_global(basis, q, off_b, seg_b[:, None], u_b[:, None])[:, 0]
    return seg_a, u_a, seg_b, u_b, np.linalg.norm(A - B, axis=1)


FRAME_KNOTS = (1, 9, 3, 5, 7)   # frame F0 = (knot 1 + knot 9)/2, F1 = knot 3, F2 = knot 5, F3 = knot 7
FRAME_COND_MAX = 1e6


def _affine(q, pt_idx, pt_w, g, what_pairs, pairs):
    """Constraint rows  P - sum_k lambda_k F_k  for points P (given by pt_idx/pt_w (k,4)) in the frames of
    loops whose knot 1 is global point g (k,).  Returns indices (k, 9), weights (k, 9)."""
    P = np.einsum("kj,kjd->kd", pt_w, q[pt_idx])
    f_idx = g[:, None] + np.array([0, 8, 2, 4, 6])
    F0 = 0.5 * (q[f_idx[:, 0]] + q[f_idx[:, 1]])
    M = np.stack([q[f_idx[:, 2]] - F0, q[f_idx[:, 3]] - F0, q[f_idx[:, 4]] - F0], axis=-1)  # (k, 3, 3)
    cond = np.linalg.cond(M, "fro") if len(M) else np.zeros(0)   # inf when singular; 3x cheaper than the SVD's
    bad = ~np.isfinite(cond) | (cond > FRAME_COND_MAX)
    if np.any(bad):
        i = int(np.argmax(bad))
        ch, pa = pairs[what_pairs[i]]
        raise GeometryError(f"degenerate binding frame (condition number {cond[i]:.3g})", what="bindings",
                            where=f"pull-through {what_pairs[i]}: loop {ch} through loop {pa}")
    mu = np.linalg.solve(M, (P - F0)[..., None])[..., 0]
    lam0 = 1.0 - mu.sum(axis=1)
    idx = np.concatenate([pt_idx, f_idx], axis=1)
    w = np.concatenate([pt_w, -0.5 * lam0[:, None], -0.5 * lam0[:, None], -mu], axis=1)
    return idx, w


def _bindings(topo, p: GeometryParams, yarns, offsets, stitch_yarn, knot1_index, basis) -> BindingRows:
    pairs = topo.pull_through_pairs()
    npair = len(pairs)
    q = np.concatenate(yarns, axis=0)
    offs = np.asarray(offsets, dtype=np.int64)
    ch_a = np.array([c for c, _ in pairs], dtype=np.int64).reshape(-1)
    pa_a = np.array([x for _, x in pairs], dtype=np.int64).reshape(-1)
    yc_a, yp_a = stitch_yarn[ch_a], stitch_yarn[pa_a]
    bc, bp = knot1_index[ch_a] - 1, knot1_index[pa_a] - 1      # first segment of child / parent stitch
    # contact searches: (kind 0 = leg over head, kind 1 = foot behind leg) x (first half, second half)
    searches = ((0, [1, 2, 3], [3, 4]), (0, [4, 5, 6], [3, 4]), (1, [0, 1], [1, 2, 5, 6]), (1, [6, 7], [1, 2, 5, 6]))
    C = []
    for kind, cs, ps in searches:
        if npair:
            sa, ua, sb, ub, _ = _closest_chunked(basis, q, offs[yc_a], bc[:, None] + np.array(cs),
                                                 offs[yp_a], bp[:, None] + np.array(ps))
        else:
            sa = sb = np.zeros(0, np.int64); ua = ub = np.zeros(0)
        ia = offs[yc_a][:, None] + sa[:, None] + np.arange(4)
        ib = offs[yp_a][:, None] + sb[:, None] + np.arange(4)
        C.append((kind, sa, ua, sb, ub, ia, basis.weights(ua).reshape(-1, 4), ib, basis.weights(ub).reshape(-1, 4)))
    # springs: pull-major, then the 4 contacts in `searches` order
    s_idx = np.stack([np.concatenate([c[5], c[7]], axis=1) for c in C], axis=1).reshape(-1, 8)
    s_w = np.stack([np.concatenate([c[6], -c[8]], axis=1) for c in C], axis=1).reshape(-1, 8)
    s_vec = np.einsum("kj,kjd->kd", s_w, q[s_idx]) if len(s_idx) else np.zeros((0, 3))
    s_pull = np.repeat(np.arange(npair), len(C))
    s_kind = np.tile([c[0] for c in C], npair)
    # constraints: the two leg-over-head contacts of each pull-through
    kpair = np.arange(npair)
    g_par = offs[yp_a] + knot1_index[pa_a]
    g_chi = offs[yc_a] + knot1_index[ch_a]
    rows_idx, rows_w, c_pull, contacts = [], [], [], []
    for c in C[:2]:
        _, sa, ua, sb, ub, ia, wa, ib, wb = c
        i1, w1 = _affine(q, ia, wa, g_par, kpair, pairs)
        rows_idx.append(i1); rows_w.append(w1); contacts.append((sa, ua, sb, ub))
        if p.constraint_mode == "symmetric":
            i2, w2 = _affine(q, ib, wb, g_chi, kpair, pairs)
            rows_idx.append(i2); rows_w.append(w2); contacts.append((sa, ua, sb, ub))
    m = len(rows_idx)
    idx = np.stack(rows_idx, axis=1).reshape(-1, 9)          # (npair * m, 9), pull-major
    w = np.stack(rows_w, axis=1).reshape(-1, 9)
    cont = [np.stack([ct[j] for ct in contacts], axis=1).reshape(-1) for j in range(4)]
    u32 = lambda x: np.asarray(x, dtype=np.uint32)
    return BindingRows(
        row_offsets=u32(np.arange(0, 9 * len(idx) + 1, 9)), point_index=u32(idx.reshape(-1)),
        weight=w.reshape(-1).astype(np.float64), constraint_pull=u32(np.repeat(kpair, m)),
        contact_yarn_a=u32(np.repeat(yc_a, m)), contact_segment_a=u32(cont[0]), contact_u_a=cont[1].astype(float),
        contact_yarn_b=u32(np.repeat(yp_a, m)), contact_segment_b=u32(cont[2]), contact_u_b=cont[3].astype(float),
        spring_offsets=u32(np.arange(0, 8 * len(s_idx) + 1, 8)), spring_point_index=u32(s_idx.reshape(-1)),
        spring_weight=s_w.reshape(-1).astype(np.float64),
        spring_rest_length=np.linalg.norm(s_vec, axis=1),
        spring_stiffness=np.full(len(s_idx), p.spring_stiffness),
        spring_pull=u32(s_pull), spring_kind=np.asarray(s_kind, dtype=np.uint8))


def _special_loops(topo, f: LoopFrames, p: GeometryParams) -> np.ndarray:
    """Loops whose layout is not the plain stitch: tucks, stacks, transfers, cable crossings, floats
    over empty needles, the ends of a yarn's rows when it skips rows (bool per loop)."""
    sp = (f.tuck | (f.stack > 1) | (f.feet_depth > 0) | (f.leg_dz > 0) | (f.child_dz > 0)
          | (np.abs(f.x_head - f.x_foot) > 1e-9 * p.needle_pitch))
    for row in topo.rows:
        lp = np.asarray(row.loops, dtype=int)
        if len(lp) > 1:
            gap = np.abs(np.diff(f.x_foot[lp])) > 1.01 * p.needle_pitch
            sp[lp[:-1][gap]] = True
            sp[lp[1:][gap]] = True
    # a yarn that skips rows (stripes: another carrier knits in between) floats up its selvedge past them
    last: dict[int, int] = {}
    for row in topo.rows:
        if not row.loops:
            continue
        prev = last.get(row.yarn)
        if prev is not None and prev != row.index - 1:
            sp[topo.rows[prev].loops[-1]] = True
            sp[row.loops[0]] = True
        last[row.yarn] = row.index
    return sp


# ---------------------------------------------------------------------------------------------------
def build_rest_state(topology, params: GeometryParams | None = None, *, limits: dict | None = None) -> RestState:
    """Rest (as-knitted) geometry and stitch bindings of ``topology`` (a knit_topology.Topology).

    ``limits`` (budget.REST_LIMITS keys: max_control_points, max_constraints, max_relax_samples) bound the
    work; they are checked on the topology's counts before anything is built (budget.RestStateLimitError)."""
    p = params if params is not None else GeometryParams()
    if not isinstance(p, GeometryParams):
        raise GeometryError(f"expected GeometryParams, got {type(p).__name__}", what="params")
    if not hasattr(topology, "loops") or not hasattr(topology, "rows"):
        raise GeometryError(f"expected a knit_topology Topology, got {type(topology).__name__}",
                            what="topology")
    budget.check(budget.estimate(topology, p), limits)
    basis = catmull_rom(p.tension)
    f = loop_frames(topology, p)
    kn = loop_knots(f, p)
    yarns, ids, stitch_yarn, knot1 = _assemble(topology, f, kn, p)
    missing = np.nonzero(stitch_yarn < 0)[0]
    if missing.size:
        raise GeometryError("loop is not listed in any row", what="topology.rows", where=f"loop {missing[0]}")
    # plain tyings are clear from the layout alone (>= 2.19 radii): relax only when some loop is special
    special = _special_loops(topology, f, p) if p.relax_iterations > 0 else None
    if special is not None and special.any():
        # the special loops' control points (and their neighbourhood, inside relax) are where points may move
        sizes = np.array([len(y) for y in yarns])
        offs = np.concatenate([[0], np.cumsum(sizes)])
        g1 = offs[stitch_yarn[special]] + knot1[special]
        focus = np.zeros(offs[-1], bool)
        focus[(g1[:, None] + np.arange(-1, 10)).reshape(-1)] = True
        yarns, _, _ = relax_clearance(yarns, p.tension, p.yarn_radius, iterations=p.relax_iterations,
                                      focus=focus)
    sizes = np.array([len(y) for y in yarns])
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.uint32)
    n_y = len(yarns)
    seg_begin = (knot1 - 1).astype(np.uint32)
    # bonding points: bottom-left, top-left, top-right, bottom-right (by x), from the assembled points
    q = np.concatenate(yarns, axis=0)
    g1 = offsets[stitch_yarn] + knot1
    left_first = f.direction > 0
    bl = np.where(left_first, g1, g1 + 8); br = np.where(left_first, g1 + 8, g1)
    tl = np.where(left_first, g1 + 2, g1 + 6); tr = np.where(left_first, g1 + 6, g1 + 2)
    bp = np.stack([q[bl], q[tl], q[tr], q[br]], axis=1)
    bbed = np.stack([f.bed_low, f.bed_high, f.bed_high, f.bed_low], axis=1).astype(np.uint8)
    bindings = _bindings(topology, p, yarns, offsets, stitch_yarn, knot1, basis)
    return RestState(
        yarn_mode=p.yarn_mode,
        yarns=tuple(yarns),
        point_offsets=offsets,
        tension=np.full(n_y, p.tension),
        radius=np.full(n_y, p.yarn_radius),
        linear_density=np.full(n_y, p.linear_density),
        yarn_carrier=np.array([c for c, _ in ids], dtype=np.int32),
        yarn_row=np.array([r for _, r in ids], dtype=np.int32),
        stitch_loop=np.arange(len(topology.loops), dtype=np.int32),
        stitch_yarn=stitch_yarn.astype(np.uint32),
        stitch_row=np.array([l.row for l in topology.loops], dtype=np.int32),
        stitch_segment_begin=seg_begin,
        stitch_segment_end=(seg_begin + 8).astype(np.uint32),
        bonding_points=bp,
        bonding_bed=bbed,
        bindings=bindings,
        needle_pitch=p.needle_pitch,
        bed_spacing=p.bed_spacing,
        course_spacing=p.course_spacing,
        params=p,
    )


_BINDING_FIELDS = ("row_offsets", "point_index", "weight", "constraint_pull", "contact_yarn_a",
                   "contact_segment_a", "contact_u_a", "contact_yarn_b", "contact_segment_b", "contact_u_b",
                   "spring_offsets", "spring_point_index", "spring_weight", "spring_rest_length",
                   "spring_stiffness")


def to_fields(rest: RestState) -> dict:
    """Message fields of knit_interfaces/RestState (without header/generation stamps): numpy arrays (float64,
    int64; copies, flattened row-major), nested dicts for ``yarns`` (YarnArray) and ``bindings`` (Bindings). Not
    lists: a 20x20 jersey's 30,000 numbers cost about 8 ms as Python lists, there and back."""
    def f(x):
        return np.asarray(x).astype(np.float64).reshape(-1)

    def i(x):
        return np.asarray(x).astype(np.int64).reshape(-1)
    return {
        "yarn_mode": rest.yarn_mode,
        "yarns": {
            "point_offsets": i(rest.point_offsets),
            "points": f(rest.points),
            "velocities": np.zeros(0),
            "tension": f(rest.tension),
            "radius": f(rest.radius),
            "linear_density": f(rest.linear_density),
            "yarn_carrier": i(rest.yarn_carrier),
            "yarn_row": i(rest.yarn_row),
        },
        "stitch_loop": i(rest.stitch_loop),
        "stitch_yarn": i(rest.stitch_yarn),
        "stitch_row": i(rest.stitch_row),
        "stitch_segment_begin": i(rest.stitch_segment_begin),
        "stitch_segment_end": i(rest.stitch_segment_end),
        "bonding_points": f(rest.bonding_points),
        "bonding_bed": i(rest.bonding_bed),
        "bindings": {name: _binding_field(getattr(rest.bindings, name)) for name in _BINDING_FIELDS},
        "needle_pitch": float(rest.needle_pitch),
        "bed_spacing": float(rest.bed_spacing),
        "course_spacing": float(rest.course_spacing),
    }


def _binding_field(x) -> np.ndarray:
    a = np.asarray(x)
    return (a.astype(np.float64) if a.dtype.kind == "f" else a.astype(np.int64)).reshape(-1)
