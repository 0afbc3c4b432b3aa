"""Cutting segments: the actuator spline through a subset of the samples, its corners
blended (:mod:`pmcam.timing.blend`), densified where the TCP or the tool axis strays
from the programmed path, timed with the feed.

Spline points: rows about r / SPLINE_POINTS_PER_R apart in s (a spline through every
sample of a dense piecewise-linear path would reproduce each corner and its noise, and
crawl), none inside a corner's window (its edges are points), and the programmed poses
inserted where the spline strays. Each interval between spline points
is measured by forward kinematics (more often in and near windows), and the TCP arc
length the feed limits is the measured one (a blend is not the polyline's length).

Units: the machine length unit; feeds per second here (per minute in files and
settings); rows 0-based; n samples of the segment, k spline points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from pmcam.files import arrays as store
from pmcam.errors import RefusedError
from pmcam.machine.frames import poses_to_transforms
from pmcam.machine.kinematics import forward_kinematics, inverse_kinematics
from pmcam.machine.model import Machine
from pmcam.resolve import Resolution, bracket
from pmcam.toolpath import Toolpath
from pmcam.timing.results import Timed, TimingSettings
from pmcam.timing.blend import (BLEND_ROUNDS, corner_rows, graded_points, inside_windows, polyline_deviation,
                    window_half_lengths)
from pmcam.timing.path_timing import pieces_between, time_path

#: Spline points about r / SPLINE_POINTS_PER_R apart in s.
SPLINE_POINTS_PER_R = 50
#: Rounds of inserting programmed poses where the spline strays beyond the tolerances.
DENSIFY_ROUNDS = 8
#: Check points per interval in a window, within GRADED_REACH half-lengths of one, elsewhere 1.
WINDOW_CHECKS, GRADED_CHECKS, GRADED_REACH = 16, 2, 4.0
#: Rounds of halving the windows whose timed output samples stray beyond a tolerance (the
#: check points between the spline points held it, the samples between those did not).
SAMPLE_ROUNDS = 3


def feed_per_second(toolpath: Toolpath, lo: int, hi: int, settings: TimingSettings, machine: Machine) -> np.ndarray:
    """(hi - lo,) commanded feed of rows lo..hi-1, per second: ``settings.feed`` if set,
    else the file's, else the machine's default."""
    feed = toolpath.feed[lo:hi].copy()
    default = settings.feed if settings.feed is not None else machine.feed_default
    if settings.feed is not None:
        feed[:] = settings.feed
    feed = np.where(np.isnan(feed), default, feed)
    return feed / 60.0


@dataclass
class CutTiming:
    """A timed cutting segment, with the largest TCP deviation (length unit) and tool-axis
    deviation (deg) measured, the points inserted, the corners blended and the stops."""
    timed: Timed
    tcp_deviation: float
    axis_deviation: float
    inserted: int
    blends: int
    stops: int


class _SplinePoints:
    """The spline points of a segment, in s order: s, q (actuators), tcp, platform poses,
    rows (fractional) and feed per second."""

    NAMES = ("s", "q", "tcp", "poses", "rows", "feed")

    def __init__(self, **columns):
        for name in self.NAMES:
            setattr(self, name, columns[name])


def interval_feed(feed_rows, frac) -> np.ndarray:
    """(k,) feed of the interval ending at each spline point, at fractional rows frac (k,)
    of a segment whose rows have the feeds feed_rows (n,): the slowest commanded on the
    rows it crosses (a row's feed is that of the move ending there); the first point's,
    its row's."""
    out = np.full(len(frac), feed_rows[0])
    if len(frac) < 2:
        return out
    first = np.minimum(np.floor(frac[:-1]).astype(int) + 1, len(feed_rows) - 1)
    last = np.maximum(np.ceil(frac[1:] - 1e-9).astype(int), first)
    out[1:] = np.minimum(np.minimum.reduceat(feed_rows, first)[:len(first)], feed_rows[last])
    return out


class _Axes:
    """The programmed tool axes (rows, 3) of a path's tool frames, sliced like a row array."""

    def __init__(self, rotations):
        self.rotations = rotations

    def __getitem__(self, rows):
        return np.asarray(self.rotations[rows])[..., 2]


class _Cut:
    """A cutting segment (rows lo..hi-1): its path parameters, resolved states and
    feed, and the actuator spline points built from them (module docstring)."""

    def __init__(self, machine: Machine, toolpath: Toolpath, resolution: Resolution, lo, hi,
                 settings: TimingSettings, entry):
        self.machine, self.resolution, self.lo, self.hi = machine, resolution, lo, hi
        self.path, self.entry = resolution.path, entry
        self.s_all = np.asarray(resolution.s[lo:hi])
        self.alpha, self.tau = np.array(resolution.alpha[lo:hi]), np.array(resolution.tau[lo:hi])   # copies
        if entry is not None:                 # (row lo keeps the state the cut before arrives in)
            self.alpha[0], self.tau[0] = entry.alpha, entry.tau
        self.feed_rows = feed_per_second(toolpath, lo, hi, settings, machine)
        self.tolerance, self.angle_tolerance = settings.tolerance, settings.angle_tolerance
        self.spacing = machine.geometry.r / SPLINE_POINTS_PER_R
        marks = np.arange(self.s_all[0], self.s_all[-1], self.spacing)
        self.mark_rows = np.unique(np.concatenate([np.searchsorted(self.s_all, marks), [hi - lo - 1]]))
        self.axes = _Axes(self.path.rotations)

    def states(self, s_query):
        """Actuators (k, 7), platform poses (k, 6) and TCP positions (k, 3) on the
        programmed path at path parameters s_query (k,) (alpha and torsion interpolated)."""
        pos, rot = self.path.interpolate(s_query, self.lo, self.hi)
        poses = self.path.platform_poses(pos, rot, np.interp(s_query, self.s_all, self.tau))
        q = inverse_kinematics(self.machine.geometry, poses, np.interp(s_query, self.s_all, self.alpha)[:, None])
        return q.actuators[:, 0], poses, pos

    def points(self, s_corner, half, stop_rows, extra) -> tuple[_SplinePoints, np.ndarray]:
        """The spline points: the rows at the regular marks, the stop rows and both ends,
        outside the windows (s_corner - half, s_corner + half); the graded points on the
        windows' legs and the ``extra`` path parameters (densified) on the programmed path.
        Returns them and the indices of the stops among them."""
        lo, s_all = self.lo, self.s_all
        rows = np.unique(np.concatenate([[0], self.mark_rows, stop_rows - lo]))
        rows = rows[~inside_windows(s_all[rows], s_corner, half)]
        s_between = np.concatenate([graded_points(s_corner, half, (s_all[0], s_all[-1]), self.spacing), extra])
        s_between = s_between[~inside_windows(s_between, s_corner, half)]
        # a point between rows that falls on a row point is that row point
        j = np.clip(np.searchsorted(s_all[rows], s_between), 0, len(rows) - 1)
        close = np.minimum(np.abs(s_all[rows][j] - s_between), np.abs(s_all[rows][np.maximum(j - 1, 0)] - s_between))
        s_between = np.unique(s_between[close > 1e-9 * self.spacing])
        q_b, poses_b, tcp_b = self.states(s_between)
        q_r, poses_r = np.asarray(self.resolution.actuators[lo + rows]), np.asarray(self.resolution.poses[lo + rows])
        if self.entry is not None:
            q_r[0], poses_r[0] = self.entry.actuators, self.entry.pose
        jb, fb = bracket(s_all, s_between)
        s_pts = np.concatenate([s_all[rows], s_between])
        order = np.argsort(s_pts, kind="stable")
        frac = np.concatenate([rows.astype(float), jb + fb])[order]
        pts = _SplinePoints(s=s_pts[order], q=np.concatenate([q_r, q_b])[order],
                            tcp=np.concatenate([np.asarray(self.path.positions[lo + rows]), tcp_b])[order],
                            poses=np.concatenate([poses_r, poses_b])[order], rows=lo + frac,
                            feed=interval_feed(self.feed_rows, frac))
        stops = np.flatnonzero(np.isin(pts.rows, stop_rows.astype(float)))
        return pts, stops

    def measure(self, pts: _SplinePoints, stops, s_corner, half):
        """Check points between the spline points (WINDOW_CHECKS per window, GRADED_CHECKS
        near one, else one), the TCP (k,) and tool axis the spline gives there (forward
        kinematics), their deviations from the programmed polyline and, outside the
        windows, the largest actuator's from the resolved state at the same s. Returns the
        check points' path parameters, interval indices, TCPs and deviations (m, 3): TCP,
        axis (deg), actuator (0 in the windows)."""
        s = pts.s
        mid = (s[:-1] + s[1:]) / 2
        near = np.ones(len(mid), dtype=int)
        if len(s_corner):
            k = np.clip(np.searchsorted(s_corner, mid), 0, len(s_corner) - 1)
            kk = np.where(np.abs(mid - s_corner[np.maximum(k - 1, 0)]) < np.abs(mid - s_corner[k]), np.maximum(k - 1, 0), k)
            reach = np.abs(mid - s_corner[kk])
            near = np.where(reach < half[kk], WINDOW_CHECKS, np.where(reach < GRADED_REACH * half[kk], GRADED_CHECKS, 1))
        interval = np.repeat(np.arange(len(mid)), near)
        offset = np.arange(len(interval)) - np.repeat(np.cumsum(near) - near, near)
        share = (offset + 0.5) / near[interval]
        s_chk = s[interval] + share * (s[interval + 1] - s[interval])
        q_chk = np.empty((len(s_chk), 7))
        for a, b in pieces_between(len(s), stops):
            inside = (interval >= a) & (interval < b - 1)
            q_chk[inside] = CubicSpline(s[a:b], pts.q[a:b])(s_chk[inside])
        rows = pts.rows[interval] + share * (pts.rows[interval + 1] - pts.rows[interval])
        tcp, dev, ang = self.deviation(q_chk, pts.poses[interval], rows)
        # outside the windows the spline follows the resolved states, not only the polyline
        q_dev = np.zeros(len(s_chk))
        out = ~inside_windows(s_chk, s_corner, half)
        q_dev[out] = np.abs(q_chk[out] - self.states(s_chk[out])[0]).max(axis=1)
        return s_chk, interval, tcp, np.column_stack([dev, ang, q_dev])

    def deviation(self, q, guess, rows):
        """TCP (m, 3), by forward kinematics from actuators q (m, 7) warm-started at platform
        poses guess (m, 6), and its deviations (TCP, tool axis deg; (m,) each) from the
        programmed polyline near fractional rows (m,); inf where it does not converge."""
        fk = forward_kinematics(self.machine.geometry, q, guess)
        tool = self.machine.platform_to_tool_poses(poses_to_transforms(fk.poses))
        tcp = tool[:, :3, 3]
        dev, ang = polyline_deviation(self.path.positions, self.axes, self.lo, self.hi, rows, tcp, tool[:, :3, 2],
                                      (self.tolerance, self.angle_tolerance))
        dev[~fk.converged] = np.inf
        return tcp, dev, ang

    def sampled_deviation(self, samples, s_corner, half):
        """The output samples inside the windows (forward kinematics at every one; elsewhere
        the spline follows the programmed poses it was measured against), a chunk of samples
        at a time: the largest TCP and tool-axis deviations, each window's largest score
        (deviation / tolerance, the larger of the two; (len(s_corner),)) and the fractional
        row of the sample that scores worst (NaN where no sample is inside a window)."""
        worst, scores, row_worst = [0.0, 0.0], np.zeros(len(s_corner)), (0.0, math.nan)
        if len(s_corner) == 0:
            return worst[0], worst[1], scores, row_worst[1]
        local = np.arange(len(self.s_all), dtype=float)
        span_lo = self.lo + np.interp(s_corner - half, self.s_all, local)
        span_hi = self.lo + np.interp(s_corner + half, self.s_all, local)
        for a, b in store.chunks(0, len(samples.t)):
            row = np.asarray(samples.row[a:b])
            k = np.searchsorted(span_lo, row, side="right") - 1
            inside = np.flatnonzero((k >= 0) & (row <= span_hi[np.maximum(k, 0)]))
            if inside.size == 0:
                continue
            guess = np.asarray(self.resolution.poses[np.floor(row[inside]).astype(int)])
            _, dev, ang = self.deviation(np.asarray(samples.position[a:b])[inside], guess, row[inside])
            worst = [max(worst[0], float(dev.max())), max(worst[1], float(ang.max()))]
            score = np.maximum(dev / self.tolerance, ang / self.angle_tolerance)
            np.maximum.at(scores, k[inside], score)
            i = int(np.argmax(score))
            if score[i] > row_worst[0]:
                row_worst = (float(score[i]), float(row[inside][i]))
        return worst[0], worst[1], scores, row_worst[1]


def _arc_length(pts: _SplinePoints, interval, tcp) -> np.ndarray:
    """(k,) TCP arc length at the spline points, through the measured check points."""
    chain = np.concatenate([pts.tcp, tcp])
    order = np.lexsort((np.concatenate([np.zeros(len(pts.s)), np.ones(len(interval))]),
                        np.concatenate([np.arange(len(pts.s)), interval])))
    steps = np.linalg.norm(np.diff(chain[order], axis=0), axis=1)
    at = np.flatnonzero(order < len(pts.s))             # where the spline points sit in the chain
    return np.concatenate([[0.0], np.cumsum(steps)])[at]


def _stray(pts: _SplinePoints, interval, s_chk, score, devs, settings: TimingSettings) -> RefusedError:
    """The refusal of a spline that still strays after every round: the worst check
    point's row (1-based, of the move ending there) and its deviations."""
    i = int(np.argmax(score))
    j = interval[i]
    share = (s_chk[i] - pts.s[j]) / max(pts.s[j + 1] - pts.s[j], 1e-300)
    row = int(np.ceil(pts.rows[j] + share * (pts.rows[j + 1] - pts.rows[j]))) + 1
    dev, ang, q_dev = devs[i]
    return RefusedError(f"near row {row} the actuator spline leaves the programmed path by {dev:.3g}, the "
                        f"tool axis by {ang:.3g} deg and the resolved actuators by {q_dev:.3g} (tolerances "
                        f"{settings.tolerance:g}, --angle-tolerance {settings.angle_tolerance:g}) even "
                        f"after densifying the path")


def time_cut(machine: Machine, toolpath: Toolpath, resolution: Resolution, lo: int, hi: int,
             settings: TimingSettings, entry=None) -> CutTiming:
    """Time cutting segment lo..hi-1 (starting in the configuration of ``entry``, a
    :class:`pmcam.resolve.results.Entry`, where it begins with a reconfiguration).

    Corners are blended (:mod:`pmcam.timing.blend`): a window that breaks the TCP or the
    angle tolerance is halved, down to the smallest worth blending, then the machine stops there.
    Elsewhere, wherever the spline strays beyond the tolerances, the programmed pose is
    inserted. The output samples inside the windows are measured once timed; a window
    where one strays is halved and the cut fitted and timed again (SAMPLE_ROUNDS)."""
    cut = _Cut(machine, toolpath, resolution, lo, hi, settings, entry)
    s_all = cut.s_all
    rows_c, turns = corner_rows(resolution.actuators, lo, hi)
    s_c = s_all[rows_c - lo]
    half, floor = window_half_lengths(s_c, turns, (s_all[0], s_all[-1]), settings.tolerance,
                                      settings.angle_tolerance, machine.geometry.r, cut.spacing,
                                      settings.blend_max_deg)
    for _ in range(SAMPLE_ROUNDS + 1):
        pts, stops, windows, interval, tcp, devs, inserted = _fit(cut, s_c, rows_c, half, floor, settings)
        sigma = _arc_length(pts, interval, tcp)
        timed = time_path(machine, pts.s, pts.q, sigma, pts.feed, pts.rows, settings, stops=stops)
        dev_out, ang_out, scores, row = cut.sampled_deviation(timed.samples, *windows)
        if not (scores > 1.0).any():
            break
        blended = np.flatnonzero(half > 0)[scores > 1.0]
        half[blended] /= 2
        half[blended[half[blended] < floor[blended]]] = 0.0
    else:
        raise RefusedError(f"near row {int(np.ceil(row)) + 1} the timed path leaves the programmed one by "
                           f"{dev_out:.3g}, the tool axis by {ang_out:.3g} deg (tolerances {settings.tolerance:g}, "
                           f"--angle-tolerance {settings.angle_tolerance:g}) even after halving its blends "
                           f"{SAMPLE_ROUNDS} times")
    dev, ang = devs[:, 0].max(initial=0.0), devs[:, 1].max(initial=0.0)
    return CutTiming(timed, max(float(dev), dev_out), max(float(ang), ang_out),
                     inserted, len(windows[0]), len(stops))


def _fit(cut: _Cut, s_c, rows_c, half, floor, settings: TimingSettings):
    """Fit the spline points of a cut to the tolerances (:func:`time_cut`): windows that
    break one halved in place in ``half`` (to a stop below ``floor``), programmed poses
    inserted where the spline strays elsewhere. Returns the points, the stops among them,
    the windows (corners' s, half-lengths) blended, the check points' intervals, TCPs and
    deviations, and the number of poses inserted."""
    extra = np.zeros(0)
    tol, ang_tol = settings.tolerance, settings.angle_tolerance
    for _ in range(BLEND_ROUNDS + DENSIFY_ROUNDS):
        blend = half > 0
        windows = s_c[blend], half[blend].copy()          # those of the points built this round
        pts, stops = cut.points(*windows, rows_c[~blend], extra)
        s_chk, interval, tcp, devs = cut.measure(pts, stops, *windows)
        score = (devs / [tol, ang_tol, tol]).max(axis=1)
        bad = score > 1.0
        if not bad.any():
            return pts, stops, windows, interval, tcp, devs, len(extra)
        # a bad check point near a window halves it (a blend that fails at its floor
        # becomes a stop); elsewhere the programmed pose is inserted where it is worst
        k = np.clip(np.searchsorted(s_c, s_chk[bad]), 0, max(len(s_c) - 1, 0))
        owner = np.full(bad.sum(), -1)
        for kk in (k, np.maximum(k - 1, 0)) if len(s_c) else ():
            hit = (half[kk] > 0) & (np.abs(s_chk[bad] - s_c[kk]) < GRADED_REACH * half[kk])
            owner = np.where((owner < 0) & hit, kk, owner)
        shrink = np.unique(owner[owner >= 0])
        half[shrink] /= 2
        half[shrink[half[shrink] < floor[shrink]]] = 0.0
        lone = np.flatnonzero(bad)[owner < 0]
        if lone.size:
            worst = {}
            for i, sc in zip(lone, score[lone]):
                if sc > worst.get(interval[i], (0.0, 0))[0]:
                    worst[interval[i]] = (sc, i)
            extra = np.concatenate([extra, s_chk[[i for _, i in worst.values()]]])
    raise _stray(pts, interval, s_chk, score, devs, settings)
