"""Where the tool goes, as rows: a G-code program's moves written into the toolpath's columns.

Positions are kept in the program's frame (file units; :mod:`pmcam.toolpath.gcode.frames`
turns them into the workpiece frame as a row is written); the tool axis is kept in the
workpiece frame. Under TCP control a move that turns rotary axes interpolates their angles
linearly (as LinuxCNC, Sinumerik ORIAXES and Heidenhain PATHCTRL AXIS do): where the great
circle between the axes at a move's ends strays from that by more than ``angle_step``, the
move is written as several rows. Under ``G93`` (inverse time) a move's F is 1/minutes and
its feed is its tip path's length times F (LinuxCNC's reading; a move of the rotary axes
alone keeps the feed before it).
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.toolpath.gcode.arcs import PLANES, arc_points, offset_centre, radius_centre
from pmcam.toolpath.gcode.frames import Frame

#: How deep a rotary move is halved at most (2^8 rows from one block).
MOST_HALVINGS = 8


def angle_between(a, b) -> float:
    """The angle between unit vectors a and b (3,), deg."""
    cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    return math.degrees(math.atan2(math.sqrt(sum(c * c for c in cross)), sum(x * y for x, y in zip(a, b))))


class Motion:
    """The geometric state of the program (module docstring) and the rows it writes."""

    def __init__(self, columns, rows, axis, kinematics, angle_step_deg: float):
        self.columns, self.rows = columns, rows
        self.position = [math.nan] * 3              # program frame, file units
        self.axis = axis                            # workpiece frame
        self.kinematics = kinematics                # SourceKinematics or None
        self.angles = {a.letter: math.nan for a in kinematics.axes} if kinematics else {}
        self.angle_step = angle_step_deg
        self.frame = Frame()
        self.frame_tilted, self.frame_identity = False, True     # (the frame's, kept as it is set)
        self.feed = math.nan                        # file units per minute
        self.moved = False
        self.rotary_moves = 0                       # G93 moves of the rotary axes alone

    def emit(self, lineno, point, rapid, axis=None):
        c = self.columns
        for name, value in zip("xyz", point if self.frame_identity else self.frame.to_workpiece(point)):
            c[name].append(float(value))
        for name, value in zip("ijk", axis if axis is not None else self.axis):
            c[name].append(float(value))
        c["feed"].append(self.feed)
        c["rapid"].append(rapid)
        c["lines"].append(lineno)
        self.rows.row_done()
        self.moved = True

    def axis_of(self, angles: dict) -> tuple:
        return self.kinematics.tool_axis([angles[a.letter] for a in self.kinematics.axes])

    def inverse_time_feed(self, length: float, f: float) -> None:
        """The feed of a G93 move of tip path ``length`` (file units) and F (1/min)."""
        if length > 1e-7:
            self.feed = length * f
        else:
            self.rotary_moves += 1

    def line_to(self, lineno, target, rapid, angles=None):
        """A straight move to ``target`` (program frame), its rotary angles to ``angles``
        (under TCP; None: the axis stays)."""
        start, start_angles = list(self.position), dict(self.angles)
        self.position = list(target)
        if angles is None:
            return self.emit(lineno, target, rapid)
        self.angles = dict(angles)
        end_axis = self.axis_of(angles)
        if any(math.isnan(v) for v in start_angles.values()):
            self.axis = end_axis
            return self.emit(lineno, target, rapid)
        for f in self._pieces(start_angles, angles):
            point = [s + (t - s) * f for s, t in zip(start, target)]
            mid = {k: start_angles[k] + (angles[k] - start_angles[k]) * f for k in angles}
            self.emit(lineno, point, rapid, self.axis_of(mid) if f < 1 else end_axis)
        self.axis = end_axis

    def _pieces(self, a0, a1) -> list[float]:
        """Fractions (0, 1] at which the move is written so that the great circle between
        consecutive rows stays within ``angle_step`` of the angles' own path."""
        def deviation(f0, f1):
            x0, x1 = (self.axis_of({k: a0[k] + (a1[k] - a0[k]) * f for k in a1}) for f in (f0, f1))
            mid = self.axis_of({k: a0[k] + (a1[k] - a0[k]) * (f0 + f1) / 2 for k in a1})
            chord = [u + v for u, v in zip(x0, x1)]
            n = math.sqrt(sum(c * c for c in chord))
            return 180.0 if n < 1e-12 else angle_between([c / n for c in chord], mid)
        cuts, todo = [], [(0.0, 1.0, 0)]
        while todo:
            f0, f1, depth = todo.pop()
            if depth < MOST_HALVINGS and deviation(f0, f1) > self.angle_step:
                half = (f0 + f1) / 2
                todo += [(half, f1, depth + 1), (f0, half, depth + 1)]
            else:
                cuts.append(f1)
        return sorted(cuts)

    def arc_points(self, source, lineno, col, target, plane, clockwise, centre, radius, tolerance, absolute):
        """The chords' points (m, 3) of an arc (G2/G3) from here to ``target``; ``centre``: I J K
        as offsets from the start, or as the centre's coordinates where ``absolute``."""
        start = self.position
        if radius is not None:
            c = radius_centre(source, lineno, col, start, target, plane, clockwise, radius)
        else:
            c = offset_centre(source, lineno, col, start, target, plane, centre, absolute)
        u, v, _ = PLANES[plane]
        full = radius is None and math.hypot(target[u] - start[u], target[v] - start[v]) < 1e-12
        return arc_points(start, target, c, plane, clockwise, tolerance, full)

    def follow(self, lineno, points, target) -> None:
        for point in points:
            self.emit(lineno, point, False)
        self.position = list(target)

    def arc_length(self, start, points) -> float:
        return float(np.linalg.norm(np.diff(np.vstack([start, points]), axis=0), axis=1).sum())

    def set_frame(self, frame: Frame) -> None:
        """A new frame: the position known so far re-expressed in it."""
        if not any(math.isnan(v) for v in self.position):
            self.position = list(frame.to_program(self.frame.to_workpiece(self.position)))
        self.frame = frame
        self.frame_tilted, self.frame_identity = frame.tilted, frame.identity

    def set_plane(self, frame: Frame) -> None:
        """A working plane: the frame set, the tool turned to its normal where it is tilted."""
        self.set_frame(frame)
        if self.frame_tilted:
            self.axis = frame.normal()
