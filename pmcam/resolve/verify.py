"""Verification of a segment's choice at every sample and knot-interval midpoint, and
the repairs that bisect the knot intervals that fail.

A segment's knots give alpha(s) and tau(s) (:mod:`pmcam.resolve.smooth`); the curve is
evaluated at every sample and at every knot-interval midpoint and checked against every
constraint. An interval that fails is bisected (a new knot at its midpoint, a position
that does not depend on the sampling) and the segment is solved again, up to
``repair_rounds`` times. Angles rad; rows relative to the segment's first sample lo.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from pmcam.files import arrays as store
from pmcam.machine.constraints import evaluate_constraints
from pmcam.resolve.grid import StateSpace
from pmcam.resolve.passage import Outside
from pmcam.resolve.results import SegmentKnots
from pmcam.resolve.segment import GridCache, solve_segment
from pmcam.resolve.settings import PROBE_ROUNDS, ResolutionSettings


def failing_midpoints(space: StateSpace, seg: SegmentKnots) -> np.ndarray:
    """Indices k of knot intervals whose midpoint fails with the interpolated choice."""
    if len(seg.s) < 2:
        return np.zeros(0, dtype=int)
    mid_s = (seg.s[:-1] + seg.s[1:]) / 2
    pos, rot = space.path.interpolate(mid_s, seg.lo, seg.hi)
    alpha, tau = seg.curves(mid_s)
    if seg.frames.pinned is not None:
        pins = (seg.frames.pinned[:-1] + seg.frames.pinned[1:]) / 2
        tau = np.where(np.isnan(pins), tau, pins)
    poses = space.path.platform_poses(pos, rot, tau)
    worst = space.evaluate(poses, alpha[:, None])[1][:, 0]
    return np.flatnonzero(worst < 0)


def to_samples(space: StateSpace, seg: SegmentKnots):
    """alpha and tau (each (hi - lo,)) at the segment's samples, from its knots (the
    file's torsion where pinned)."""
    path = space.path
    a_s, t_s = store.empty(seg.hi - seg.lo), store.empty(seg.hi - seg.lo)
    for a, b in store.chunks(seg.lo, seg.hi):
        alpha, tau = seg.curves(path.s[a:b])
        if path.pinned is not None:
            tau = np.where(np.isnan(path.pinned[a:b]), tau, path.pinned[a:b])
        a_s[a - seg.lo:b - seg.lo], t_s[a - seg.lo:b - seg.lo] = alpha, tau
    return a_s, t_s


#: The measures kept for every sample of a segment's choice (:class:`SampleValues`).
MEASURES = ("kappa_v", "kappa_w", "sigma_min_ja", "dex", "worst")


@dataclass
class SampleValues:
    """Samples lo..hi-1 at a choice: their platform poses (n, 6) and each of MEASURES (n,),
    in :mod:`pmcam.files.arrays` arrays; what the resolution reports per sample, kept from the
    pass that checked the choice so that no second pass evaluates it again."""
    lo: int
    poses: np.ndarray
    measures: dict


def sample_measures(machine, objective: str, poses, alpha) -> dict:
    """Each of MEASURES (k,) ("worst" the worst normalised margin) of poses (k, 6) at
    their alpha (k,)."""
    result = evaluate_constraints(machine, poses, alpha[:, None])
    d = result.dexterity
    columns = (d.kappa_v, d.kappa_w, d.sigma_min_ja, d.measure(objective), result.worst)
    return {name: column[:, 0] for name, column in zip(MEASURES, columns)}


def failing_samples(space: StateSpace, lo: int, hi: int, alpha, tau, progress=None,
                    previous: tuple | None = None) -> tuple[np.ndarray, SampleValues]:
    """Rows (relative to lo) of samples lo..hi-1 that fail at alpha and tau ((hi - lo,)),
    and the samples' values there; ``progress(row)`` hears each chunk's end.
    ``previous``: (alpha, tau, values) of an earlier check of the same samples, whose
    values are taken where the state is exactly the same (a repair changes the DP's own
    knots only around what it bisects)."""
    out = []
    values = SampleValues(lo, store.empty((hi - lo, 6)), {k: store.empty(hi - lo) for k in MEASURES})
    for a, b in store.chunks(lo, hi):
        here = slice(a - lo, b - lo)
        new = np.arange(b - a)
        if previous is not None:
            same = (previous[0][here] == alpha[here]) & (previous[1][here] == tau[here])
            values.poses[here][same] = previous[2].poses[here][same]
            for name in MEASURES:
                values.measures[name][here][same] = previous[2].measures[name][here][same]
            new = np.flatnonzero(~same)
        if new.size:
            rows = a - lo + new
            poses = space.path.sample_poses(a, b, tau[here])[new]
            measures = sample_measures(space.machine, space.objective, poses, alpha[rows])
            values.poses[rows] = poses
            for name, column in measures.items():
                values.measures[name][rows] = column
        out.append(a - lo + np.flatnonzero(values.measures["worst"][here] < 0))
        if progress:
            progress(b)
    return (np.concatenate(out) if out else np.zeros(0, dtype=int)), values


def _split_points(seg: SegmentKnots, s_samples, bad, bad_mid) -> np.ndarray:
    """Knot intervals to bisect: those whose midpoint fails, and those around a failing
    sample."""
    around = np.searchsorted(seg.s, s_samples[bad], side="right") - 1
    around = around[(around >= 0) & (around < len(seg.s) - 1)]
    return np.union1d(bad_mid, around)


@dataclass
class SegmentChoice:
    """A segment's resolution: the knots that fail least (``seg.failures`` set), alpha and
    tau at its samples (hi - lo,), the path parameters where it fails (samples and knot
    midpoints), the grids of its last solve and the passes over the samples made."""
    seg: SegmentKnots
    alpha: np.ndarray
    tau: np.ndarray
    failing_s: np.ndarray
    grids: GridCache
    passes: int


def resolve_segment(space: StateSpace, settings: ResolutionSettings, lo: int, hi: int, alpha_ends,
                    passing: Callable[[int], Callable[[int], None]], passes: int = 0,
                    outside: Outside | None = None, final: bool = True) -> SegmentChoice:
    """Solve samples lo..hi-1 and repair it: the smoothed knots and, should they fail
    somewhere, the DP's own; where the DP's own hold, the knots are smoothed again,
    checked also where the smoothed curve failed (up to PROBE_ROUNDS times); else bisect
    what fails (the DP's choice) and solve again.
    ``passing(k)`` gives the progress callback of the k-th pass over the samples (k
    counts on from ``passes``). ``outside``: a finer level's window (see
    :func:`pmcam.resolve.segment.solve_segment`); ``final``: no finer level follows (else
    a segment with a knot that has no feasible state stops at its nearest states)."""
    extra, probes = np.zeros(0), np.zeros(0)
    s_segment = space.path.s[lo:hi]
    cache = GridCache()
    round_, probing, held = 0, 0, None
    checked = {}                       # the last check of each kind of candidate: smoothed, the DP's own
    while True:
        candidates = []
        for kind, seg in enumerate(solve_segment(space, settings, lo, hi, extra, alpha_ends, cache, outside,
                                                 quick=not final, probes=probes)):
            if held is not None and candidates:
                candidates.append(held)        # (the DP's own knots, checked in the round before)
                break
            a_s, t_s = to_samples(space, seg)
            bad, values = failing_samples(space, lo, hi, a_s, t_s, passing(passes), checked.get(kind))
            checked[kind] = (a_s, t_s, values)
            passes += 1
            bad_mid = failing_midpoints(space, seg)
            candidates.append((bad.size + bad_mid.size, seg, a_s, t_s, bad, bad_mid, values))
            # no repair (nor the other candidate) mends a knot without a feasible state,
            # or knots the DP cannot join
            hopeless = not seg.summary.feasible.all() or not seg.connected
            if candidates[-1][0] == 0 or hopeless:
                break
        if len(candidates) == 2 and candidates[1][0] == 0 and probing < PROBE_ROUNDS:
            # the smoothed knots fail between knots where the DP's own hold: smooth them
            # again, checking there too, rather than give up the smoothing everywhere
            _, smoothed, _, _, bad, bad_mid, _ = candidates[0]
            probes = np.union1d(probes, np.concatenate([s_segment[bad],
                                                        (smoothed.s[bad_mid] + smoothed.s[bad_mid + 1]) / 2]))
            probing, held = probing + 1, candidates[1]
            continue
        _, seg, a_s, t_s, bad, bad_mid, _ = candidates[-1]
        split = _split_points(seg, s_segment, bad, bad_mid)
        if split.size == 0 or hopeless or round_ == settings.repair_rounds:
            break
        extra = np.unique(np.concatenate([extra, (seg.s[split] + seg.s[split + 1]) / 2]))
        round_, held = round_ + 1, None
    failures, seg, a_s, t_s, bad, bad_mid, seg.samples = min(candidates, key=lambda c: c[0])
    seg.failures = int(failures)
    failing_s = np.concatenate([s_segment[bad], (seg.s[bad_mid] + seg.s[bad_mid + 1]) / 2])
    return SegmentChoice(seg, a_s, t_s, failing_s, cache, passes)
