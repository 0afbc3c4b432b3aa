"""Cutting segments: the actuator spline through a subset of the samples, densified
where the TCP it produces strays from the programmed path, timed with the feed.

Units: the machine length unit; feeds per second here (per minute in files and
settings); rows 0-based; n samples of the segment, k spline points.
"""

from __future__ import annotations

import numpy as np

from .. import store
from ..frames import poses_to_transforms
from ..kinematics import forward_kinematics, inverse_kinematics
from ..machine import Machine
from ..resolve import Resolution, bracket
from ..toolpath import Toolpath
from .results import Timed, TimingSettings
from .stretch import pieces_at_corners, time_path

#: Spline points about r / SPLINE_POINTS_PER_R apart in s.
SPLINE_POINTS_PER_R = 50
#: Rounds of inserting programmed poses where the TCP strays beyond the tolerance.
DENSIFY_ROUNDS = 8


def feed_per_second(toolpath: Toolpath, lo: int, hi: int, settings: TimingSettings, machine: Machine) -> np.ndarray:
    """(hi - lo,) commanded feed of rows lo..hi-1, per second: ``settings.feed`` if set,
    else the file's, else the machine's default."""
    feed = toolpath.feed[lo:hi].copy()
    default = settings.feed if settings.feed is not None else machine.feed_default
    if settings.feed is not None:
        feed[:] = settings.feed
    feed = np.where(np.isnan(feed), default, feed)
    return feed / 60.0


def slowest_feed(toolpath, lo, hi, keep, settings, machine) -> np.ndarray:
    """(len(keep),) feed (length units per second) of each interval between kept samples
    (rows lo + keep): the slowest commanded since the previous kept sample. A chunk of
    rows at a time."""
    starts = np.concatenate([[0], keep[:-1] + 1])       # intervals tile 0..keep[-1] = hi - lo - 1
    out = np.full(len(keep), np.inf)
    for a, b in store.chunks(lo, hi):
        first = np.searchsorted(keep, a - lo)            # intervals ending at or after row a
        last = np.searchsorted(starts, b - lo)           # intervals starting before row b
        clipped = np.maximum(starts[first:last], a - lo) - (a - lo)
        feed = feed_per_second(toolpath, a, b, settings, machine)
        out[first:last] = np.minimum(out[first:last], np.minimum.reduceat(feed, clipped))
    return out


def tcp_deviation(machine: Machine, s, q, programmed_mid, poses):
    """Largest distance between the TCP that the actuator spline produces halfway between
    consecutive spline points (forward kinematics) and the programmed TCP there
    (programmed_mid (k - 1, 3), workpiece frame); and each midpoint's (k - 1,)."""
    import toppra as ta
    if len(s) < 2:
        return 0.0, np.zeros(0)
    # the actuator splines that time_path follows: one per stretch between corners
    q_mid = np.concatenate([ta.SplineInterpolator(s[a:b] - s[a], q[a:b])((s[a:b - 1] + s[a + 1:b]) / 2 - s[a])
                            for a, b in pieces_at_corners(s, q)])
    fk = forward_kinematics(machine.geometry, q_mid, poses[:-1])   # warm start: the point before
    tcp_mid = machine.platform_to_tool_poses(poses_to_transforms(fk.poses))[:, :3, 3]
    worst = np.linalg.norm(tcp_mid - programmed_mid, axis=1)
    worst[~fk.converged] = np.inf
    return float(worst.max()), worst


class _SplinePoints:
    """The spline points of a segment, in s order: s, q (actuators), tcp, platform poses,
    rows (fractional) and feed per second."""

    NAMES = ("s", "q", "tcp", "poses", "rows", "feed")

    def __init__(self, **columns):
        for name in self.NAMES:
            setattr(self, name, columns[name])

    def insert(self, **columns):
        order = np.argsort(np.concatenate([self.s, columns["s"]]), kind="stable")
        for name in self.NAMES:
            setattr(self, name, np.concatenate([getattr(self, name), columns[name]])[order])


def _initial_points(machine, toolpath, resolution: Resolution, lo, hi, settings, entry) -> _SplinePoints:
    """Samples about r / SPLINE_POINTS_PER_R apart in s (a spline through every sample of
    a dense piecewise-linear path would reproduce each corner and its noise, and crawl);
    the first in the configuration of ``entry`` where given."""
    s_all = resolution.s[lo:hi]
    marks = np.arange(s_all[0], s_all[-1], machine.geometry.r / SPLINE_POINTS_PER_R)
    keep = np.unique(np.concatenate([np.searchsorted(s_all, marks), [len(s_all) - 1]]))
    keep = keep[np.concatenate([[True], np.diff(s_all[keep]) > 1e-12 * max(s_all[-1] - s_all[0], 1e-300)])]
    rows = lo + keep
    q, poses = resolution.actuators[rows], resolution.poses[rows]
    if entry is not None:
        q[0], poses[0] = entry.actuators, entry.pose
    return _SplinePoints(s=s_all[keep], q=q, tcp=toolpath.positions[rows], poses=poses, rows=rows.astype(float),
                         feed=slowest_feed(toolpath, lo, hi, keep, settings, machine))


def time_cut(machine: Machine, toolpath: Toolpath, resolution: Resolution, lo: int, hi: int,
             settings: TimingSettings, entry=None) -> tuple[Timed, float, int]:
    """Time cutting segment lo..hi-1 (starting in the configuration of ``entry``, a
    :class:`pmcam.resolve.results.Entry`, where it begins with a reconfiguration).
    Wherever the TCP of the actuator spline strays from the programmed path by more than
    the tolerance, the programmed poses are inserted and the spline fitted again.
    Returns the timed segment, the largest TCP deviation (length unit) and the number of
    points inserted."""
    path = resolution.path
    s_all = resolution.s[lo:hi]
    pts = _initial_points(machine, toolpath, resolution, lo, hi, settings, entry)
    alpha, tau = resolution.alpha[lo:hi], resolution.tau[lo:hi]
    if entry is not None:                     # (row lo keeps the state the cut before arrives in)
        alpha, tau = np.concatenate([[entry.alpha], alpha[1:]]), np.concatenate([[entry.tau], tau[1:]])
    added = 0
    dev = 0.0
    for _ in range(DENSIFY_ROUNDS):
        mid_s = (pts.s[:-1] + pts.s[1:]) / 2
        programmed, _ = path.interpolate(mid_s, lo, hi)
        dev, worst = tcp_deviation(machine, pts.s, pts.q, programmed, pts.poses)
        if dev <= settings.tolerance:
            break
        bad = np.flatnonzero(worst > settings.tolerance)
        mid_s = mid_s[bad]
        pos, rot = path.interpolate(mid_s, lo, hi)
        mid_alpha = np.interp(mid_s, s_all, alpha)
        mid_tau = np.interp(mid_s, s_all, tau)
        mid_poses = path.platform_poses(pos, rot, mid_tau)
        j, frac = bracket(s_all, mid_s)                  # the fractional rows of the midpoints
        pts.insert(s=mid_s, q=inverse_kinematics(machine.geometry, mid_poses, mid_alpha[:, None]).actuators[:, 0],
                   tcp=pos, poses=mid_poses, rows=lo + (j + frac),
                   feed=pts.feed[bad + 1])
        added += len(bad)
    sigma = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts.tcp, axis=0), axis=1))])
    timed = time_path(machine, pts.s, pts.q, sigma, pts.feed, pts.rows, settings)
    return timed, dev, added
