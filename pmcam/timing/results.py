"""Timing settings and what the time parameterisation produces.

Units: seconds; actuator positions in the machine length unit, velocities per second,
accelerations per second squared; feeds in length units per minute in settings and
reports. N samples, 7 actuators, k gridpoints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pmcam.files import arrays as store
from pmcam.timing.blend import REVERSAL_DEG


@dataclass(frozen=True)
class TimingSettings:
    feed: float | None = None          # length units per minute; None: the file's, else the machine's
    tolerance: float = 0.001           # largest TCP deviation from the programmed path, length unit
    angle_tolerance: float = 0.1       # largest tool-axis deviation from the programmed path, deg
    blend_max_deg: float = REVERSAL_DEG   # sharpest corner blended (actuator-space turn, deg;
                                          # beyond REVERSAL_DEG, a reversal, always a stop)
    rate: float = 1000.0               # output samples per second
    margin: float = 0.995              # share of each velocity, acceleration and jerk limit planned for
    check_step: float = 0.005          # seconds between checks of a positioning move
    jerk_iterations: int = 5           # re-linearisations of the jerk rows (see pmcam.timing.jerk)
    lp_window: int = 2000              # gridpoints per linear program; its last fifth, discarded,
                                       # must exceed any stopping distance (see pmcam.timing.jerk)


@dataclass
class Samples:
    """Sampled trajectory: t (N,), position, velocity, acceleration (N, 7); ``row`` (N,)
    the toolpath row being cut (fractional, NaN during positioning moves)."""
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    row: np.ndarray

    FIELDS = ("t", "position", "velocity", "acceleration", "row")

    @staticmethod
    def concatenate(parts: list["Samples"]) -> "Samples":
        """The parts one after the other (the join sample once), in :mod:`pmcam.files.arrays` arrays."""
        parts = [p for p in parts if len(p.t)]
        total = sum(len(p.t) for p in parts) - max(len(parts) - 1, 0)
        out = Samples(store.empty(total), store.empty((total, 7)), store.empty((total, 7)),
                      store.empty((total, 7)), store.empty(total))
        at, offset = 0, 0.0
        for i, part in enumerate(parts):
            start = 1 if i else 0
            for a, b in store.chunks(start, len(part.t)):
                j = at + a - start
                out.t[j:j + b - a] = part.t[a:b] + offset
                for name in Samples.FIELDS[1:]:
                    getattr(out, name)[j:j + b - a] = getattr(part, name)[a:b]
            at += len(part.t) - start
            offset += part.t[-1]
        return out

    def take(self, rows: np.ndarray) -> "Samples":
        """The samples at sorted indices ``rows``, in memory (:func:`pmcam.files.arrays.take`)."""
        return Samples(*(store.take(getattr(self, f), rows) for f in Samples.FIELDS))


@dataclass
class MoveReport:
    kind: str                 # "cut", "positioning" or "reconfiguration"
    first_row: int | None     # 0-based rows; None for the rest configuration
    last_row: int | None
    duration: float
    optimum: float            # velocity- and acceleration-limited duration (cuts, replaced moves)
    replaced: bool = False    # a positioning move replaced by a path through feasible poses


@dataclass
class Timed:
    """One timed path: its samples, durations (s), and the gridpoints' profile.

    grid_s, grid_sd (k,): path parameter and s_dot at the gridpoints; grid_rows (k,) the
    toolpath row of each (fractional where densified); binding (k,) the binding limit's
    index (:data:`pmcam.timing.feed.LIMIT_NAMES`)."""
    samples: Samples
    optimum: float
    duration: float
    grid_s: np.ndarray
    grid_sd: np.ndarray
    grid_rows: np.ndarray
    binding: np.ndarray
    executed_at_feed: float = 1.0                 # share of the executed time at the commanded feed
    executed_slow_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    alpha_ends: tuple = (0.0, 0.0)                # centre-limb angles at the ends (positioning paths)


@dataclass
class TimingResult:
    samples: Samples
    moves: list[MoveReport]
    cycle_time: float
    cutting_time: float
    cutting_optimum: float
    feed_share: float                     # share of cutting time at the commanded feed
    reductions: list                      # rows where the feed was reduced, with the binding limit
    max_tcp_deviation: float
    densified: int = 0                    # samples inserted to keep the TCP on the path
    max_axis_deviation: float = 0.0       # deg: the tool axis's largest deviation from the programmed one
    blends: int = 0                       # corners rounded within the tolerances
    stops: int = 0                        # corners where the cut stops (reversals, no blend within them)
    warnings: list = field(default_factory=list)
    notices: list = field(default_factory=list)    # (seconds from the start, text): what the plan did
