"""Thin passages: a finer grid in a window of the path, the coarser level's grids outside it.

Where a segment fails on its grid, the band of feasible (torsion, alpha) states may be
thinner than a cell. The next level halves the alpha and torsion steps and the knot
spacing, but only inside a window around what failed: outside it the previous level's
knots keep their state grids, put on the finer lattice (the coarse states on every
second fine cell, and a fine cell between two feasible coarse neighbours of the same
knot passable: a move between coarse states crosses the same cells as on the coarse
grid, through cells feasible at one knot). One DP then runs over all knots
on the finer lattice, with each knot interval's transition width scaled by its length,
so the angle per path length that a transition may cover is the same everywhere.
Shapes: Kc coarse knots with (pc, mc) states, f = 2 the refinement factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmcam.resolve.grid import KnotSummary

#: Each level halves the steps.
FACTOR = 2


@dataclass
class Outside:
    """What a finer level takes from the coarser one: its knots s (Kc,), their scores and
    passable cells (Kc, pc, mc), their summary, the torsion arc (cells, circular, some) on
    the coarse grid, and the window (s0, s1) solved on the finer grid."""
    s: np.ndarray
    scores: np.ndarray
    passable: np.ndarray | None
    summary: KnotSummary
    arc: tuple
    window: tuple

    def knots(self, spacing: float, extra=()) -> np.ndarray:
        """The coarse knots outside the window, knots ``spacing`` apart inside it (its ends
        included) and ``extra``."""
        s0, s1 = self.window
        inside = np.linspace(s0, s1, max(2, int(math.ceil((s1 - s0) / spacing - 1e-9)) + 1))
        outer = self.s[(self.s < s0) | (self.s > s1)]
        return np.unique(np.concatenate([outer, inside, np.asarray(extra, dtype=float)]))

    def coarse_rows(self, s_k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(indices into s_k, indices into the coarse knots) of the knots that keep their
        coarse grid: coarse knots outside the window."""
        s0, s1 = self.window
        j = np.clip(np.searchsorted(self.s, s_k), 0, len(self.s) - 1)
        keep = (self.s[j] == s_k) & ((s_k < s0) | (s_k > s1))
        return np.flatnonzero(keep), j[keep]


#: Fine torsion cells added at each end of a (non-circular) coarse arc: the cells between
#: its end cell and the coarse cell beyond, which the coarse grid ruled out (no knot kept
#: the tilt and torsion limits there) but a band of the limits thinner than a coarse cell
#: may reach.
PAD = FACTOR - 1


def fine_arc(arc: tuple, p_full: int) -> tuple:
    """The finer grid's torsion arc (cells of its p_full cells) covering the coarse arc and
    PAD cells beyond each end (fewer than p_full: a coarse arc that is not the circle
    leaves out a coarse cell)."""
    cells, circular, some = arc
    if circular:
        return np.arange(p_full), True, some
    start = int(cells[0]) * FACTOR - PAD
    return (start + np.arange((len(cells) - 1) * FACTOR + 1 + 2 * PAD)) % p_full, False, some


def widths(s_k: np.ndarray, max_cells: int, spacing: float) -> np.ndarray:
    """(K - 1,) transition widths in fine cells: max_cells per ``spacing`` of path."""
    return np.maximum(1, np.ceil(max_cells * np.diff(s_k) / spacing - 1e-9)).astype(np.int64)


def upsampled(scores: np.ndarray, passable: np.ndarray, circular_tau: bool) -> tuple[np.ndarray, np.ndarray]:
    """Coarse scores and passable cells (k, pc, mc) on the finer lattice (k, pf, mf) of
    :func:`fine_arc`: the coarse states on every FACTOR-th cell (-inf between, and on the
    PAD cells beyond a non-circular arc's ends), a fine cell passable where the coarse
    cells around it are (alpha wraps; torsion wraps where ``circular_tau``)."""
    k, pc, mc = scores.shape
    f = FACTOR
    pad = 0 if circular_tau else PAD
    pf = pc * f if circular_tau else (pc - 1) * f + 1
    out = np.full((k, pf, mc * f), -np.inf, dtype=scores.dtype)
    out[:, ::f, ::f] = scores
    along_alpha = passable & np.roll(passable, -1, axis=2)
    if circular_tau:
        along_tau = passable & np.roll(passable, -1, axis=1)
    else:
        along_tau = passable[:, :-1] & passable[:, 1:]
    both = along_tau & np.roll(along_tau, -1, axis=2)
    through = np.zeros(out.shape, dtype=bool)
    rows = pc if circular_tau else pc - 1
    through[:, ::f, ::f] = passable
    for d in range(1, f):
        through[:, ::f, d::f] = along_alpha
        through[:, d::f, ::f][:, :rows] = along_tau
        through[:, d::f, d::f][:, :rows] = both
    if pad:
        widths = ((0, 0), (pad, pad), (0, 0))
        out, through = np.pad(out, widths, constant_values=-np.inf), np.pad(through, widths)
    return out, through


def upsampled_summary(summary: KnotSummary, taus_fine: np.ndarray, circular_tau: bool) -> KnotSummary:
    """A coarse summary on the finer lattice of :func:`fine_arc` (per-knot values kept; cell
    indices times FACTOR, after the PAD cells of a non-circular arc; best_over_tau on every
    FACTOR-th alpha, NaN between)."""
    f = FACTOR
    k, mc = summary.best_over_tau.shape
    pc = len(summary.taus)
    mf = mc * f
    best = np.full((k, mf), np.nan)
    best[:, ::f] = summary.best_over_tau
    tau_at = np.zeros((k, mf), dtype=summary.tau_at_alpha.dtype)
    pad = 0 if circular_tau else PAD
    tau_at[:, ::f] = summary.tau_at_alpha * f + pad

    def flat(index):
        jt, ia = np.unravel_index(index, (pc, mc))
        return (jt * f + pad) * mf + ia * f
    return KnotSummary(taus_fine, circular_tau, summary.feasible.copy(), best, tau_at, flat(summary.greedy),
                       flat(summary.nearest), summary.best_dex.copy(), summary.margin.copy())
