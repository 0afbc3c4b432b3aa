"""Solving one cutting segment on its knots: grids, DP, refinement, smoothing.

The state grids of the segment's knots are evaluated ``chunk_knots`` knots at a time
(scores kept as float32, on disk beyond one chunk); only per-knot summaries outlive a
chunk. Knots that no state makes feasible split the segment into islands, each solved
on its own by the DP (:func:`pmcam.resolve.dp.solve_run`), refined and smoothed. On a
finer level (a thin passage) the knots outside a window keep the coarser level's grids
(:mod:`pmcam.resolve.passage`). Angles rad; K knots, p torsion cells of the segment's
arc, m alpha cells.
"""

from __future__ import annotations

import numpy as np

from pmcam.files import arrays as store
from pmcam.machine.frames import wrap_angle
from pmcam.resolve.dp import RunProblem, solve_run
from pmcam.resolve.grid import KnotSummary, StateSpace
from pmcam.resolve.passage import Outside, fine_arc, upsampled, upsampled_summary, widths
from pmcam.resolve.refine import KnotFrames, refine
from pmcam.resolve.results import SegmentKnots
from pmcam.resolve.settings import ResolutionSettings
from pmcam.resolve.smooth import smooth_knots


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


class _Scores:
    """The DP's view of a segment's scores (K, p, m): float32 in the store, read back as
    float64 with the states it may not use set to -inf (cells away from pinned end
    angles), and the cells a transition may pass through: the feasible ones, or
    ``passable`` (K, p, m) where given (finer levels' upsampled knots)."""

    def __init__(self, scores, chunk, ends=None, passable=None):
        self.scores, self.chunk, self.ends, self.passable = scores, chunk, ends or {}, passable

    def view(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        out = self.scores[a:b].astype(np.float64)
        through = np.isfinite(out) if self.passable is None else self.passable[a:b].copy()
        for knot, keep in self.ends.items():
            if a <= knot < b:
                out[knot - a][:, ~keep] = -np.inf
                through[knot - a][:, ~keep] = False
        return out, through

    def feasible(self) -> np.ndarray:
        """(K,) some state of the view is feasible."""
        k = len(self.scores)
        return np.concatenate([np.isfinite(self.view(a, b)[0]).any(axis=(1, 2))
                               for a, b in store.chunks(0, k, self.chunk)])


class GridCache:
    """The last state grids evaluated for a segment (its knots s (K,), the torsion arc,
    the scores, passable cells (None: the feasible ones) and their summary): a repair adds
    knots and keeps the others, whose grids do not change, so only the new knots are
    evaluated."""

    def __init__(self):
        self.s = None
        self.passable = None

    def reusable(self, s_k: np.ndarray, arc) -> tuple[np.ndarray, np.ndarray]:
        """(new knot indices, cached knot indices) of the knots of s_k already evaluated."""
        if self.s is None or not (np.array_equal(arc[0], self.arc[0]) and arc[1] == self.arc[1]):
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        j = np.clip(np.searchsorted(self.s, s_k), 0, len(self.s) - 1)
        hit = self.s[j] == s_k
        return np.flatnonzero(hit), j[hit]

    def keep(self, s_k, arc, scores, summary, passable=None):
        self.s, self.arc, self.scores, self.summary, self.passable = s_k, arc, scores, summary, passable

    def outside(self, window) -> Outside:
        """This level's grids as the outside of a finer level's window."""
        return Outside(self.s, self.scores, self.passable, self.summary, self.arc, window)


def _evaluate(space: StateSpace, frames: KnotFrames, s_k: np.ndarray, chunk: int, cache: GridCache | None = None,
              outside: Outside | None = None):
    """The segment's scores (K, p, m) float32, their passable cells (None: the feasible
    ones) and their :class:`KnotSummary`: the cached knots' copied, the knots outside a
    finer level's window upsampled from the coarser level, the others evaluated
    ``chunk`` knots at a time."""
    k, m = len(frames.positions), len(space.alphas)
    if outside is None:
        arc = space.tau_arc(frames.positions, frames.rotations, frames.pinned)
    else:
        arc = fine_arc(outside.arc, len(space.taus))
    scores = store.empty((k, len(arc[0]), m), np.float32, disk=k > chunk)
    passable = None if outside is None else store.empty(scores.shape, bool, disk=k > chunk)
    done = np.zeros(k, dtype=bool)
    parts = []
    old, cached = cache.reusable(s_k, arc) if cache is not None else (np.zeros(0, dtype=int),) * 2
    if old.size:
        parts.append((old, cache.summary, cached))
        for a, b in store.chunks(0, len(old), chunk):
            scores[old[a:b]] = cache.scores[cached[a:b]]
            if passable is not None:
                passable[old[a:b]] = cache.passable[cached[a:b]]
        done[old] = True
    if outside is not None:
        coarse, rows = outside.coarse_rows(s_k)
        coarse, rows = coarse[~done[coarse]], rows[~done[coarse]]
        coarse_passable = outside.passable
        for a, b in store.chunks(0, len(coarse), chunk):
            sc = outside.scores[rows[a:b]]
            through = np.isfinite(sc) if coarse_passable is None else coarse_passable[rows[a:b]]
            scores[coarse[a:b]], passable[coarse[a:b]] = upsampled(sc, through, outside.arc[1])
        if coarse.size:
            parts.append((coarse, upsampled_summary(outside.summary, space.taus[arc[0]], arc[1]), rows))
        done[coarse] = True
    new = np.flatnonzero(~done)
    for a, b in store.chunks(0, len(new), chunk):
        part = frames[new[a:b]]
        grid = space.grid(part.positions, part.rotations, part.pinned, arc)
        scores[new[a:b]] = grid.score
        if passable is not None:
            passable[new[a:b]] = np.isfinite(grid.score)
        parts.append((new[a:b], KnotSummary.of(grid), np.arange(b - a)))
    summary = KnotSummary.merged(k, parts)
    if cache is not None:
        cache.keep(s_k, arc, scores, summary, passable)
    return scores, passable, summary


def _end_cells(alpha_ends, k: int, m: int) -> dict:
    """For pinned end angles (rad; None: that end free): the alpha cells (m,) bool that the
    first and last knot may use, those nearest each angle."""
    ends = {}
    if alpha_ends is not None:
        for knot, value in ((0, alpha_ends[0]), (k - 1, alpha_ends[1])):
            if value is None:
                continue
            cell = int(np.round((wrap_angle(value) + np.pi) / (2 * np.pi) * m)) % m
            keep = np.zeros(m, dtype=bool)
            keep[[(cell - 1) % m, cell, (cell + 1) % m]] = True
            ends[knot] = keep
    return ends


def _solve_island(space, settings, lo, hi, s_k, frames: KnotFrames, scores: _Scores, a, circular_tau, taus,
                  mixed: bool = False, probes=()):
    """The DP's, the refinement's and the smoothed alpha and tau (each (b - a,)) of the
    knots a..b-1 of one island; returns (raw alpha, raw tau, alpha, tau, and () where the
    DP found a path, else the knot interval (s0, s1) where its reachable set died). ``mixed``: knots of several spacings (a finer level's window), whose
    transition widths scale with each interval's length."""
    b = a + len(s_k)
    spacing = settings.spacing(space.machine.geometry.r)
    run = RunProblem(s_k, lambda u, v: scores.view(a + u, a + v), settings.lam(space.machine.geometry.r),
                     settings.torsion_weight, len(space.alphas), len(space.taus),
                     settings.max_cells_per_knot, settings.dexterity_floor, circular_tau, scores.chunk,
                     widths(s_k, settings.max_cells_per_knot, spacing) if mixed else None)
    choice = solve_run(run)
    al = np.unwrap(space.alphas[choice.alpha_index])
    ta = np.unwrap(taus[choice.tau_index]) if space.path.five_axis else np.zeros(len(s_k))
    part = frames[a:b]
    al, ta = refine(space, settings, part, al, ta, choice.weights, np.diff(s_k), choice.floor)
    raw = (al, ta)
    if settings.smoothing_length > 0:
        al, ta = smooth_knots(space, lo, hi, s_k, part, al, ta, choice.floor,
                              settings.smoothing_length * space.machine.geometry.r, probes)
    died = () if choice.found else (float(s_k[max(choice.died_at - 1, 0)]), float(s_k[choice.died_at]))
    return raw[0], raw[1], al, ta, died


def solve_segment(space: StateSpace, settings: ResolutionSettings, lo: int, hi: int, extra,
                  alpha_ends=None, cache: GridCache | None = None,
                  outside: Outside | None = None, quick: bool = False, probes=()) -> list[SegmentKnots]:
    """Solve samples lo..hi-1 on their knots (with the path parameters ``extra`` added).
    ``alpha_ends``: pin alpha (rad) at the first and last knot (None: that end free). ``cache``: the grids of
    an earlier solve of the same segment on the same grid (updated). ``outside``: a finer
    level's window and the coarser level's grids around it. ``quick``: where a knot has
    no feasible state, stop at the nearest states (a finer level follows). ``probes``:
    path parameters the smoothing checks besides knots and midpoints.

    Returns the segment with its knots smoothed (:func:`smooth_knots`) and, when the
    smoothing is on, the same segment with the DP's and the refinement's own knots (for
    where the smoothed curve fails between knots and the other does not)."""
    path = space.path
    spacing = settings.spacing(space.machine.geometry.r)
    s_k = (path.knots(lo, hi, spacing, settings.max_knots, extra) if outside is None
           else outside.knots(spacing, extra))
    pos, rot = path.interpolate(s_k, lo, hi)
    frames = KnotFrames(pos, rot, path.interpolate_pinned(lo, hi, s_k))
    k, m = len(s_k), len(space.alphas)
    chunk = max(2, settings.chunk_knots)
    raw_scores, passable, summary = _evaluate(space, frames, s_k, chunk, cache, outside)
    p = len(summary.taus)
    scores = _Scores(raw_scores, chunk, _end_cells(alpha_ends, k, m), passable)
    feasible = scores.feasible()
    alpha, tau = np.zeros(k), np.zeros(k)
    # the infeasible knots take the state nearest to feasibility (for reports)
    jt, ia = np.unravel_index(summary.nearest, (p, m))
    alpha[~feasible], tau[~feasible] = space.alphas[ia[~feasible]], summary.taus[jt[~feasible]]
    raw = (alpha.copy(), tau.copy())
    died = ()
    for a, b in ([] if quick and not feasible.all() else runs(feasible)):
        raw[0][a:b], raw[1][a:b], alpha[a:b], tau[a:b], island_died = _solve_island(
            space, settings, lo, hi, s_k[a:b], frames, scores, a, summary.circular_tau, summary.taus,
            outside is not None, probes)
        died = died or island_died
    out = []
    for alpha, tau in [(alpha, tau)] + ([raw] if settings.smoothing_length > 0 else []):
        if frames.pinned is not None:
            tau = np.where(np.isnan(frames.pinned), tau, frames.pinned)
        if alpha_ends is not None:           # the clamped B-spline passes through its end values
            alpha = alpha.copy()
            for knot, value in ((0, alpha_ends[0]), (-1, alpha_ends[1])):
                if value is not None:
                    alpha[knot] += wrap_angle(value - alpha[knot])
        out.append(SegmentKnots(lo, hi, s_k, alpha, tau, summary.best_over_tau, summary, frames, space.alphas,
                                died=died))
    return out
