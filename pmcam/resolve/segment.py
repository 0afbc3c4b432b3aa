"""Solving one cutting segment on its knots: grids, DP, refinement, smoothing.

The state grids of the segment's knots are evaluated ``chunk_knots`` knots at a time
(scores kept as float32, on disk beyond one chunk); only per-knot summaries outlive a
chunk. Knots that no state makes feasible split the segment into islands, each solved
on its own by the DP (:func:`pmcam.resolve.dp.solve_run`), refined and smoothed.
Angles rad; K knots, p torsion cells of the segment's arc, m alpha cells.
"""

from __future__ import annotations

import numpy as np

from .. import store
from ..frames import wrap_angle
from .dp import RunProblem, solve_run
from .grid import KnotSummary, StateSpace
from .refine import KnotFrames, refine
from .results import SegmentKnots
from .settings import ResolutionSettings
from .smooth import smooth_knots


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


class _Scores:
    """The DP's view of a segment's scores (K, p, m): float32 in the store, read back as
    float64 with the states it may not use set to -inf (the other torsion side, cells
    away from pinned end angles)."""

    def __init__(self, scores, chunk, other=None, ends=None):
        self.scores, self.chunk, self.other, self.ends = scores, chunk, other, ends or {}

    def view(self, a: int, b: int) -> np.ndarray:
        out = self.scores[a:b].astype(np.float64)
        if self.other is not None:
            out[:, self.other, :] = -np.inf
        for knot, keep in self.ends.items():
            if a <= knot < b:
                out[knot - a][:, ~keep] = -np.inf
        return out

    def feasible(self) -> np.ndarray:
        """(K,) some state of the view is feasible."""
        k = len(self.scores)
        return np.concatenate([np.isfinite(self.view(a, b)).any(axis=(1, 2))
                               for a, b in store.chunks(0, k, self.chunk)])


def _evaluate(space: StateSpace, frames: KnotFrames, chunk: int):
    """The segment's scores (K, p, m) float32 and their :class:`KnotSummary`."""
    k, m = len(frames.positions), len(space.alphas)
    arc = space.tau_arc(frames.positions, frames.rotations, frames.pinned)
    scores = store.empty((k, len(arc[0]), m), np.float32, disk=k > chunk)
    parts = []
    for a, b in store.chunks(0, k, chunk):
        part = frames[a:b]
        grid = space.grid(part.positions, part.rotations, part.pinned, arc)
        scores[a:b] = grid.score
        parts.append(KnotSummary.of(grid))
    return scores, KnotSummary.concatenate(parts)


def _other_side(space: StateSpace, scores, summary: KnotSummary, sign: float, chunk: int):
    """The torsion cells on the side opposite ``sign``, where every knot can keep to the
    side of ``sign`` (a positioning move cannot cross the untwisted band between segments
    that chose opposite sides); else None."""
    if sign == 0.0 or not space.path.five_axis:
        return None
    other = np.sign(wrap_angle(summary.taus)) == -sign
    if not all(np.isfinite(scores[a:b][:, ~other]).any(axis=(1, 2)).all()
               for a, b in store.chunks(0, len(scores), chunk)):
        return None
    return other


def _end_cells(alpha_ends, k: int, m: int) -> dict:
    """For pinned end angles (rad): the alpha cells (m,) bool that the first and last knot
    may use, those nearest each angle."""
    ends = {}
    if alpha_ends is not None:
        for knot, value in ((0, alpha_ends[0]), (k - 1, alpha_ends[1])):
            cell = int(np.round((wrap_angle(value) + np.pi) / (2 * np.pi) * m)) % m
            keep = np.zeros(m, dtype=bool)
            keep[[(cell - 1) % m, cell, (cell + 1) % m]] = True
            ends[knot] = keep
    return ends


def _solve_island(space, settings, lo, hi, s_k, frames: KnotFrames, scores: _Scores, a, circular_tau, taus):
    """The DP's, the refinement's and the smoothed alpha and tau (each (b - a,)) of the
    knots a..b-1 of one island; returns (raw alpha, raw tau, alpha, tau)."""
    b = a + len(s_k)
    run = RunProblem(s_k, lambda u, v: scores.view(a + u, a + v), settings.lam(space.machine.geometry.r),
                     settings.torsion_weight, len(space.alphas), len(space.taus),
                     settings.max_cells_per_knot, settings.dexterity_floor, circular_tau, scores.chunk)
    choice = solve_run(run)
    al = np.unwrap(space.alphas[choice.alpha_index])
    ta = np.unwrap(taus[choice.tau_index]) if space.path.five_axis else np.zeros(len(s_k))
    part = frames[a:b]
    al, ta = refine(space, settings, part, al, ta, choice.weights, np.diff(s_k), choice.floor)
    raw = (al, ta)
    if settings.smoothing_length > 0:
        al, ta = smooth_knots(space, lo, hi, s_k, part, al, ta, choice.floor,
                              settings.smoothing_length * space.machine.geometry.r)
    return raw[0], raw[1], al, ta


def solve_segment(space: StateSpace, settings: ResolutionSettings, lo: int, hi: int, extra,
                  alpha_ends=None, sign: float = 0.0) -> list[SegmentKnots]:
    """Solve samples lo..hi-1 on their knots (with the path parameters ``extra`` added).
    ``sign`` (five-axis input): keep the tool torsion on that side of zero if every knot
    can. ``alpha_ends``: pin alpha (rad) at the first and last knot.

    Returns the segment with its knots smoothed (:func:`smooth_knots`) and, when the
    smoothing is on, the same segment with the DP's and the refinement's own knots (for
    where the smoothed curve fails between knots and the other does not)."""
    path = space.path
    s_k = path.knots(lo, hi, settings.spacing(space.machine.geometry.r), settings.max_knots, extra)
    pos, rot = path.interpolate(s_k, lo, hi)
    frames = KnotFrames(pos, rot, path.interpolate_pinned(lo, hi, s_k))
    k, m = len(s_k), len(space.alphas)
    chunk = max(2, settings.chunk_knots)
    raw_scores, summary = _evaluate(space, frames, chunk)
    p = len(summary.taus)
    scores = _Scores(raw_scores, chunk, _other_side(space, raw_scores, summary, sign, chunk),
                     _end_cells(alpha_ends, k, m))
    feasible = scores.feasible()
    alpha, tau = np.zeros(k), np.zeros(k)
    # the infeasible knots take the state nearest to feasibility (for reports)
    jt, ia = np.unravel_index(summary.nearest, (p, m))
    alpha[~feasible], tau[~feasible] = space.alphas[ia[~feasible]], summary.taus[jt[~feasible]]
    raw = (alpha.copy(), tau.copy())
    for a, b in runs(feasible):
        raw[0][a:b], raw[1][a:b], alpha[a:b], tau[a:b] = _solve_island(
            space, settings, lo, hi, s_k[a:b], frames, scores, a, summary.circular_tau, summary.taus)
    out = []
    for alpha, tau in [(alpha, tau)] + ([raw] if settings.smoothing_length > 0 else []):
        if frames.pinned is not None:
            tau = np.where(np.isnan(frames.pinned), tau, frames.pinned)
        if alpha_ends is not None:           # the clamped B-spline passes through its end values
            alpha = alpha.copy()
            alpha[0] += wrap_angle(alpha_ends[0] - alpha[0])
            alpha[-1] += wrap_angle(alpha_ends[1] - alpha[-1])
        out.append(SegmentKnots(lo, hi, s_k, alpha, tau, summary.best_over_tau, summary, frames))
    return out
