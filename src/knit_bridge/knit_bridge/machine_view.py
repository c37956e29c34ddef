"""Rerun view of a followed machine: faulty stitches marked on the fabric, machine state plotted. No rclpy.

A fault names a row and a needle; the stitch marked is the rest state's stitch of that row (or of the row
below: a dropped stitch's loop was never formed, the loop that fell is one row down) nearest to the needle, and the
marker follows that stitch's control points in every yarn state.
"""
from __future__ import annotations

import numpy as np
import rerun as rr

TOPIC_FAULT = '/knit/machine/fault'
TOPIC_ROW_DONE = '/knit/machine/row_done'
TOPIC_STATE = '/knit/machine/state'
TOPIC_TYPES = {TOPIC_FAULT: 'knit_interfaces/msg/MachineFault', TOPIC_ROW_DONE: 'knit_interfaces/msg/RowDone',
               TOPIC_STATE: 'knit_interfaces/msg/MachineState'}
FAULT_COLOR = np.uint32(0xFF2020FF)
SEVERITY = ('WARNING', 'RECOVERABLE', 'CRITICAL', 'FATAL')
STATES = ('DISCONNECTED', 'IDLE', 'READY', 'KNITTING', 'PAUSED', 'ERROR', 'DONE', 'TEST')


class MachineView:
    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.faults: list[tuple[int, int, str]] = []   # (row, needle, label)
        self.stitches = None   # (row, yarn, begin, end, centre xy (S, 2)) of the current rest state
        self.marks: list[tuple[int, str]] = []          # (stitch index, label) on the current rest state

    def on_rest_state(self, msg, n_points_per_yarn_offset: np.ndarray) -> None:
        row = np.asarray(msg.stitch_row, np.int64)
        bp = np.asarray(msg.bonding_points, np.float64).reshape(-1, 3)
        if len(bp) != 4 * len(row) or not len(row):
            self.stitches = None
            return
        centre = bp.reshape(-1, 4, 3)[:, :, :2].mean(axis=1)
        self.stitches = (row, np.asarray(msg.stitch_yarn, np.int64), np.asarray(msg.stitch_segment_begin, np.int64),
                         np.asarray(msg.stitch_segment_end, np.int64), centre, float(msg.needle_pitch),
                         float(msg.course_spacing))
        self._resolve()

    def on_fault(self, msg) -> str:
        sev = SEVERITY[msg.severity] if msg.severity < len(SEVERITY) else str(msg.severity)
        where = f'row {msg.row}' + (f', needle {"fb"[min(msg.bed, 1)]}{msg.needle}' if msg.has_needle else '')
        text = f'[machine] {sev} {msg.code} at {where}: {msg.message}'
        if msg.has_needle and msg.row >= 0:
            self.faults.append((int(msg.row), int(msg.needle), f'{msg.code} r{msg.row} n{msg.needle}'))
            self._resolve()
        return text

    def _resolve(self) -> None:
        if self.stitches is None:
            return
        row, _, _, _, centre, pitch, course = self.stitches
        self.marks = []
        for r, n, label in self.faults:
            cand = np.flatnonzero((row == r) | (row == r - 1))
            if not len(cand):
                continue
            target = np.array([n * pitch, r * course])
            k = cand[np.argmin(np.linalg.norm(centre[cand] - target, axis=1))]
            self.marks.append((int(k), label))

    def on_yarn_state(self, points: np.ndarray, offsets: np.ndarray, radius: float) -> None:
        """Log the markers on the current control points (N, 3); nothing when there are no faults."""
        if not self.marks or self.stitches is None:
            return
        _, yarn, begin, end, _, _, _ = self.stitches
        pos = []
        for k, _ in self.marks:
            a = offsets[yarn[k]] + begin[k]
            b = min(offsets[yarn[k]] + end[k] + 3, offsets[yarn[k] + 1])
            pos.append(points[a:b].mean(axis=0))
        self.rec.log('/world/faults', rr.Points3D(np.array(pos), radii=np.float32(4.0 * radius),
                                                  colors=FAULT_COLOR, labels=[m[1] for m in self.marks]))

    def on_state(self, msg) -> None:
        self.rec.log('/stats/machine/row', rr.Scalars(float(msg.row)))
        self.rec.log('/stats/machine/carriage_position', rr.Scalars(float(msg.carriage_position)))
        self.rec.log('/stats/machine/state', rr.Scalars(float(msg.state)))
