"""Rerun logging of the knit graph's messages: the ONE function used by the live bridge and bag2rrd.

No rclpy: messages are duck-typed (rclpy message objects, or anything with the same attribute
names; array fields may be array.array, numpy arrays or lists). All geometry is vectorized
(numpy + a prebuilt Arrow ListArray for the ragged line strips).

Entities
    /world                      static ViewCoordinates (right-handed, Y up: wales run up +y), metres
    /world/yarns                LineStrips3D; colour per yarn, or per spline segment by strain
    /world/contacts             Points3D, binding contact points evaluated on the current state
    /world/rest/bonding_points  Points3D, RestState.bonding_points (front/back bed colours)
    /world/rest/yarns           LineStrips3D of the rest state (hidden in the default blueprint)
    /stats/energy/<effect>      Scalars per SimDiagnostics.effect_names, plus /stats/energy/kinetic
    /stats/residual/constraint  Scalars, max |C(q)| (m)
    /stats/perf/{real_time_factor,dt,step_wall_time}
    /status                     TextLog of Status messages and of the bridge's own input errors
    /topology                   TextDocument: pattern summary and text
Timelines: ``sim_time`` (duration, from YarnState/SimDiagnostics.sim_time; other messages are
stamped with the last known sim time) and ``frame`` (sequence, +1 per YarnState).
"""
from __future__ import annotations

import re

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from knit_ros import limits as budgets
from knit_spline import cardinal_weights, combine, params, stacked_segments
from knit_ros import topics as _topics  # the graph's topic names and QoS, plain data

APP_ID = 'knit_twin'
# SimDiagnostics.effect_names ends with the solver's phases (knit_sim.newton.SolverData.PHASES)
SOLVER_PHASES = ('assembly', 'factorization', 'solve', 'line_search', 'linear_solve')

TOPIC_TOPOLOGY = _topics.TOPOLOGY
TOPIC_REST = _topics.REST_STATE
TOPIC_YARN = _topics.YARN_STATE
TOPIC_DIAG = _topics.SIM_DIAGNOSTICS
TOPIC_STATUS = _topics.STATUS
TOPIC_CLOCK = _topics.CLOCK
TOPIC_MARKERS = _topics.MARKERS
TOPIC_TYPES = {t: _topics.TYPES[t] for t in (TOPIC_TOPOLOGY, TOPIC_REST, TOPIC_YARN, TOPIC_DIAG, TOPIC_STATUS,
                                             TOPIC_CLOCK, TOPIC_MARKERS)}
# -- followed machine (knit_machine): faults marked on the fabric, machine state plotted (machine_view.py)
from . import machine_view  # noqa: E402
TOPIC_TYPES.update(machine_view.TOPIC_TYPES)
MACHINE_TOPICS = tuple(machine_view.TOPIC_TYPES)
# --
VISUAL_TOPICS = (TOPIC_TOPOLOGY, TOPIC_REST, TOPIC_YARN, TOPIC_DIAG, TOPIC_STATUS) + MACHINE_TOPICS

# list<fixed_size_list<float not null>[3] not null>, written out (the rerun constant is private)
STRIP_TYPE = pa.list_(pa.field('item', pa.list_(pa.field('item', pa.float32(), nullable=False), 3),
                               nullable=False))

PALETTE = np.array([  # 0xRRGGBBAA, colour-blind friendly-ish, cycled per yarn
    0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0xD62728FF, 0x9467BDFF, 0x8C564BFF,
    0xE377C2FF, 0x17BECFFF, 0xBCBD22FF, 0x7F7F7FFF], dtype=np.uint32)
BED_COLORS = np.array([0xFFD700FF, 0x00CED1FF], dtype=np.uint32)  # front, back
CONTACT_COLOR = 0xFF00FFFF


class InputError(ValueError):
    """A message the bridge cannot draw; the text names topic, field and index."""

    code = 'bad_input'


class InputLimitError(InputError):
    """A message over one of the bridge's size budgets (knit_ros.limits.BRIDGE); refused before any work."""

    code = 'limit_exceeded'


def _np(x, dtype) -> np.ndarray:
    return np.asarray(x, dtype=dtype)


def entity_name(s: str) -> str:
    return re.sub(r'[^A-Za-z0-9_\-]', '_', s) or '_'


# ---------------------------------------------------------------- geometry (pure numpy)

class YarnGeometry:
    """Validated, flattened yarn arrays of a YarnArray."""

    def __init__(self, yarns, where: str):
        off = _np(yarns.point_offsets, np.int64)
        pts = _np(yarns.points, np.float64)
        if off.ndim != 1 or len(off) < 1:
            raise InputError(f'{where}: yarns.point_offsets is empty')
        ny = len(off) - 1
        if off[0] != 0 or np.any(np.diff(off) < 0):
            raise InputError(f'{where}: yarns.point_offsets must start at 0 and not decrease')
        if len(pts) != 3 * off[-1]:
            raise InputError(f'{where}: yarns.points has {len(pts)} values, expected 3 * '
                             f'point_offsets[-1] = {3 * off[-1]}')
        n = np.diff(off)
        short = np.flatnonzero(n < 4)
        if len(short):
            raise InputError(f'{where}: yarn {short[0]} has {n[short[0]]} control points, '
                             f'a spline yarn needs at least 4')
        bad = np.flatnonzero(~np.isfinite(pts))
        if len(bad):
            p = bad[0] // 3
            y = int(np.searchsorted(off, p, side='right') - 1)
            raise InputError(f'{where}: non-finite control point {p} (yarn {y}, value {pts[bad[0]]})')
        tension = _np(yarns.tension, np.float64)
        radius = _np(yarns.radius, np.float64)
        if len(tension) == 0:
            tension = np.full(ny, 0.5)
        if len(tension) != ny or len(radius) != ny:
            raise InputError(f'{where}: tension ({len(tension)}) and radius ({len(radius)}) '
                             f'need one value per yarn ({ny})')
        if not (np.all(np.isfinite(tension)) and np.all((tension > 0) & (tension <= 2))):
            raise InputError(f'{where}: Catmull-Rom tension must be in (0, 2]')
        if not (np.all(np.isfinite(radius)) and np.all(radius > 0)):
            raise InputError(f'{where}: yarn radius must be finite and > 0 (m)')
        self.offsets, self.points, self.tension, self.radius = off, pts.reshape(-1, 3), tension, radius
        self.n_yarns = ny
        self.nseg = n - 3
        self.seg_start, self.seg_yarn = stacked_segments(n)     # global index of q_j, yarn
        self.seg_last = self.seg_start + 4 == off[1:][self.seg_yarn]

    def evaluate(self, seg_start: np.ndarray, seg_yarn: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Points at (segment, u) pairs, any yarns: (...,) -> (..., 3)."""
        return combine(cardinal_weights(u, self.tension[seg_yarn]), self.points, seg_start)

    def sample_segments(self, per_segment: int) -> np.ndarray:
        """Every spline segment sampled at per_segment+1 parameters in [0,1]: (S, K, 3)."""
        w = cardinal_weights(params(per_segment, end=True)[None], self.tension[self.seg_yarn][:, None])  # (S, K, 4)
        q = self.points[self.seg_start[:, None] + np.arange(4)]               # (S, 4, 3): gathered once, not K times
        return np.einsum('skc,scd->skd', w, q)

    def polylines(self, per_segment: int):
        """One polyline per yarn, identical to knit_spline.polyline(basis, points, per_segment): (flat, offsets)."""
        seg = self.sample_segments(per_segment)
        keep = np.ones(seg.shape[:2], bool)
        keep[:, -1] = self.seg_last
        flat = seg[keep]
        lengths = self.nseg * per_segment + 1
        return flat, np.concatenate([[0], np.cumsum(lengths)])


def segment_lengths(seg_pts: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(seg_pts, axis=1), axis=2).sum(axis=1)


def strain_colors(strain: np.ndarray, strain_range: float) -> np.ndarray:
    """Diverging map: blue (compressed) - light grey (rest) - red (stretched), packed RGBA."""
    s = np.clip(strain / strain_range, -1.0, 1.0)
    grey = np.array([220.0, 220.0, 220.0])
    red, blue = np.array([214.0, 39.0, 40.0]), np.array([31.0, 119.0, 180.0])
    a = np.abs(s)[:, None]
    target = np.where(s[:, None] >= 0, red, blue)
    rgb = np.rint(grey + a * (target - grey)).astype(np.uint32)
    return (rgb[:, 0] << 24) | (rgb[:, 1] << 16) | (rgb[:, 2] << 8) | np.uint32(0xFF)


def strip_array(flat: np.ndarray, offsets: np.ndarray) -> pa.ListArray:
    values = pa.array(np.ascontiguousarray(flat, dtype=np.float32).ravel(), pa.float32())
    pts = pa.FixedSizeListArray.from_arrays(values, type=STRIP_TYPE.value_type)
    return pa.ListArray.from_arrays(pa.array(np.asarray(offsets, np.int32)), pts, type=STRIP_TYPE)


def blueprint(bbox=None) -> rrb.Blueprint:
    """Default layout; with the fabric's bounding box ((3,) min, (3,) max, m) the camera faces its front."""
    eye = None
    if bbox is not None:
        lo, hi = (np.asarray(b, float) for b in bbox)
        c, size = 0.5 * (lo + hi), float(np.max(hi - lo))
        # In front of the face (+z), a little below and to the side, wales (+y) up.
        eye = rrb.EyeControls3D(position=c + np.array([0.25, -0.35, 1.5]) * size, look_target=c,
                                eye_up=[0.0, 1.0, 0.0])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name='yarns', origin='/world', contents=['+ /world/**', '- /world/rest/yarns'],
                              eye_controls=eye),
            rrb.Vertical(
                rrb.TimeSeriesView(name='energy (J)', origin='/stats/energy'),
                rrb.TimeSeriesView(name='constraint residual (m)', origin='/stats/residual'),
                rrb.TimeSeriesView(name='performance', origin='/stats/perf'),
                rrb.TimeSeriesView(name='wall time per step by effect (s)', origin='/stats/cost'),
                rrb.TimeSeriesView(name='reaction force (N), displacement (m)', origin='/stats/force'),
                rrb.TextLogView(name='status', origin='/status'),
                row_shares=[3, 2, 2, 2, 2, 2]),
            column_shares=[3, 2]),
        rrb.TimePanel(timeline='sim_time'),
        collapse_panels=True)


# ---------------------------------------------------------------- the logger

class SceneLogger:
    """Turns graph messages into Rerun rows. ``log(topic, msg)`` is the single entry point."""

    def __init__(self, rec: rr.RecordingStream, color_mode: str = 'yarn', show_bindings: bool = True,
                 per_segment: int = 6, strain_range: float = 0.05, max_yarn_rate: float = 0.0,
                 limits: dict | None = None, node: str = ''):
        """max_yarn_rate: at most this many yarn states per simulated second are stored (0 = every one); a
        state after a reset or of a new rest state is always stored. limits: values of the
        knit_ros.limits.BRIDGE parameters (None = defaults); node: who enforces them (for the error text)."""
        if not max_yarn_rate >= 0:
            raise ValueError(f'max_yarn_rate must be >= 0 (1/s), got {max_yarn_rate!r}')
        self.max_yarn_rate = float(max_yarn_rate)
        self.limits = dict(limits or {})
        self.node = node
        self._last_yarn = None      # (rest generation, sim_time) of the last stored yarn state
        self.skipped = 0            # yarn states thinned out by max_yarn_rate
        if color_mode not in ('yarn', 'strain'):
            raise ValueError(f"color_mode must be 'yarn' or 'strain', got {color_mode!r}")
        if per_segment < 1:
            raise ValueError('per_segment must be >= 1')
        self.rec = rec
        self.color_mode = color_mode
        self.show_bindings = bool(show_bindings)
        self.per_segment = int(per_segment)
        self.strain_range = float(strain_range)
        self.frame = -1
        self.sim_time = 0.0
        self.rest = None            # (generation, YarnGeometry, rest segment lengths, bindings)
        self.rest_contacts = None
        self._static_done = False
        self.counts: dict[str, int] = {}
        self._warned: set[str] = set()
        self.machine = machine_view.MachineView(rec)
        self._aimed_size = 0.0      # m, size of the fabric the default camera was aimed at

    # -- time
    def _stamp(self):
        self.rec.set_time('frame', sequence=max(self.frame, 0))
        self.rec.set_time('sim_time', duration=float(self.sim_time))

    def _static(self):
        if not self._static_done:
            self.rec.log('/world', rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
            self._static_done = True

    def new_part(self) -> None:
        """The sinks moved to a new .rrd part: log the static rows into it again."""
        self._static_done = False

    def log(self, topic: str, msg) -> None:
        """Log one message. Raises InputError (after logging it to /status) for bad input."""
        handler = {TOPIC_TOPOLOGY: self.log_topology, TOPIC_REST: self.log_rest_state,
                   TOPIC_YARN: self.log_yarn_state, TOPIC_DIAG: self.log_diagnostics,
                   TOPIC_STATUS: self.log_status, machine_view.TOPIC_FAULT: self.log_machine_fault,
                   machine_view.TOPIC_ROW_DONE: self.log_row_done,
                   machine_view.TOPIC_STATE: self.log_machine_state}.get(topic)
        if handler is None:
            return
        self._static()
        try:
            if topic in (TOPIC_REST, TOPIC_YARN):  # size budgets, from the sequence lengths only
                try:
                    budgets.check_all(budgets.yarn_counts(msg), budgets.BRIDGE, self.limits, node=self.node,
                                      where=topic)
                except budgets.LimitExceeded as e:
                    raise InputLimitError(str(e)) from None
            if topic == TOPIC_YARN and self._thinned(msg):
                return  # not stored, not counted
            handler(msg)
        except InputError as e:
            self.log_error(str(e))
            raise
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def log_error(self, text: str, level: str = 'ERROR') -> None:
        self._stamp()
        self.rec.log('/status', rr.TextLog(f'[knit_bridge] {text}', level=level))

    def log_topology(self, msg) -> None:
        self._stamp()
        n_loops = len(msg.loop_row)
        rows = len(msg.row_direction)
        text = (f'# Topology generation {msg.generation}\n\n'
                f'source `{msg.source}`, format {msg.format}, {n_loops} loops, {rows} rows, '
                f'{msg.needle_count} needles from {msg.min_needle}, '
                f'{len(msg.through_child)} pull-throughs, gauge {msg.gauge:g}/in\n\n'
                f'```\n{msg.pattern_text}\n```\n')
        self.rec.log('/topology', rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN))

    def log_rest_state(self, msg) -> None:
        where = f'{TOPIC_REST} generation {msg.generation}'
        geo = YarnGeometry(msg.yarns, where)
        seg = geo.sample_segments(self.per_segment)
        bp = _np(msg.bonding_points, np.float64)
        if len(bp) % 3:
            raise InputError(f'{where}: bonding_points has {len(bp)} values, not a multiple of 3')
        bp = bp.reshape(-1, 3)
        if not np.all(np.isfinite(bp)):
            raise InputError(f'{where}: non-finite bonding point')
        b = msg.bindings
        ca = [_np(b.contact_yarn_a, np.int64), _np(b.contact_segment_a, np.int64), _np(b.contact_u_a, float)]
        cb = [_np(b.contact_yarn_b, np.int64), _np(b.contact_segment_b, np.int64), _np(b.contact_u_b, float)]
        contacts = None
        if len(ca[0]):
            if len({len(a) for a in ca + cb}) != 1:
                raise InputError(f'{where}: bindings.contact_* arrays differ in length')
            yarn = np.concatenate([ca[0], cb[0]])
            segj = np.concatenate([ca[1], cb[1]])
            u = np.concatenate([ca[2], cb[2]])
            if np.any(yarn < 0) or np.any(yarn >= geo.n_yarns):
                raise InputError(f'{where}: binding contact names yarn outside 0..{geo.n_yarns - 1}')
            if np.any(segj < 0) or np.any(segj >= geo.nseg[yarn]):
                k = int(np.flatnonzero((segj < 0) | (segj >= geo.nseg[yarn]))[0])
                raise InputError(f'{where}: binding contact {k % len(ca[0])} names segment {segj[k]} '
                                 f'of yarn {yarn[k]} which has {geo.nseg[yarn[k]]} segments')
            if not np.all(np.isfinite(u)):
                raise InputError(f'{where}: non-finite binding contact parameter u')
            contacts = (yarn, segj, np.clip(u, 0.0, 1.0))
        pts = _np(msg.yarns.points, np.float64).reshape(-1, 3)
        size = float(np.max(pts.max(axis=0) - pts.min(axis=0))) if len(pts) else 0.0
        if self.rest is None or size > 1.25 * self._aimed_size:  # first fabric, or it grew (a followed machine):
            self._aimed_size = size                                # aim the default camera at it
            self.rec.send_blueprint(blueprint((pts.min(axis=0), pts.max(axis=0))), make_active=False,
                                    make_default=True)
        self.rest = (int(msg.generation), geo, segment_lengths(seg))
        self.rest_contacts = contacts
        self.machine.on_rest_state(msg, geo.offsets)
        self._stamp()
        flat, offs = geo.polylines(self.per_segment)
        self.rec.log('/world/rest/yarns', rr.LineStrips3D(
            strip_array(flat, offs), radii=geo.radius.astype(np.float32),
            colors=PALETTE[np.arange(geo.n_yarns) % len(PALETTE)]))
        if len(bp) and self.show_bindings:
            bed = _np(msg.bonding_bed, np.int64)
            colors = BED_COLORS[np.clip(bed, 0, 1)] if len(bed) == len(bp) else BED_COLORS[0]
            self.rec.log('/world/rest/bonding_points', rr.Points3D(
                bp, radii=np.float32(0.6 * np.median(geo.radius)), colors=colors))

    def log_yarn_state(self, msg) -> None:
        where = f'{TOPIC_YARN} sim_time {msg.sim_time}'
        if not np.isfinite(msg.sim_time):
            raise InputError(f'{where}: sim_time is not finite')
        geo = YarnGeometry(msg.yarns, where)
        self.frame += 1
        self.sim_time = float(msg.sim_time)
        self._stamp()
        radius = geo.radius.astype(np.float32)
        rest_ok = (self.rest is not None and len(self.rest[2]) == len(geo.seg_yarn)
                   and np.array_equal(self.rest[1].nseg, geo.nseg))
        if self.color_mode == 'strain' and rest_ok:
            seg = geo.sample_segments(self.per_segment)
            strain = segment_lengths(seg) / np.maximum(self.rest[2], 1e-12) - 1.0
            k = seg.shape[1]
            offs = np.arange(len(seg) + 1) * k
            strips = strip_array(seg.reshape(-1, 3), offs)
            self.rec.log('/world/yarns', rr.LineStrips3D(
                strips, radii=radius[geo.seg_yarn], colors=strain_colors(strain, self.strain_range)))
        else:
            if self.color_mode == 'strain' and 'strain' not in self._warned:
                self._warned.add('strain')
                self.log_error(f'{where}: no matching rest state yet; colouring per yarn', 'WARN')
            flat, offs = geo.polylines(self.per_segment)
            self.rec.log('/world/yarns', rr.LineStrips3D(
                strip_array(flat, offs), radii=radius,
                colors=PALETTE[np.arange(geo.n_yarns) % len(PALETTE)]))
        if self.show_bindings and self.rest_contacts is not None and rest_ok:
            yarn, segj, u = self.rest_contacts
            start = geo.offsets[:-1][yarn] + segj
            pos = geo.evaluate(start, yarn, u)
            self.rec.log('/world/contacts', rr.Points3D(
                pos, radii=np.float32(0.5 * np.median(radius)), colors=np.uint32(CONTACT_COLOR)))
        if rest_ok:
            self.machine.on_yarn_state(geo.points, geo.offsets, float(np.median(radius)))

    def _thinned(self, msg) -> bool:
        """True when max_yarn_rate drops this state (too soon after the last stored one of the same model)."""
        key = (int(getattr(msg, 'rest_generation', 0)), float(msg.sim_time))
        last = self._last_yarn
        if (self.max_yarn_rate > 0 and last is not None and key[0] == last[0]
                and 0.0 <= key[1] - last[1] < 1.0 / self.max_yarn_rate - 1e-9):
            self.skipped += 1
            return True
        self._last_yarn = key
        return False

    def log_diagnostics(self, msg) -> None:
        where = f'{TOPIC_DIAG} sim_time {msg.sim_time}'
        names = list(msg.effect_names)
        energy = _np(msg.effect_energy, np.float64)
        if len(names) != len(energy):
            raise InputError(f'{where}: {len(names)} effect_names but {len(energy)} effect_energy values')
        if np.isfinite(msg.sim_time):
            self.sim_time = float(msg.sim_time)
        self._stamp()
        for name, e in zip(names, energy):
            if name not in SOLVER_PHASES:          # the solver's phases carry a cost, no energy
                self.rec.log(f'/stats/energy/{entity_name(name)}', rr.Scalars(float(e)))
        cost = _np(msg.effect_time, np.float64)
        if len(cost) == len(names):  # what each effect (and the solver) costs per step, s
            for name, c in zip(names, cost):
                self.rec.log(f'/stats/cost/{entity_name(name)}', rr.Scalars(float(c)))
        self.rec.log('/stats/energy/kinetic', rr.Scalars(float(msg.kinetic_energy)))
        self.rec.log('/stats/residual/constraint', rr.Scalars(float(msg.constraint_residual)))
        self.rec.log('/stats/perf/real_time_factor', rr.Scalars(float(msg.real_time_factor)))
        self.rec.log('/stats/perf/dt', rr.Scalars(float(msg.dt)))
        self.rec.log('/stats/perf/step_wall_time', rr.Scalars(float(msg.step_wall_time)))
        force = _np(msg.reaction_force, np.float64)
        rnames = list(msg.reaction_names)
        if len(force) != 3 * len(rnames):
            raise InputError(f'{where}: {len(rnames)} reaction_names but {len(force)} reaction_force values')
        for name, f in zip(rnames, force.reshape(-1, 3)):
            for axis, value in zip('xyz', f):
                self.rec.log(f'/stats/force/{entity_name(name)}/{axis}', rr.Scalars(float(value)))
        disp = _np(msg.prescribed_displacement, np.float64)
        for k, d in enumerate(disp.reshape(-1, 3)):
            self.rec.log(f'/stats/force/displacement_{k}/norm', rr.Scalars(float(np.linalg.norm(d))))

    def log_status(self, msg) -> None:
        self._stamp()
        level = {0: 'INFO', 1: 'WARN', 2: 'ERROR'}.get(int(msg.level), 'ERROR')
        loc = ''
        if msg.source:
            loc = f' ({msg.source}' + (f':{msg.line}' if msg.line else '') + \
                  (f':{msg.column}' if msg.column else '') + ')'
        code = f' {msg.code}:' if msg.code else ''
        self.rec.log('/status', rr.TextLog(f'[{msg.node}]{code} {msg.message}{loc}', level=level))

    # -- followed machine
    def log_machine_fault(self, msg) -> None:
        self._stamp()
        level = 'WARN' if int(msg.severity) == 0 else 'ERROR'
        self.rec.log('/status', rr.TextLog(self.machine.on_fault(msg), level=level))

    def log_row_done(self, msg) -> None:
        self._stamp()
        self.rec.log('/status', rr.TextLog(f'[machine] row {msg.row} done: {msg.loops} loops'
                                           + (' (last row)' if msg.last_row else ''), level='INFO'))

    def log_machine_state(self, msg) -> None:
        self._stamp()
        self.machine.on_state(msg)
