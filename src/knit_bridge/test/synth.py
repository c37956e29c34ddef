"""Synthetic knit-graph messages for the bridge tests (a swatch of row yarns moving in time)."""
from __future__ import annotations

import array

import numpy as np

from builtin_interfaces.msg import Time
from knit_interfaces.msg import RestState, SimDiagnostics, Status, Topology, YarnState
from rosgraph_msgs.msg import Clock

PITCH = 0.004      # m
COURSE = 0.0035    # m
RADIUS = 0.0008    # m


def _d(a):
    return array.array('d', np.ascontiguousarray(a, np.float64).tobytes())


def _stamp(t: float) -> Time:
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def yarn_lengths(n_yarns: int, n_pts) -> list[int]:
    """n_pts: one count for all yarns, or a sequence cycled over the yarns (ragged swatch)."""
    if isinstance(n_pts, int):
        return [n_pts] * n_yarns
    return [int(n_pts[i % len(n_pts)]) for i in range(n_yarns)]


def control_points(n_yarns: int, n_pts, t: float = 0.0) -> list[np.ndarray]:
    """Per yarn (n_i, 3): row yarns along x, stacked in y, a wave in z whose amplitude grows with t."""
    out = []
    for i, n in enumerate(yarn_lengths(n_yarns, n_pts)):
        x = np.arange(n) * PITCH / 8
        y = np.full(n, i * COURSE)
        z = (0.001 + 0.002 * t) * np.sin(x / PITCH * 2 * np.pi + i)
        out.append(np.stack([x, y, z], axis=-1))
    return out


def fill_yarns(ya, pts: list, velocities: bool):
    ny = len(pts)
    n = np.array([len(p) for p in pts])
    flat = np.concatenate(pts).reshape(-1)
    ya.point_offsets = array.array('I', np.concatenate([[0], np.cumsum(n)]).astype(np.uint32).tobytes())
    ya.points = _d(flat)
    ya.velocities = _d(np.zeros(flat.size)) if velocities else array.array('d')
    ya.tension = _d(np.full(ny, 0.5))
    ya.radius = _d(np.full(ny, RADIUS))
    ya.linear_density = _d(np.full(ny, 3e-4))
    ya.yarn_carrier = array.array('i', [1] * ny)
    ya.yarn_row = array.array('i', list(range(ny)))


def topology(generation: int = 1, text: str = 'k20\np20\n') -> Topology:
    m = Topology()
    m.header.stamp = _stamp(1.0)
    m.generation = generation
    m.source = '<text>'
    m.format = 'alphabet'
    m.pattern_text = text
    m.gauge = 12.0
    m.needle_count = 20
    m.loop_row = array.array('i', [0, 0, 1, 1])
    m.loop_needle = array.array('i', [0, 1, 0, 1])
    m.through_child = array.array('I', [2, 3])
    m.through_parent = array.array('I', [0, 1])
    m.row_direction = array.array('b', [1, -1])
    return m


def rest_state(n_yarns: int, n_pts, generation: int = 1) -> RestState:
    m = RestState()
    m.header.stamp = _stamp(1.0)
    m.generation = generation
    m.topology_generation = 1
    m.yarn_mode = 'per_row'
    pts = control_points(n_yarns, n_pts, 0.0)
    fill_yarns(m.yarns, pts, velocities=False)
    bp = np.concatenate([p[1:-1:4] for p in pts])
    m.bonding_points = _d(bp.reshape(-1))
    m.bonding_bed = array.array('B', [i % 2 for i in range(len(bp))])
    lens = yarn_lengths(n_yarns, n_pts)
    ya, sa = [], []
    for i in range(n_yarns - 1):
        nseg = min(lens[i], lens[i + 1]) - 3
        s = np.arange(0, nseg, 4)
        ya.append(np.full(len(s), i))
        sa.append(s)
    ya, sa = np.concatenate(ya), np.concatenate(sa)
    m.bindings.contact_yarn_a = array.array('I', ya.astype(np.uint32).tobytes())
    m.bindings.contact_segment_a = array.array('I', sa.astype(np.uint32).tobytes())
    m.bindings.contact_u_a = _d(np.full(len(ya), 0.5))
    m.bindings.contact_yarn_b = array.array('I', (ya + 1).astype(np.uint32).tobytes())
    m.bindings.contact_segment_b = array.array('I', sa.astype(np.uint32).tobytes())
    m.bindings.contact_u_b = _d(np.full(len(ya), 0.5))
    m.needle_pitch = PITCH
    m.course_spacing = COURSE
    return m


def yarn_state(n_yarns: int, n_pts, t: float, rest_generation: int = 1) -> YarnState:
    m = YarnState()
    m.header.stamp = _stamp(t)
    m.rest_generation = rest_generation
    m.sim_time = float(t)
    fill_yarns(m.yarns, control_points(n_yarns, n_pts, t), velocities=True)
    return m


EFFECTS = ['stretch', 'bend', 'twist', 'collision', 'gravity']


def diagnostics(t: float, step: int = 0) -> SimDiagnostics:
    m = SimDiagnostics()
    m.header.stamp = _stamp(t)
    m.sim_time = float(t)
    m.dt = 1e-3
    m.integrator = 'implicit_euler'
    m.steps = step
    m.constraint_residual = 1e-6 * (1 + t)
    m.kinetic_energy = 1e-5 * t
    m.effect_names = list(EFFECTS)
    m.effect_energy = _d(np.arange(1, len(EFFECTS) + 1) * 1e-4 * (1 + t))
    m.effect_time = _d(np.full(len(EFFECTS), 1e-4))
    m.step_wall_time = 2e-3
    m.real_time_factor = 0.5
    return m


def status(node: str = 'synthetic', level: int = Status.OK, message: str = 'ok', code: str = '') -> Status:
    m = Status()
    m.node = node
    m.level = level
    m.code = code
    m.message = message
    m.source = '<text>'
    m.generation = 1
    return m


def clock(t: float) -> Clock:
    return Clock(clock=_stamp(t))
