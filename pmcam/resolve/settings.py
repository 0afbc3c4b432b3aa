"""Settings of the redundancy resolution, their defaults and the tuning constants.

Angles in degrees, lengths in the machine unit (``knot_spacing``) or in units of the
platform radius r (``smoothing_length``), as each field says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pmcam.machine.dexterity import DEXTERITY_MEASURES

OBJECTIVES = DEXTERITY_MEASURES

#: Default knots per platform radius r along the path parameter (spacing r / 20).
KNOTS_PER_R = 20.0
#: Knot intervals sampled by the refinement's candidate steps, in grid cells (halved each round).
REFINE_OFFSETS = (-1.0, -0.5, 0.0, 0.5, 1.0)
#: Rows of toolpath searched on the full grid at once by the row diagnostics.
SEARCH_BLOCK = 2048
#: Knot smoothing: rounds of pulling a smoothed knot back where it leaves the workspace,
#: and how much heavier a failing knot's weight grows each round.
SMOOTHING_ROUNDS = 12
SMOOTHING_PULL = 1000.0
#: Times a segment's knots are smoothed again, checked where the smoothed curve failed
#: between knots, before the DP's own knots are taken instead.
PROBE_ROUNDS = 3
#: Rows that miss feasibility on the grid by less than this normalised margin (a share
#: of a constraint's scale) are searched again on the finest grid.
NEAR_MISS = 0.5
#: Dexterity below this for every evaluated state marks a singular crossing.
SINGULAR_DEXTERITY = 1e-3
#: Slack on the tilt and torsion limits (rad) for poses computed through frame chains.
ANGLE_SLACK = 1e-12


@dataclass(frozen=True)
class ResolutionSettings:
    """How the redundancy is resolved (see :mod:`pmcam.resolve`)."""
    objective: str = "min_kappa"     # the dexterity measure maximised along the path
    smoothness: float = 1.0          # lambda / r^2, weight of (d alpha/ds)^2
    torsion_weight: float = 1.0      # mu, weight of (d tau/ds)^2 relative to (d alpha/ds)^2
    alpha_step_deg: float = 5.0      # alpha grid cell
    torsion_step_deg: float = 5.0    # torsion grid cell (five-axis input)
    knot_spacing: float | None = None   # length unit; None: r / KNOTS_PER_R
    max_knots: int = 200_000         # per segment; the spacing grows beyond that
    chunk_knots: int = 4096          # knots whose state grids are in memory at once
    dexterity_floor: float = 0.9     # share of the best achievable minimum kept along each segment
    max_cells_per_knot: int = 4      # grid cells alpha (and tau) may move between knots
    refine_rounds: int = 4           # coordinate-ascent rounds after the DP (step halves each)
    repair_rounds: int = 8           # rounds of bisecting knot intervals that fail
    smoothing_length: float = 0.6    # / r: shapes of alpha and tau shorter than this are smoothed
    # Thin passages: a segment that fails on the grid is solved again with the alpha and
    # torsion steps and the knot spacing halved (the transition width in cells kept, so
    # the same rate in angle per length), down to this step. On seed the thinnest bands
    # found are about 1.5 deg wide in torsion (the tool tilted 52.5 deg over the centre:
    # torsion -19.5 to -18 deg); a 1.25 deg grid puts a line inside any band of that
    # width, and each halving costs 4 times the grid evaluations and twice the knots.
    finest_step_deg: float = 1.25
    # Five-axis paths choose the torsion within its limit less this margin. The plan sets
    # it where the timed samples passed the torsion limit: between the rows the actuators'
    # splines carry the platform a little off the resolved poses, and a torsion chosen at
    # its limit came out up to 0.0006 deg beyond it on the raster sample. (Not always: it
    # moves the grid's torsion lines at the limit inside, which costs other paths dexterity.)
    torsion_margin_deg: float = 0.0
    # Where a passage is shown closed (the reachable set dies though every knot has a
    # feasible state), the cut may stop and change branch there (:mod:`pmcam.resolve.
    # reconfigure`); False refuses instead.
    reconfigure: bool = True

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (choose from {', '.join(OBJECTIVES)})")
        if not 0 <= self.dexterity_floor <= 1:
            raise ValueError(f"dexterity_floor must be in [0, 1], got {self.dexterity_floor}")
        for name in ("smoothness", "torsion_weight"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("alpha_step_deg", "torsion_step_deg"):
            step = getattr(self, name)
            if not 0 < step <= 90 or abs(360 / step - round(360 / step)) > 1e-9:
                raise ValueError(f"{name} must divide 360 and be at most 90, got {step}")
        if not self.finest_step_deg > 0:
            raise ValueError(f"finest_step_deg must be positive, got {self.finest_step_deg}")

    def lam(self, r: float) -> float:
        """lambda = smoothness * r^2 (length^2), for a platform radius r."""
        return self.smoothness * r * r

    def spacing(self, r: float) -> float:
        """The knot spacing (length unit) for a platform radius r."""
        return self.knot_spacing or r / KNOTS_PER_R

    def finest(self, r: float) -> "ResolutionSettings":
        """The finest of :meth:`refinements` (these settings where there is none)."""
        return (self.refinements(r) or [self])[-1]

    def refinements(self, r: float) -> list["ResolutionSettings"]:
        """The finer settings a failing segment is solved with, coarsest first: steps and
        knot spacing halved each level until both steps are at most ``finest_step_deg``;
        the state grids of a chunk of knots stay about the same size in memory."""
        coarsest = max(self.alpha_step_deg, self.torsion_step_deg)
        levels = max(0, math.ceil(math.log2(coarsest / self.finest_step_deg) - 1e-9))
        return [replace(self, alpha_step_deg=self.alpha_step_deg / 2 ** k,
                        torsion_step_deg=self.torsion_step_deg / 2 ** k,
                        knot_spacing=self.spacing(r) / 2 ** k,
                        chunk_knots=max(64, self.chunk_knots // 4 ** k)) for k in range(1, levels + 1)]
