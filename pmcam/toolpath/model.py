"""The toolpath model: n rows of tool (TCP) poses in the workpiece frame (shapes and
units in :mod:`pmcam.toolpath`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pmcam.machine.frames import zyz_to_matrix
from pmcam.machine.model import LENGTH_UNITS_M, Machine


@dataclass(frozen=True)
class Toolpath:
    source: str
    positions: np.ndarray
    axes: np.ndarray | None
    euler: np.ndarray | None
    torsion: np.ndarray | None
    feed: np.ndarray
    rapid: np.ndarray
    lines: np.ndarray
    warnings: tuple[str, ...] = field(default=())
    unit: str | None = None          # the length unit the file's numbers were in (None: the machine's)
    format: str | None = None        # what it was read as: csv, apt, or a G-code dialect

    def __len__(self) -> int:
        return self.positions.shape[0]

    @property
    def five_axis(self) -> bool:
        """True when the torsion about the tool axis is free for the planner to choose
        (the one predicate for five-axis input)."""
        return self.axes is not None

    def segments(self) -> list[tuple[int, int]]:
        """(lo, hi) row ranges of the cutting segments: a rapid row starts a new one."""
        starts = np.flatnonzero(self.rapid)
        bounds = sorted(set([0, *starts.tolist(), len(self)]))
        return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]

    def take(self, rows) -> "Toolpath":
        """The toolpath of the given rows (0-based, in order), with a rapid (positioning) move
        to the first row of each run of consecutive rows after the first."""
        rows = np.asarray(rows, dtype=int)
        rapid = np.asarray(self.rapid, dtype=bool)[rows]
        rapid[1:] |= np.diff(rows) != 1
        return self._picked(rows, rapid)

    def _picked(self, index, rapid, positions=None) -> "Toolpath":
        """The rows at ``index`` (m,) with the rapid flags ``rapid`` (m,) and, where given,
        ``positions`` (m, 3) instead of theirs."""
        def pick(a):
            return None if a is None else np.asarray(a)[index]
        return replace(self, positions=pick(self.positions) if positions is None else positions,
                       axes=pick(self.axes), euler=pick(self.euler), torsion=pick(self.torsion),
                       feed=pick(self.feed), rapid=rapid, lines=pick(self.lines))

    def tool_axes(self) -> np.ndarray:
        """(n, 3) unit tool axes, workpiece frame (the third column of the ZYZ rotation where
        the rows give full poses)."""
        if self.axes is not None:
            return np.asarray(self.axes)
        euler = np.asarray(self.euler)
        return zyz_to_matrix(euler[:, 0], euler[:, 1], euler[:, 2])[:, :, 2]

    def linked(self, rows, retract: float) -> tuple["Toolpath", np.ndarray, np.ndarray]:
        """The toolpath of the given rows (0-based, in order) cut in runs of consecutive rows,
        each run entered by a rapid (positioning) move to its first row backed off
        ``retract`` along the tool axis and a straight approach, and left by a straight
        back-off from its last row: the runs meet only away from the part. Returns it, the
        row of this toolpath each of its rows is or backs off from, and which of them are
        backed off (each (m,))."""
        rows = np.asarray(rows, dtype=int)
        starts = np.flatnonzero(np.diff(rows, prepend=-2) != 1)         # each run's first row
        ends = np.append(starts[1:], len(rows)) if len(starts) else starts
        # each run with its first and last row once more, backed off: run k's rows move up
        # by 2k + 1, its entry and exit sit just before and after it
        shift = 2 * np.repeat(np.arange(len(starts)), ends - starts) + 1
        entry, exit_ = starts + 2 * np.arange(len(starts)), ends + 2 * np.arange(len(starts)) + 1
        origin = np.empty(len(rows) + 2 * len(starts), dtype=int)
        origin[np.arange(len(rows)) + shift] = rows
        origin[entry], origin[exit_] = rows[starts], rows[ends - 1]
        backed = np.zeros(len(origin), dtype=bool)
        backed[entry] = backed[exit_] = True
        positions = np.asarray(self.positions, dtype=float)[origin]
        positions[backed] += retract * self.tool_axes()[origin[backed]]
        rapid = np.zeros(len(origin), dtype=bool)
        rapid[entry] = True
        return self._picked(origin, rapid, positions), origin, backed

    @classmethod
    def of_tool_frames(cls, source: str, positions: np.ndarray, euler: np.ndarray) -> "Toolpath":
        """A six-axis path of n tool frames (positions (n, 3), ZYZ angles (n, 3) rad, in
        the workpiece frame) with no feed, all cutting, rows numbered from 0 (a planned
        positioning move)."""
        n = len(positions)
        return cls(source=source, positions=positions, axes=None, euler=euler, torsion=None,
                   feed=np.full(n, np.nan), rapid=np.zeros(n, dtype=bool), lines=np.arange(n))


def unit_scale(units: str | None, machine: Machine) -> float:
    """Factor from toolpath length unit to the machine's (None: the machine's own)."""
    if units is None:
        return 1.0
    return LENGTH_UNITS_M[units] / LENGTH_UNITS_M[machine.length_unit]
