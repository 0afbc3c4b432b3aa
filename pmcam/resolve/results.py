"""What the resolution produces: per-segment knots and the per-sample choice.

Angles rad; lengths in the machine unit; n samples, K knots of a segment, m alpha cells.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pmcam.files import arrays as store
from pmcam.resolve.grid import KnotSummary
from pmcam.resolve.path import PathPoses
from pmcam.resolve.refine import KnotFrames
from pmcam.resolve.settings import ResolutionSettings
from pmcam.resolve.smooth import knot_curves


@dataclass(frozen=True)
class Entry:
    """The configuration a segment starts cutting in after a reconfiguration at its first
    row, which it shares with the segment before (whose state there the per-sample arrays
    keep): alpha, tau (rad), the platform pose (6,) and the actuators (7,)."""
    alpha: float
    tau: float
    pose: np.ndarray
    actuators: np.ndarray


@dataclass
class SegmentKnots:
    """Knots of one cutting segment (samples lo..hi-1) with the grid summary for maps.

    - s, alpha, tau : (K,) knot path parameters and the chosen angles (alpha unwrapped).
    - best_over_tau : (K, m) best feasible dexterity at each alpha of ``alphas`` (m,), the
      segment's alpha grid (finer than the settings' where a thin passage refined it),
      NaN where infeasible.
    - frames : the knots' tool frames (for baselines and checks).
    - failures : samples and knot-interval midpoints that fail with this choice (0: planned).
    """
    lo: int
    hi: int
    s: np.ndarray
    alpha: np.ndarray
    tau: np.ndarray
    best_over_tau: np.ndarray
    summary: KnotSummary
    frames: KnotFrames
    alphas: np.ndarray
    failures: int = 0
    died: tuple = ()           # (s0, s1): the knot interval where the DP's reachable set died
    entry: Entry | None = None  # set where the segment begins with a reconfiguration
    samples: object = None     # the samples' values at this choice (a verify.SampleValues), where kept

    @property
    def connected(self) -> bool:
        """The DP found a path through every island of feasible knots."""
        return not self.died

    def closing(self) -> tuple[float, float] | None:
        """The path parameters (s0, s1) where the feasible set dies: the span of the knots
        with no feasible state, else the interval where the DP's reachable set died (None:
        neither)."""
        infeasible = np.flatnonzero(~self.summary.feasible)
        if infeasible.size:
            return float(self.s[infeasible[0]]), float(self.s[infeasible[-1]])
        return self.died or None

    def curves(self, s) -> tuple[np.ndarray, np.ndarray]:
        """alpha(s) and tau(s) between the knots (:func:`pmcam.resolve.smooth.knot_curves`)."""
        return knot_curves(self.s, self.alpha, self.tau, s)


@dataclass(frozen=True)
class RowReport:
    """The best choice for one toolpath row: feasible where some state satisfies all."""
    row: int            # 0-based sample index
    feasible: bool
    alpha: float        # rad
    tau: float          # rad, tool torsion (0 for six-axis input)
    kappa_v: float
    kappa_w: float
    violations: list    # {constraint, value, limit}, most violated first
    modes: tuple = ()   # the working modes (signs of det(J_a)) in which some state is feasible
    margin: float = 0.0  # the largest worst normalised margin of any state (>= 0: feasible)


@dataclass
class Resolution:
    """The chosen alpha and tau at every sample, with what it achieved.

    Per sample (n,): s, alpha, tau (rad), poses (n, 6) platform poses, actuators (n, 7),
    kappa_v, kappa_w, sigma_min_ja, dex (the objective's measure), worst margin.
    ``path`` holds the path poses that later stages interpolate.
    """
    settings: ResolutionSettings
    alphas_grid: np.ndarray
    path: PathPoses
    alpha: np.ndarray
    tau: np.ndarray
    poses: np.ndarray
    actuators: np.ndarray
    kappa_v: np.ndarray
    kappa_w: np.ndarray
    sigma_min_ja: np.ndarray
    dex: np.ndarray
    worst: np.ndarray
    segments: list[SegmentKnots]
    infeasible: list[RowReport]        # rows no choice (or no smooth choice) fixes
    singular_crossings: list[tuple[int, int]]   # (first row, last row), dexterity 0 for every choice
    closed: list[dict] = field(default_factory=list)   # rows where the reachable set dies, knots feasible
    finest_step_deg: float | None = None   # the finest grid step tried (None: no segment was refined)
    comparison: dict = field(default_factory=dict)

    @property
    def s(self) -> np.ndarray:
        """(n,) path parameter at the samples."""
        return self.path.s

    @property
    def feasible(self) -> np.ndarray:
        return self.worst >= 0

    def configuration(self, row: int) -> tuple:
        """The machine's configuration at ``row`` (0-based): actuators (7,), pose (6,), alpha."""
        return self.actuators[row], self.poses[row], self.alpha[row]

    @property
    def reconfigurations(self) -> list[int]:
        """Rows (0-based) where the cut stops to change branch (segments that begin there)."""
        return [seg.lo for seg in self.segments if seg.entry is not None]

    @property
    def ok(self) -> bool:
        return all(bool((self.worst[a:b] >= 0).all()) for a, b in store.chunks(0, len(self.worst)))
