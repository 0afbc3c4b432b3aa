"""The jerk-limited profile: the velocity- and acceleration-limited optimum, filtered in
time by a moving average.

TOPP-RA's optimum along a stretch (rest to rest) is s(t) with a constant s_ddot on each
gridpoint interval: s_ddot jumps, so the actuators' jerk is unbounded. Its moving average
over a window of T seconds,

    s_f(t) = (1 / T) * integral of s over [t - T, t],

starts and ends at rest, visits the same path (s_f lies between the positions s passed
through in the window) and lasts T longer. Its derivatives are differences of the
original's, ``s_f' = (s(t) - s(t - T)) / T``, ``s_f'' = (s'(t) - s'(t - T)) / T`` and
``s_f''' = (s''(t) - s''(t - T)) / T``: continuous acceleration, bounded jerk, evaluated
exactly at any t from the original's gridpoint times. To first order (actuator
derivatives constant over a window) an actuator's acceleration is the window's mean of
the original's and its jerk ``(a_i(t) - a_i(t - T)) / T``; T is the smallest window for
which that stays within every jerk limit (found by bisection on the original profile),
at most twice the longest a_i / j_i. What the first order leaves out (the path's
curvature within a window, the average's speed above a dip of the limit curve) is
caught on the output samples: :mod:`pmcam.timing.path_timing` widens the window where only
the jerk is exceeded, and solves the jerk program instead where more is, or where the
filter costs more than a stop-and-start (on a stretch whose speed changes along it, the
program does better).

The cost is linear in the gridpoints and the samples: no program is solved. Units:
seconds and the path parameter s; k gridpoints, N samples.
"""

from __future__ import annotations

import numpy as np

from pmcam.files import arrays as store
from pmcam.timing.profile_samples import stretched_clock

#: Bisection steps for the window and the time step (share of the window) of the check.
WINDOW_STEPS, CHECK_SHARE = 24, 0.125
#: The most check times a window is found on, so that its arrays (check times by 8 DOF)
#: stay a few MB: 2^17 times, about 200 s of a stretch on seed. Longer stretches go to
#: the jerk program, which walks them in windows (long cycles keep their memory bound).
MOST_CHECKS = 1 << 17


class Profile:
    """The optimum s(t) from s_dot (k,) at gridpoints s0 (k,), s0[0] = 0: gridpoint times
    t (k,), and the constant s_ddot u (k - 1,) on each interval."""

    def __init__(self, s0, sd):
        assert s0[0] == 0.0, "a profile's path parameter starts at 0"
        self.s0, self.sd = np.asarray(s0, dtype=float), np.maximum(np.asarray(sd, dtype=float), 0.0)
        h = np.diff(self.s0)
        mean = np.maximum(self.sd[:-1] + self.sd[1:], 1e-300)
        dt = 2 * h / mean
        self.t = np.concatenate([[0.0], np.cumsum(dt)])
        self.u = (self.sd[1:] - self.sd[:-1]) / np.maximum(dt, 1e-300)
        # the antiderivative of s at the gridpoint times
        step = self.s0[:-1] * dt + self.sd[:-1] * dt ** 2 / 2 + self.u * dt ** 3 / 6
        self.area = np.concatenate([[0.0], np.cumsum(step)])

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t):
        """S (the antiderivative), s, s_dot and s_ddot at times t (m,); at rest before
        the start and after the end."""
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        tau = np.clip(t, 0.0, self.t[-1]) - self.t[k]
        s0, v0, u = self.s0[k], self.sd[k], self.u[k]
        s = s0 + v0 * tau + u * tau ** 2 / 2
        area = self.area[k] + s0 * tau + v0 * tau ** 2 / 2 + u * tau ** 3 / 6
        inside = (t >= 0.0) & (t <= self.t[-1])
        area = np.where(t < 0.0, 0.0, area) + np.where(t > self.t[-1], self.s0[-1] * (t - self.t[-1]), 0.0)
        return (area, s, np.where(inside, v0 + u * tau, 0.0),
                np.where(inside & (t < self.t[-1]), u, 0.0))


def filtered(profile: Profile, window: float, t):
    """s, s_dot, s_ddot of the moving average (module docstring) at times t (m,) in
    [0, duration + window]."""
    a1, s1, v1, _ = profile.at(t)
    a0, s0, v0, _ = profile.at(t - window)
    return (a1 - a0) / window, (s1 - s0) / window, (v1 - v0) / window


def smallest_window(profile: Profile, accelerations, jerk_max, longest: float) -> float | None:
    """The smallest window T <= ``longest`` for which every actuator's first-order jerk
    (a_i(t) - a_i(t - T)) / T stays within jerk_max (7,), where ``accelerations(t)``
    gives the original's actuator accelerations (m, 7) at times t (module docstring);
    None for a profile longer than MOST_CHECKS check times."""
    lo, hi = 0.0, longest
    step = CHECK_SHARE * longest / 8
    if (profile.duration + longest) / step > MOST_CHECKS:
        return None
    t = np.arange(0.0, profile.duration + longest + step, step)
    acc = accelerations(t)

    def holds(window):
        lag = max(int(round(window / step)), 1)
        jump = np.abs(acc[lag:] - acc[:-lag]).max(axis=0) if lag < len(acc) else np.abs(acc).max(axis=0)
        return bool(np.all(jump <= jerk_max * lag * step))
    if holds(step):
        return step
    for _ in range(WINDOW_STEPS):
        mid = (lo + hi) / 2
        if holds(mid):
            hi = mid
        else:
            lo = mid
        if hi - lo < step:
            break
    return hi


def filtered_samples(profile: Profile, window: float, rate: float):
    """t, s, s_dot, s_ddot of the filtered profile sampled at ``rate``, stretched to a
    whole number of samples, in :mod:`pmcam.files.arrays` arrays a chunk at a time. Ends
    exactly at rest."""
    total = profile.duration + window
    c, t, s, sd, sdd = stretched_clock(total, rate)
    for a, b in store.chunks(0, len(t)):
        sa, sda, sdda = filtered(profile, window, np.minimum(t[a:b] / c, total))
        s[a:b], sd[a:b], sdd[a:b] = sa, sda / c, sdda / c ** 2
    s[-1], sd[-1], sdd[-1] = profile.s0[-1], 0.0, 0.0
    return t, s, sd, sdd

