"""Choosing the centre-limb angle alpha (and, for five-axis input, the tool torsion tau)
along a whole toolpath.

Objective (per cutting segment; a rapid row starts a new segment, since a positioning
move may change alpha and tau freely):

    maximise  integral(dex) ds  -  lambda * integral((d alpha/ds)^2 + mu (d tau/ds)^2) ds

subject to every constraint of :mod:`pmcam.machine.constraints` at every sample. ``dex`` is the
chosen dexterity measure (default min(kappa_v, kappa_w)); ``lambda = smoothness * r^2``
(length^2), which keeps the trade-off the same on a machine of another size. The path
parameter s is that of :mod:`pmcam.resolve.path`.

The way through the package, in the order the work is done:

1. :mod:`~pmcam.resolve.path`: the path parameter, knots uniform in s (spacing r / 20 by
   default; resampling the same path does not change them), poses interpolated there.
2. :mod:`~pmcam.resolve.grid`: each knot's (tau, alpha) grid scored against the workspace.
3. :mod:`~pmcam.resolve.dp`: the global optimum over the grid by dynamic programming,
   under a dexterity floor (every knot keeps ``dex >= dexterity_floor * D``, D the best
   minimum any continuous path keeps, which a plain integral would trade for a higher mean).
4. :mod:`~pmcam.resolve.refine`: coordinate ascent off the grid.
5. :mod:`~pmcam.resolve.smooth`: knot smoothing (the sliders' jerk follows alpha''') and
   the C2 curve between knots.
6. :mod:`~pmcam.resolve.verify`: the curve checked at every sample and knot-interval
   midpoint, failing intervals bisected and the segment solved again.
7. :mod:`~pmcam.resolve.diagnostics`: rows no choice fixes, singular crossings, baselines.

:mod:`~pmcam.resolve.segment` runs steps 2-5 for one segment. Angles are rad inside,
degrees in reports. Shapes: n samples, K knots, p torsion values, m alpha values.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pmcam.files import arrays as store
from pmcam.machine.frames import poses_to_transforms, transforms_to_poses
from pmcam.machine.kinematics import inverse_kinematics
from pmcam.machine.model import Machine
from pmcam.toolpath import Toolpath
from pmcam.resolve.diagnostics import compare_baselines, search_rows, singular_crossings
from pmcam.resolve.grid import StateSpace, evaluate_states
from pmcam.resolve.path import PathPoses, bracket
from pmcam.resolve.results import Entry, Resolution, RowReport, SegmentKnots
from pmcam.resolve.settings import KNOTS_PER_R, NEAR_MISS, OBJECTIVES, SINGULAR_DEXTERITY, ResolutionSettings
from pmcam.resolve.verify import MEASURES, resolve_segment, sample_measures

__all__ = ["resolve", "resolve_poses", "ResolutionSettings", "Resolution", "RowReport", "SegmentKnots", "PathPoses",
           "StateSpace", "search_rows", "evaluate_states", "bracket", "OBJECTIVES"]

#: Shares of the progress of :func:`resolve`: the segments' passes, then the last pass
#: over every sample (up to SAMPLES_SHARE), then the search of the rows that fail.
SEGMENT_SHARE, SAMPLES_SHARE = 0.85, 0.95
#: A finer level's window reaches this many platform radii r of path beyond what failed.
WINDOW_MARGIN = 0.5


def _per_sample(machine: Machine, path: PathPoses, objective: str, alpha, tau, kept, hear):
    """Every sample at its chosen state, a chunk at a time: poses (n, 6), actuators
    (n, 7), the per-sample measures and the failing rows. ``kept``: (start, stop, values)
    row ranges whose values the check of their segment's choice kept
    (:class:`pmcam.resolve.verify.SampleValues`); the other rows are evaluated here."""
    n = len(alpha)
    poses, actuators = store.empty((n, 6)), store.empty((n, 7))
    per_sample = {k: store.empty(n) for k in MEASURES}
    done = np.zeros(n + 1, dtype=np.int8)           # +1 at a kept range's start, -1 past its end
    for start, stop, values in kept:
        for a, b in store.chunks(start, stop):
            poses[a:b] = values.poses[a - values.lo:b - values.lo]
            for name in MEASURES:
                per_sample[name][a:b] = values.measures[name][a - values.lo:b - values.lo]
        done[start] += 1
        done[stop] -= 1
    covered = np.cumsum(done[:-1]) > 0
    for a, b in store.chunks(0, n):
        fresh = a + np.flatnonzero(~covered[a:b])
        if fresh.size:
            poses[fresh] = path.platform_poses(path.positions[fresh], path.rotations[fresh], tau[fresh])
            for name, column in sample_measures(machine, objective, poses[fresh], alpha[fresh]).items():
                per_sample[name][fresh] = column
        actuators[a:b] = inverse_kinematics(machine.geometry, poses[a:b], alpha[a:b, None]).actuators[:, 0]
        hear(SEGMENT_SHARE + (SAMPLES_SHARE - SEGMENT_SHARE) * b / n)
    failing = np.concatenate([a + np.flatnonzero(per_sample["worst"][a:b] < 0) for a, b in store.chunks(0, n)]
                             or [np.zeros(0, dtype=int)])
    return poses, actuators, per_sample, failing


class _Levels:
    """The state spaces of the settings and of their refinements (built when first needed)."""

    def __init__(self, machine: Machine, path: PathPoses, settings: ResolutionSettings, space: StateSpace):
        self.machine, self.path = machine, path
        self.settings = [settings] + settings.refinements(machine.geometry.r)
        self.spaces = [space] + [None] * (len(self.settings) - 1)

    def __len__(self) -> int:
        return len(self.settings)

    def __getitem__(self, level: int) -> tuple[StateSpace, ResolutionSettings]:
        if self.spaces[level] is None:
            self.spaces[level] = StateSpace(self.machine, self.path, self.settings[level])
        return self.spaces[level], self.settings[level]

    def finest(self) -> StateSpace:
        return self[len(self) - 1][0]


def _window(path: PathPoses, lo: int, hi: int, choice, margin: float) -> tuple[float, float]:
    """The path parameters around where a segment's choice fails (where its feasible set
    dies, if it does, else its failing samples and midpoints), ``margin`` either side,
    within the segment."""
    where = choice.seg.closing() or (float(choice.failing_s.min()), float(choice.failing_s.max()))
    return max(float(path.s[lo]), where[0] - margin), min(float(path.s[hi - 1]), where[1] + margin)


def _resolve_thin(levels: _Levels, lo: int, hi: int, alpha_ends, passing):
    """Samples lo..hi-1 resolved on the settings' grid and, where that fails, on finer
    grids in turn (thin passages), each finer level only in a window around what the
    last one failed (:mod:`pmcam.resolve.passage`): the first level that plans the
    segment, else the finest level's attempt. Returns (segment, alpha, tau, record):
    record None where the settings' grid planned it, else the finest step tried, with the
    rows where the reachable set died if every knot there has a feasible state (a
    passage shown closed)."""
    margin = WINDOW_MARGIN * levels.machine.geometry.r
    choice, outside, hopeless = None, None, False
    for level in range(len(levels)):
        space, settings = levels[level]
        if choice is not None:
            outside = choice.grids.outside(_window(levels.path, lo, hi, choice, margin))
        choice = resolve_segment(space, settings, lo, hi, alpha_ends, passing, choice.passes if choice else 0,
                                 outside, final=level == len(levels) - 1)
        if choice.seg.failures == 0 or not choice.failing_s.size:
            break
        summary = choice.seg.summary
        # a knot that misses by more than a finer grid finds (the bound of the row
        # diagnostics): the segment fails on every grid, and refining is in vain (unless a
        # knot is singular: the finer levels' knots locate the singular crossing)
        singular = bool((summary.best_dex[~summary.feasible] < SINGULAR_DEXTERITY).any())
        hopeless = not singular and bool((summary.margin[~summary.feasible] < -NEAR_MISS).any())
        if hopeless:
            break
    if not level and not hopeless:
        return choice.seg, choice.alpha, choice.tau, None
    if hopeless:                      # (beyond what the finest grid finds)
        settings = levels[len(levels) - 1][1]
    record = {"finest_step_deg": max(settings.alpha_step_deg, settings.torsion_step_deg)}
    seg = choice.seg
    if seg.failures and seg.died and seg.summary.feasible.all():
        s = levels.path.s[lo:hi]     # (every knot has a feasible state: the passage closes between them)
        record.update(first_row=lo + int(np.clip(np.searchsorted(s, seg.died[0], side="right") - 1, 0, hi - lo - 1)),
                      last_row=lo + int(np.clip(np.searchsorted(s, seg.died[1], side="left"), 0, hi - lo - 1)))
    return choice.seg, choice.alpha, choice.tau, record


#: Knots along a path of poses resolved on its own (at most r / KNOTS_PER_R apart).
POSE_PATH_KNOTS = 64
#: Points of a back-off checked per platform radius r of its length (at least 3).
BACK_OFF_POINTS_PER_R = 100
#: Switch rows tried before a closed passage, the last its branch reaches first.
SWITCH_TRIES = 8


def resolve_poses(machine: Machine, poses: np.ndarray, distance: float, settings: ResolutionSettings,
                  alpha_ends=None) -> Resolution:
    """alpha resolved along platform poses (k, 6), their tool frames taken as a six-axis
    path of length ``distance`` (rotations weighted by r), on knots close enough that
    alpha can travel between pinned ends (``alpha_ends``, rad, None for a free end)
    through feasible cells."""
    tools = machine.platform_to_tool_poses(poses_to_transforms(poses))
    path = Toolpath.of_tool_frames("positioning move", tools[:, :3, 3], transforms_to_poses(tools)[:, 3:])
    fine = replace(settings, knot_spacing=min(machine.geometry.r / KNOTS_PER_R, max(distance, 1e-9) / POSE_PATH_KNOTS))
    return resolve(machine, path, fine, compare=False, alpha_ends=alpha_ends)


def _backs_off(levels: _Levels, row: int, alpha: float, tau: float) -> bool:
    """Whether the tool can back off the machine's retract along its axis at ``row`` from
    the state (alpha, tau), alpha free to follow (:func:`resolve_poses`)."""
    machine = levels.machine
    pose = levels.path.sample_poses(row, row + 1, np.array([tau]))[0]
    n = max(3, int(np.ceil(machine.retract / machine.geometry.r * BACK_OFF_POINTS_PER_R)) + 1)
    u = np.linspace(0.0, 1.0, n)[:, None]
    poses = pose + u * (machine.backed_off(pose, machine.retract) - pose)
    return resolve_poses(machine, poses, machine.retract, levels.settings[0], (alpha, None)).ok


def _switch(levels: _Levels, start: int, hi: int, passage: dict, passing):
    """Where the cut from ``start`` may stop and change branch before ``passage`` (a
    closed passage's record): the last row its branch reaches first, then rows further
    back, until the branch that goes on from the row passes the passage and the tool
    can back off from both states there (else the first switch that passes, whose move
    timing then refuses by name). Returns (row, head piece, tail piece, tail's record),
    or None where no branch passes."""
    last = passage["first_row"]
    step = max(1, (last - start) // SWITCH_TRIES)
    first = None
    for row in range(last, start, -step):
        *tail, record = _resolve_thin(levels, row, hi, None, passing(row, hi))
        if record and record.get("first_row", hi) <= passage["last_row"]:
            break                      # no branch from here passes it: earlier rows hold none either
        head = _resolve_thin(levels, start, row + 1, None, passing(start, row + 1))[:3]
        if head[0].failures:
            continue
        first = first or (row, head, tuple(tail), record)
        if _backs_off(levels, row, head[1][-1], head[2][-1]) and _backs_off(levels, row, tail[1][0], tail[2][0]):
            return row, head, tuple(tail), record
    return first


def _entry(machine: Machine, path: PathPoses, row: int, alpha: float, tau: float) -> Entry:
    """The configuration at ``row`` of a segment that begins there with a reconfiguration."""
    pose = path.sample_poses(row, row + 1, np.array([tau]))
    actuators = inverse_kinematics(machine.geometry, pose, np.array([[alpha]])).actuators[0, 0]
    return Entry(float(alpha), float(tau), pose[0], actuators)


def _resolve_pieces(levels: _Levels, lo: int, hi: int, alpha_ends, passing, closed: list, reconfigure: bool):
    """Samples lo..hi-1 resolved (:func:`_resolve_thin`) as one piece or, where a passage
    is shown closed and ``reconfigure`` allows, as pieces that meet at a row where the
    cut stops and changes branch (a reconfiguration; the later piece's state there is
    its :class:`Entry`). A switch is first tried at the last row the branch being
    followed reaches, where every feasible state can be taken: no later switch exists
    and none earlier reaches further, so the pieces are as few as any continuous choice
    with switches allows; rows further back are tried where the tool cannot back off
    there (:func:`_switch`). Returns [(segment, alpha, tau)]; ``closed`` receives each
    piece's record."""
    pieces, start = [], lo
    *piece, record = _resolve_thin(levels, lo, hi, alpha_ends, passing(lo, hi))
    while reconfigure and alpha_ends is None and record and "first_row" in record:
        switch = _switch(levels, start, hi, record, passing)
        if switch is None:
            break
        start, head, piece, next_record = switch
        closed.append({"finest_step_deg": record["finest_step_deg"]})   # (passed by the switch)
        pieces.append(head)
        record = next_record
    if record:
        closed.append(record)
    pieces.append(tuple(piece))
    for seg, alpha, tau in pieces[1:]:
        seg.entry = _entry(levels.machine, levels.path, seg.lo, alpha[0], tau[0])
    return pieces


def resolve(machine: Machine, toolpath: Toolpath, settings: ResolutionSettings | None = None,
            *, compare: bool = True, alpha_ends: tuple[float | None, float | None] | None = None,
            progress=None) -> Resolution:
    """Choose alpha (and tau) along ``toolpath`` on ``machine`` (module docstring).

    ``alpha_ends`` pins alpha (rad) at the first and last row of a one-segment path (None: that end free)
    (positioning moves must join the configurations before and after them).
    ``progress(fraction)`` hears how far the work is, after each chunk of samples
    evaluated: a segment's k-th pass over its samples (k = 0, 1, ...; repairs pass
    again, how often is not known ahead) covers the share 2^-(k+1) of it, the last
    pass over every sample the next 10 %, and the search of the rows that fail (where
    some do) the last 5 %."""
    settings = settings or ResolutionSettings()
    if toolpath.five_axis and settings.torsion_margin_deg > 0:
        machine = replace(machine, torsion_max=machine.torsion_max - math.radians(settings.torsion_margin_deg))
    path = PathPoses(machine, toolpath)
    space = StateSpace(machine, path, settings)
    n = len(toolpath)
    hear = progress or (lambda fraction: None)

    def passing(lo, hi):
        return lambda k: lambda row: hear(SEGMENT_SHARE * (lo + (hi - lo) * (
            1 - 0.5 ** k + 0.5 ** (k + 1) * (row - lo) / max(hi - lo, 1))) / n)
    alpha, tau = store.empty(n), store.empty(n)
    segments, closed, kept = [], [], []
    levels = _Levels(machine, path, settings, space)
    for lo, hi in toolpath.segments():
        for seg, a_s, t_s in _resolve_pieces(levels, lo, hi, alpha_ends, passing, closed, settings.reconfigure):
            start = seg.lo + (seg.entry is not None)      # (a switch row keeps the state the cut arrives in)
            for a, b in store.chunks(start, seg.hi):
                alpha[a:b], tau[a:b] = a_s[a - seg.lo:b - seg.lo], t_s[a - seg.lo:b - seg.lo]
            if seg.samples is not None:
                kept.append((start, seg.hi, seg.samples))
            segments.append(seg)
            del a_s, t_s
        store.release()
    poses, actuators, per_sample, failing = _per_sample(machine, path, settings.objective, alpha, tau, kept, hear)
    for seg in segments:
        seg.samples = None               # (their values are the resolution's now)
    resolution = Resolution(
        settings=settings, alphas_grid=space.alphas, path=path, alpha=alpha, tau=tau, poses=poses,
        actuators=actuators, kappa_v=per_sample["kappa_v"], kappa_w=per_sample["kappa_w"],
        sigma_min_ja=per_sample["sigma_min_ja"], dex=per_sample["dex"], worst=per_sample["worst"],
        segments=segments, infeasible=search_rows(space, failing, levels.finest(), lambda f: hear(
            SAMPLES_SHARE + (1 - SAMPLES_SHARE) * f)) if failing.size else [],
        singular_crossings=singular_crossings(path.s, segments), closed=[c for c in closed if "first_row" in c],
        finest_step_deg=min((c["finest_step_deg"] for c in closed), default=None))
    hear(1.0)
    if compare:
        resolution.comparison = compare_baselines(space, settings, segments)
    return resolution
