"""Sampling a jerk-limited profile at the output rate, and the limit checks on samples.

A profile is x = s_dot^2 on gridpoints s0 (slopes d = dx/ds): the C1 piecewise quadratic
of :mod:`pmcam.timing.jerk` between the second and the last-but-one gridpoints, and the
constant-jerk start and stop ``s = j t^3 / 6`` on the first and last intervals, which
meet it with the same s_dot and s_ddot. t(s) is integrated by Gauss-Legendre quadrature
on a fine grid and inverted by Newton's method at the sample times, so that the samples'
finite differences are the profile's. The duration is stretched to a whole number of
samples (a slowdown of at most one sample period). Units: seconds; N samples, 7 actuators.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.files import arrays as store

#: A jerk-limited profile more than this many times slower than the velocity- and
#: acceleration-limited optimum is refused as a degenerate program.
DEGENERATE = 100.0
#: Fine-grid intervals per gridpoint interval for t(s), Gauss-Legendre nodes per fine
#: interval, and Newton steps inverting t(s).
FINE_PER_INTERVAL, QUADRATURE_NODES, NEWTON_STEPS = 8, 6, 6


class Degenerate(Exception):
    """A profile longer than allowed; ``duration`` (s) says how long."""

    def __init__(self, duration):
        self.duration = duration


class _Profile:
    """x(s) and x'(s) of a profile on s0 with values x and slopes d at the gridpoints."""

    def __init__(self, s0, x, d):
        self.s0, self.x, self.d = s0, np.maximum(x, 0.0), d
        self.h = np.diff(s0)
        self.floor = 1e-9 * max(self.x.max(), 1e-300)
        nodes, weights = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
        self.nodes, self.weights = nodes, weights

    def quadratic(self, sq):
        s0, x, d, h = self.s0, self.x, self.d, self.h
        k = np.clip(np.searchsorted(s0, sq, side="right") - 1, 1, max(len(s0) - 3, 1))
        u = sq - s0[k]
        c = (d[k + 1] - d[k]) / (2 * h[k])
        return np.maximum(x[k] + u * (d[k] + c * u), self.floor), d[k] + 2 * c * u

    def elapsed(self, a, b):
        """Time from s = a to s = b (Gauss-Legendre)."""
        mid, half = (a + b) / 2, (b - a) / 2
        xq = self.quadratic(mid[:, None] + half[:, None] * self.nodes)[0]
        return half * np.sum(self.weights / np.sqrt(xq), axis=1)


def stretched_clock(total: float, rate: float):
    """A profile of ``total`` seconds sampled at ``rate``, stretched by c (>= 1, the least)
    to end on a sample: c, the sample times t (count,) and s, s_dot, s_ddot (count,) to
    fill, in :mod:`pmcam.files.arrays` arrays."""
    steps = max(1, int(math.ceil(total * rate - 1e-9)))
    count = steps + 1
    t, s, sd, sdd = (store.empty(count) for _ in range(4))
    for a, b in store.chunks(0, count):
        t[a:b] = np.arange(a, b) / rate
    return steps / rate / total, t, s, sd, sdd


def profile_samples(s0, x, d, rate, longest=math.inf):
    """Sample the profile x = s_dot^2 on s0 (slopes d = dx/ds) at ``rate`` (module
    docstring). Returns t, s, s_dot, s_ddot at the samples; raises Degenerate for a
    profile longer than ``longest`` seconds before sampling it."""
    prof = _Profile(s0, x, d)
    h = prof.h
    x1, x2 = max(prof.x[1], prof.floor), max(prof.x[-2], prof.floor)
    t_a, t_b = 3 * h[0] / math.sqrt(x1), 3 * h[-1] / math.sqrt(x2)
    j_a, j_b = 2 * math.sqrt(x1) / t_a ** 2, 2 * math.sqrt(x2) / t_b ** 2
    frac = np.arange(FINE_PER_INTERVAL) / FINE_PER_INTERVAL
    s_f = np.append((s0[1:-2, None] + h[1:-1, None] * frac).ravel(), s0[-2])
    t_f = t_a + np.concatenate([[0.0], np.cumsum(prof.elapsed(s_f[:-1], s_f[1:]))])
    total = t_f[-1] + t_b
    if total > longest:
        raise Degenerate(total)
    c, t, s, sd, sdd = stretched_clock(total, rate)
    count = len(t)
    for a, b in store.chunks(0, count):
        tu = np.minimum(t[a:b] / c, total)                 # unstretched times
        sa, sda, sdda = np.empty(b - a), np.empty(b - a), np.empty(b - a)
        first, last = tu <= t_a, tu >= t_f[-1]
        mid = ~first & ~last
        tau = tu[first]
        sa[first], sda[first], sdda[first] = s0[0] + j_a * tau ** 3 / 6, j_a * tau ** 2 / 2, j_a * tau
        tau = total - tu[last]
        sa[last], sda[last], sdda[last] = s0[-1] - j_b * tau ** 3 / 6, j_b * tau ** 2 / 2, -j_b * tau
        if mid.any() and len(s_f) > 1:
            sa[mid], sda[mid], sdda[mid] = _invert(prof, s_f, t_f, tu[mid])
        if b == count:
            sa[-1] = s0[-1]
        s[a:b], sd[a:b], sdd[a:b] = sa, sda / c, sdda / c ** 2
    return t, s, sd, sdd


def _invert(prof: _Profile, s_f, t_f, tm):
    """s, s_dot, s_ddot at times tm inside the quadratic part: t(s) inverted by Newton's
    method within each fine interval (s_dot = sqrt(x(s)))."""
    j = np.clip(np.searchsorted(t_f, tm, side="right") - 1, 0, len(s_f) - 2)
    sm = s_f[j] + (tm - t_f[j]) * np.sqrt(prof.quadratic(s_f[j])[0])
    for _ in range(NEWTON_STEPS):
        sm = np.clip(sm, s_f[j], s_f[j + 1])
        sm = sm + (tm - t_f[j] - prof.elapsed(s_f[j], sm)) * np.sqrt(prof.quadratic(sm)[0])
    sm = np.clip(sm, s_f[j], s_f[j + 1])
    xq, dq = prof.quadratic(sm)
    return sm, np.sqrt(xq), dq / 2


def sample_pieces(pieces, rate, slow=1.0, longest=math.inf):
    """Samples t, s, s_dot, s_ddot of the pieces (s, x, d), one after the other (the rest
    between two appears once), slowed uniformly by ``slow`` >= 1. A piece longer than
    ``longest`` seconds raises Degenerate before it is sampled."""
    out = [store.Builder() for _ in range(4)]
    offset = 0.0
    for i, (s_p, x, d) in enumerate(pieces):
        t, s, sd, sdd = profile_samples(s_p, x / slow ** 2, d / slow ** 2, rate, longest)
        first = 1 if i else 0
        for a, b in store.chunks(first, len(t)):
            for o, v in zip(out, (t[a:b] + offset, s[a:b], sd[a:b], sdd[a:b])):
                o.append(v)
        offset += t[-1]
    return tuple(o.finish() for o in out)


def actuator_samples(machine, path, s, sd, sdd, rate):
    """Actuator positions, velocities, accelerations (N, 7) at path samples s with
    s_dot, s_ddot (N,), and each sample's worst ratio to the velocity, acceleration and
    jerk limits (N, 3); the jerk is the finite difference of the accelerations, as a
    controller would see it. ``path(s, order)`` is the 8-DOF toppra path."""
    act = machine.actuators
    n = len(s)
    position, velocity, acceleration = (store.empty((n, 7)) for _ in range(3))
    ratios = store.full((n, 3), 0.0)
    for a, b in store.chunks(0, n):
        d1, d2 = path(s[a:b], 1)[:, :7], path(s[a:b], 2)[:, :7]
        position[a:b] = path(s[a:b], 0)[:, :7]
        v = d1 * sd[a:b, None]
        acc = d1 * sdd[a:b, None] + d2 * sd[a:b, None] ** 2
        for end in {0, n - 1} & {a, b - 1}:          # at rest at both ends
            v[end - a] = acc[end - a] = 0.0
        ratios[a:b, 0] = np.max(np.abs(v) / act.velocity_max, axis=1)
        ratios[a:b, 1] = np.max(np.abs(acc) / act.acceleration_max, axis=1)
        if b - a > 1:
            ratios[a + 1:b, 2] = (np.abs(np.diff(acc, axis=0)) * rate / act.jerk_max).max(axis=1)
        if a > 0:                                    # the jerk into the chunk
            ratios[a, 2] = (np.abs(acc[0] - acceleration[a - 1]) * rate / act.jerk_max).max()
        velocity[a:b], acceleration[a:b] = v, acc
    return position, velocity, acceleration, ratios
