"""Timing one path from rest to rest: corners, stretches, and the limit checks that
tighten the jerk program where a sample exceeds a limit.

At the corners of the path (its actuator chords turn by more than CORNER_DEG) the
machine stops, and each stretch between them has its own actuator spline: one spline
through a corner would ring, its third derivative large for several knots on either
side. Each stretch: TOPP-RA's optimum (:mod:`pmcam.timing.topp`), then a jerk-limited
profile below it, its samples checked against every limit by finite differences. The
fast way is the optimum filtered by a moving average in time
(:mod:`pmcam.timing.filtered`), taken where it holds every limit and the feed and costs
no more than a stop-and-start over the optimum: a raster's passes between stops, for
example, with no program solved. Elsewhere (the speed changes along the stretch) the
jerk program (:mod:`pmcam.timing.jerk`) is solved and its exact profile sampled
(:mod:`pmcam.timing.profile_samples`); a limit that a sample exceeds is tightened around it and
the program solved again; the last resort slows the whole stretch uniformly (velocity
by c, acceleration by c^2, jerk by c^3). Units: seconds, the machine length unit, feeds
per second; k gridpoints.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.files import arrays as store
from pmcam.errors import RefusedError
from pmcam.machine.model import Machine
from pmcam.timing.filtered import Profile, filtered_samples, smallest_window
from pmcam.timing.jerk import jerk_limited_pieces
from pmcam.timing.results import Samples, Timed, TimingSettings
from pmcam.timing.profile_samples import DEGENERATE, Degenerate, actuator_samples, sample_pieces
from pmcam.timing.topp import FEED_LIMIT, binding_limits, optimum_duration, toppra, toppra_failure

CORNER_DEG = 20.0       # a turn of the actuator path's chords beyond this is a corner
#: A stretch gets at least this many gridpoints (resampled along its own spline).
MIN_GRIDPOINTS = 8
#: Rounds of tightening the limits a sample exceeds, then of slowing the stretch uniformly.
TIGHTEN_ROUNDS, SLOW_ROUNDS = 6, 20
#: A tightened limit is set to this share of what the sample needed; slowing overshoots by 1 %.
TIGHTEN_SHARE, SLOW_EXTRA = 0.97, 1.01
#: A sample counts as at the feed when the TCP runs at this share of it or faster.
AT_FEED = 0.99
#: The filtered optimum (the fast way) is taken where it costs at most FILTER_ACCEPT times
#: the largest a_i / j_i (the window of a jump from rest to an acceleration limit) over
#: the optimum, holds every limit within FILTER_ROUNDS windows, and runs within
#: FEED_SLACK of the feed.
FILTER_ACCEPT, FILTER_ROUNDS, FEED_SLACK = 1.0, 3, 1.001


def corners(q) -> np.ndarray:
    """Interior sample indices (of q (k, 7)) where the actuator path turns by more than
    CORNER_DEG between consecutive chords: corners of the programmed path, which a
    cubic spline through them would round with a ringing third derivative on either side."""
    if len(q) < 3:
        return np.zeros(0, dtype=int)
    chord = np.diff(q, axis=0)
    norm = np.linalg.norm(chord, axis=1)
    moving = norm > 1e-12 * max(norm.max(), 1e-300)
    u = chord / np.where(moving, norm, 1.0)[:, None]
    cos = np.einsum("ij,ij->i", u[:-1], u[1:])
    turn = moving[:-1] & moving[1:] & (cos < math.cos(math.radians(CORNER_DEG)))
    return np.flatnonzero(turn) + 1


def pieces_between(n: int, stops) -> list[tuple[int, int]]:
    """(start, stop) ranges of n samples between the interior sample indices ``stops``
    (each stop in both), or one range."""
    stops = np.asarray(stops, dtype=int)
    cut = np.unique(np.concatenate([[0], stops[(stops > 0) & (stops < n - 1)], [n - 1]]))
    return [(int(a), int(b) + 1) for a, b in zip(cut[:-1], cut[1:])]


def ruckig_move(machine: Machine, start, target, rate: float, velocity_max=None, margin: float = 1.0) -> Samples:
    """Jerk-limited, time-synchronised move of seven actuators from rest at ``start`` (7,)
    to rest at ``target`` (7,), sampled at ``rate`` (a whole number of samples), within
    ``margin`` times the machine's limits (the velocity's ``velocity_max`` (7,) where given).
    A plan's moves keep its margin: at the limits themselves, the samples' finite
    differences pass them by rounding, and a controller's limiter would clip them."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    act = machine.actuators
    otg = Ruckig(7)
    inp = InputParameter(7)
    inp.current_position = list(map(float, start))
    inp.current_velocity = [0.0] * 7
    inp.current_acceleration = [0.0] * 7
    inp.target_position = list(map(float, target))
    inp.target_velocity = [0.0] * 7
    inp.target_acceleration = [0.0] * 7
    inp.max_velocity = list(map(float, act.velocity_max * margin if velocity_max is None else velocity_max))
    inp.max_acceleration = list(map(float, act.acceleration_max * margin))
    inp.max_jerk = list(map(float, act.jerk_max * margin))
    trajectory = Trajectory(7)

    def calculate():
        try:                    # (ruckig's error codes beyond its enum raise ValueError)
            result = otg.calculate(inp, trajectory)
        except ValueError as exc:
            result = ("its trajectory would last longer than ruckig's numerical limit (a feed this slow?)"
                      if "-101" in str(exc) else exc)
        if result not in (Result.Working, Result.Finished):
            raise RefusedError(f"ruckig could not plan a move from {np.round(start, 6).tolist()} to "
                               f"{np.round(target, 6).tolist()} within the limits ({result})")
    calculate()
    # a whole number of output samples, so that every part of a plan keeps the same rate
    steps = max(1, int(math.ceil(trajectory.duration * rate - 1e-9)))
    if abs(steps / rate - trajectory.duration) > 1e-12:
        inp.minimum_duration = steps / rate
        calculate()
    t = np.arange(steps + 1) / rate
    p, v, a = (np.empty((len(t), 7)) for _ in range(3))
    for i, ti in enumerate(t):
        p[i], v[i], a[i] = trajectory.at_time(float(ti))
    return Samples(t, p, v, a, np.full(len(t), np.nan))


def rest_to_rest(length: float, v: float, a: float) -> float:
    """Duration (s) of the velocity- and acceleration-limited move over ``length`` from rest
    to rest: a trapezoid, or a triangle where it never reaches ``v``."""
    return 2 * math.sqrt(length / a) if v * v >= a * length else length / v + v / a


def line_optimum(dq, vmax, amax) -> float:
    """:func:`rest_to_rest` of a straight line in joint space whose actuators move by
    |dq| (7,) within vmax and amax (7,): along it, the path parameter u from 0 to 1."""
    moving = dq > 1e-15
    v_u = float(np.min(np.where(moving, vmax / np.maximum(dq, 1e-300), np.inf)))
    a_u = float(np.min(np.where(moving, amax / np.maximum(dq, 1e-300), np.inf)))
    return rest_to_rest(1.0, v_u, a_u)


def _chord(machine: Machine, s, q, sigma, feed, rows, settings: TimingSettings) -> Timed:
    """A stretch of two samples, a straight chord in joint space between two stops: ruckig's
    jerk-limited move, its velocities scaled so that the TCP (sigma (2,) long) keeps the
    feed, and the velocity- and acceleration-limited time of the same line."""
    act = machine.actuators
    dq = np.abs(q[1] - q[0])
    length = float(sigma[1] - sigma[0])
    vmax = act.velocity_max * settings.margin
    if np.isfinite(feed[1]) and length > 0:
        vmax = np.minimum(vmax, np.maximum(feed[1] * dq / length, 1e-12))
    samples = ruckig_move(machine, q[0], q[1], settings.rate, vmax, settings.margin)
    optimum = line_optimum(dq, vmax, act.acceleration_max)
    major = int(np.argmax(dq))
    share = (samples.position[:, major] - q[0, major]) / (q[1, major] - q[0, major]) if dq[major] > 0 else 0.0
    samples.row = rows[0] + np.clip(share, 0.0, 1.0) * (rows[1] - rows[0])
    grid_rows = np.asarray(rows, dtype=float)
    slow = np.unique(np.floor(grid_rows + 1e-9).astype(int)) if np.isfinite(feed[1]) else np.zeros(0, dtype=int)
    return Timed(samples, optimum, float(samples.t[-1]), np.asarray(s, dtype=float) - s[0], np.zeros(2), grid_rows,
                 np.full(2, FEED_LIMIT), 0.0, slow)


def _at_least(count, s, q, sigma, feed, rows):
    """A stretch with fewer than ``count`` samples, resampled evenly in s along its own
    spline (a line through two samples), so that TOPP-RA has gridpoints between its
    rests; feed: the stretch's slowest."""
    if len(s) >= count:
        return s, q, sigma, feed, rows
    from scipy.interpolate import CubicSpline
    fine = np.linspace(s[0], s[-1], count)
    return (fine, CubicSpline(s, q)(fine) if len(s) > 2 else q[0] + np.outer((fine - s[0]) / (s[-1] - s[0]), q[-1] - q[0]),
            np.interp(fine, s, sigma), np.full(count, np.min(feed[1:]) if len(feed) > 1 else feed[0]),
            np.interp(fine, s, rows))


def time_path(machine: Machine, s, q, sigma, feed, rows, settings: TimingSettings, stops=None) -> Timed:
    """Time-parameterise one path: s (k,) increasing, q (k, 7) actuators, sigma (k,) TCP
    arc length, feed (k,) per second (the move ending at sample i uses feed[i]; inf for
    none), rows (k,) toolpath rows of the samples (for reports).

    The machine stops at the sample indices ``stops`` (by default the path's corners,
    :func:`corners`; a cut blends its corners and passes the stops it keeps): each stretch
    between them has its own actuator spline and is timed from rest to rest
    (:func:`time_stretch`)."""
    parts = [_chord(machine, s[a:b], q[a:b], sigma[a:b] - sigma[a], feed[a:b], rows[a:b], settings)
             if b - a == 2 and stops is not None else
             time_stretch(machine, *_at_least(MIN_GRIDPOINTS, s[a:b], q[a:b], sigma[a:b] - sigma[a],
                                              feed[a:b], rows[a:b]), settings)
             for a, b in pieces_between(len(s), corners(q) if stops is None else stops)]
    if len(parts) == 1:
        return parts[0]
    offsets = np.concatenate([[0.0], np.cumsum([p.grid_s[-1] for p in parts])])
    total = sum(p.duration for p in parts)

    def joined(name):             # the corner gridpoint appears once
        return np.concatenate([getattr(p, name)[(1 if i else 0):] for i, p in enumerate(parts)])
    return Timed(Samples.concatenate([p.samples for p in parts]), sum(p.optimum for p in parts), total,
                 np.concatenate([p.grid_s[(1 if i else 0):] + offsets[i] for i, p in enumerate(parts)]),
                 joined("grid_sd"), joined("grid_rows"), joined("binding"),
                 sum(p.executed_at_feed * p.duration for p in parts) / max(total, 1e-300),
                 np.unique(np.concatenate([p.executed_slow_rows for p in parts])))


def _degenerate_failure(rows, duration, optimum) -> RefusedError:
    first, last = rows[0], rows[-1]
    where = (f"of rows {int(first) + 1}-{int(last) + 1}" if np.isfinite(first) and np.isfinite(last)
             else "of a positioning move")
    return RefusedError(f"the jerk-limited profile {where} would take {duration:.4g} s, more than "
                        f"{DEGENERATE:g} times the velocity- and acceleration-limited {optimum:.4g} s: "
                        "the jerk program degenerated; nothing was planned")


class _Stretch:
    """One stretch's spline, limits and the sampling of its jerk-limited profile."""

    def __init__(self, machine: Machine, s0, q, sigma, feed, rows, settings: TimingSettings):
        import toppra as ta
        from scipy.interpolate import CubicSpline
        ta.setup_logging("WARNING")
        self.machine, self.s0, self.feed, self.rows, self.settings = machine, s0, feed, rows, settings
        act = machine.actuators
        self.path = ta.SplineInterpolator(s0, np.column_stack([q, sigma]))
        self.cspl = CubicSpline(s0, q)            # the same spline as toppra's, with its third derivative
        amax = act.acceleration_max * settings.margin
        self.optimum = optimum_duration(machine, self.path, s0, feed)
        instance, self.sd = toppra(self.path, s0, feed, act.velocity_max * settings.margin, amax)
        if self.sd is None:
            raise toppra_failure(machine, instance, self.path, s0, rows)
        self.binding = binding_limits(machine, self.path, s0, self.sd, feed, settings.margin)
        n = len(s0)
        self.limits = (self.sd ** 2, np.tile(amax, (n, 1)), np.tile(act.jerk_max * settings.margin, (n, 1)))
        # A profile far slower than the optimum is a degenerate program, not a plan (and
        # sampling it would ask for billions of samples).
        self.longest = DEGENERATE * max(self.optimum, 1.0 / settings.rate)

    def pieces(self):
        xbar, acc, jerk = self.limits
        return jerk_limited_pieces(self.cspl, self.s0, xbar, acc, jerk, self.settings.jerk_iterations,
                                   self.settings.lp_window)

    def sampled(self, pieces, slow=1.0):
        """(t, s, s_dot, s_ddot) and (position, velocity, acceleration, ratios)."""
        try:
            profile = sample_pieces(pieces, self.settings.rate, slow, self.longest)
        except Degenerate as exc:
            raise _degenerate_failure(self.rows, exc.duration, self.optimum) from None
        return profile, actuator_samples(self.machine, self.path, *profile[1:], self.settings.rate)

    def tighten(self, s_t, ratios) -> bool:
        """Tighten each limit that a sample exceeds at the gridpoints on either side of it;
        False where no sample exceeds any."""
        over = np.concatenate([a + np.flatnonzero(ratios[a:b].max(axis=1) > 1.0)
                               for a, b in store.chunks(0, len(ratios))])
        if over.size == 0:
            return False
        k = np.clip(np.searchsorted(self.s0, s_t[over]), 1, len(self.s0) - 1)
        for col, limit in enumerate(self.limits):
            hit = ratios[over, col] > 1.0
            f = TIGHTEN_SHARE / ratios[over, col][hit]
            for kk in (k[hit] - 1, k[hit]):
                np.minimum.at(limit, kk, limit[kk] * (f ** 2 if col == 0 else f[:, None]))
        return True

    def filtered(self):
        """The optimum filtered in time to the jerk limits (:mod:`pmcam.timing.filtered`):
        samples as :meth:`sampled` gives them, or None where they still break a limit
        after FILTER_ROUNDS longer windows, or where the filter costs more than
        FILTER_ACCEPT times the largest a_i / j_i over the optimum (where the speed
        changes along the stretch, the linear program does better)."""
        act, margin = self.machine.actuators, self.settings.margin
        amax, jmax = act.acceleration_max * margin, act.jerk_max * margin
        # A speed change dv filtered by a window T = a / j from acceleration a takes
        # dv / a + a / j, least at a = sqrt(dv j): the jerk-limited optimum of the change.
        peak = np.abs(self.path(self.s0, 1)[:, :7] * self.sd[:, None]).max(axis=0)
        softer = np.maximum(np.minimum(amax, np.sqrt(peak * jmax)), 1e-3 * amax)
        sd = self.sd
        if np.any(softer < 0.99 * amax):
            _, sd = toppra(self.path, self.s0, self.feed, act.velocity_max * margin, softer)
            if sd is None:
                return None
        profile, base = Profile(self.s0, sd), Profile(self.s0, self.sd).duration
        if profile.duration > self.longest:
            return None

        def accelerations(t):
            _, s, sd, sdd = profile.at(t)
            return self.path(s, 1)[:, :7] * sdd[:, None] + self.path(s, 2)[:, :7] * sd[:, None] ** 2
        natural = float(np.max(amax / jmax))            # the window of a jump from rest to a limit
        window = smallest_window(profile, accelerations, jmax, 2 * natural)
        for _ in range(FILTER_ROUNDS if window is not None else 0):
            if profile.duration + window > base + FILTER_ACCEPT * natural:
                return None
            t, s, sd, sdd = filtered_samples(profile, window, self.settings.rate)
            actuators = actuator_samples(self.machine, self.path, s, sd, sdd, self.settings.rate)
            worst, fed = actuators[3].max(axis=0), self.within_feed(s, sd)
            if worst.max() <= 1.0 and fed:
                return (t, s, sd, sdd), actuators
            if worst[:2].max() > 1.0 or not fed:
                return None
            window *= float(worst[2]) * SLOW_EXTRA           # only the jerk: a longer window
        return None

    def speed_and_feed(self, s_t, sd_t):
        """The TCP's speed at samples s_t with s_dot sd_t (m,) and the commanded feed there
        (the interval's; inf for none), (m,) each."""
        k = np.clip(np.searchsorted(self.s0, s_t, side="left"), 1, len(self.s0) - 1)
        return self.path(s_t, 1)[:, 7] * sd_t, self.feed[k]

    def within_feed(self, s_t, sd_t) -> bool:
        """Whether the TCP keeps within FEED_SLACK of the commanded feed at every sample."""
        for a, b in store.chunks(0, len(s_t)):
            speed, feed = self.speed_and_feed(s_t[a:b], sd_t[a:b])
            if np.any(speed > FEED_SLACK * feed):
                return False
        return True

    def feed_share(self, s_t, sd_t):
        """The samples' rows (N,), the share of samples at the commanded feed and the rows
        (0-based) of those below it."""
        grid_rows = np.asarray(self.rows, dtype=float)
        row = store.empty(len(s_t))
        at_feed, slow = 0, []
        for a, b in store.chunks(0, len(s_t)):
            row[a:b] = np.interp(s_t[a:b], self.s0, grid_rows)
            speed, feed = self.speed_and_feed(s_t[a:b], sd_t[a:b])
            fed = np.isfinite(feed)
            fast = fed & (speed >= AT_FEED * feed)
            at_feed += int(fast.sum())
            slow.append(np.floor(np.interp(s_t[a:b][~fast & fed], self.s0, grid_rows) + 1e-9).astype(int))
        share = at_feed / len(s_t) if len(s_t) else 1.0
        return row, share, np.unique(np.concatenate(slow or [np.zeros(0, int)]))


def _programmed(st: _Stretch):
    """The jerk program's samples, its limits tightened where a sample exceeds one, and
    at last the whole stretch slowed uniformly."""
    for _ in range(TIGHTEN_ROUNDS):
        pieces = st.pieces()
        profile, actuators = st.sampled(pieces)
        if not st.tighten(profile[1], actuators[3]):
            return profile, actuators
    c = 1.0
    for _ in range(SLOW_ROUNDS):
        ratios = actuators[3]
        c *= max(ratios[:, 0].max(), math.sqrt(ratios[:, 1].max()), ratios[:, 2].max() ** (1 / 3)) * SLOW_EXTRA
        profile, actuators = st.sampled(pieces, c)
        if actuators[3].max() <= 1.0:
            break
    return profile, actuators


def time_stretch(machine: Machine, s, q, sigma, feed, rows, settings: TimingSettings) -> Timed:
    """Time one stretch of path without corners, from rest to rest (the arguments of
    :func:`time_path`; module docstring): the filtered optimum where it serves, else the
    jerk program."""
    st = _Stretch(machine, s - s[0], q, sigma, feed, rows, settings)
    (t, s_t, sd_t, _), (position, velocity, acceleration, _) = st.filtered() or _programmed(st)
    row, share, slow_rows = st.feed_share(s_t, sd_t)
    samples = Samples(t, position, velocity, acceleration, row)
    return Timed(samples, st.optimum, float(t[-1]), st.s0, st.sd, np.asarray(rows, dtype=float), st.binding,
                 share, slow_rows)
