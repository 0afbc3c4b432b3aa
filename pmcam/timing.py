"""Time parameterisation: the seven actuators follow the resolved path within their
velocity, acceleration and jerk limits and the commanded feed.

Units: seconds; actuator positions in the machine length unit, velocities per second,
accelerations per second squared, jerks per second cubed; feeds in length units per
minute (the CAM convention) and converted to per second inside.

Cutting segments (toppra). The path is the actuator spline ``q(s)`` (7 DOF) over the
resolver's path parameter s, with an eighth, virtual DOF: the TCP arc length sigma(s),
whose velocity limit is the feed, so ``|dp/dt| = sigma' s_dot <= feed``. s includes the
turn of the tool (see :mod:`pmcam.redundancy`), so pure reorientations do not collapse.
TOPP-RA gives the velocity- and acceleration-limited optimum ``s_dot`` on the grid of
samples:

    |q_i'(s) s_dot| <= v_i,   |q_i'(s) s_ddot + q_i''(s) s_dot^2| <= a_i,   sigma'(s) s_dot <= f(s)

Jerk. Actuator i's jerk along the path is s_dot (q_i''' x + 1.5 q_i'' x' + 0.5 q_i' x'')
with x = s_dot^2 a function of s. A linear program over x and x' at the gridpoints (x a
C1 piecewise quadratic, so the acceleration is continuous) keeps it within the limits,
below the TOPP-RA optimum, linearised at the optimum and then at its own solution
(:func:`_jerk_lp`), in pieces between the points where the optimum stops anyway. At
the corners of the programmed path (its actuator chords turn by more than CORNER_DEG)
the machine stops, and each stretch between them has its own actuator spline: one
spline through a corner would ring, its third derivative large for several knots on
either side. The samples come from that exact profile (quadrature and Newton's method) and
are checked against every limit by finite differences; a limit that a sample exceeds is
tightened around it and the program solved again. The last resort slows the whole
segment uniformly (velocity by k, acceleration by k^2, jerk by k^3).

Positioning moves (ruckig): jerk-limited, time-synchronised moves of all seven actuators
between rest positions, checked along the way by forward kinematics against every
workspace constraint; a move that leaves the workspace is replaced by a straight path
in pose space, its centre-limb angle resolved like a toolpath, time-parameterised as a
cutting move without a feed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import store
from .constraints import evaluate_constraints
from .errors import RefusedError
from .frames import interpolate_pose, poses_to_transforms, transforms_to_poses
from .kinematics import forward_kinematics, inverse_kinematics
from .machine import ACTUATOR_NAMES, Machine
from .redundancy import Resolution, Resolver, ResolutionSettings, bracket, resolve
from .toolpath import Toolpath


@dataclass(frozen=True)
class TimingSettings:
    feed: float | None = None          # length units per minute; None: the file's, else the machine's
    tolerance: float = 0.001           # largest TCP deviation from the programmed path, length unit
    rate: float = 1000.0               # output samples per second
    margin: float = 0.995              # share of each velocity, acceleration and jerk limit planned for
    check_step: float = 0.005          # seconds between checks of a positioning move
    jerk_iterations: int = 5           # re-linearisations of the jerk rows (see _jerk_lp)
    lp_window: int = 2000              # gridpoints per linear program; its last fifth, discarded,
                                       # must exceed any stopping distance (see _jerk_lp)


@dataclass
class Samples:
    """Sampled trajectory: t (N,), position, velocity, acceleration (N, 7); ``row`` (N,)
    the toolpath row being cut (fractional, NaN during positioning moves)."""
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    row: np.ndarray

    @staticmethod
    def concatenate(parts: list["Samples"]) -> "Samples":
        """The parts one after the other (the join sample once), in :mod:`pmcam.store` arrays."""
        parts = [p for p in parts if len(p.t)]
        total = sum(len(p.t) for p in parts) - max(len(parts) - 1, 0)
        out = Samples(store.empty(total), store.empty((total, 7)), store.empty((total, 7)),
                      store.empty((total, 7)), store.empty(total))
        at, offset = 0, 0.0
        for i, part in enumerate(parts):
            start = 1 if i else 0
            for a, b in store.chunks(start, len(part.t)):
                j = at + a - start
                out.t[j:j + b - a] = part.t[a:b] + offset
                for name in ("position", "velocity", "acceleration", "row"):
                    getattr(out, name)[j:j + b - a] = getattr(part, name)[a:b]
            at += len(part.t) - start
            offset += part.t[-1]
        return out


@dataclass
class MoveReport:
    kind: str                 # "cut" or "positioning"
    first_row: int | None     # 0-based rows; None for the rest configuration
    last_row: int | None
    duration: float
    optimum: float            # velocity- and acceleration-limited duration (cuts, replaced moves)
    replaced: bool = False    # a positioning move replaced by a path through feasible poses


@dataclass
class TimingResult:
    samples: Samples
    moves: list
    cycle_time: float
    cutting_time: float
    cutting_optimum: float
    feed_share: float                     # share of cutting time at the commanded feed
    reductions: list                      # rows where the feed was reduced, with the binding limit
    max_tcp_deviation: float
    densified: int = 0                    # samples inserted to keep the TCP on the path
    warnings: list = field(default_factory=list)


# --- cutting segments ---------------------------------------------------------------------

def _feed_per_second(toolpath: Toolpath, lo: int, hi: int, settings: TimingSettings, machine: Machine):
    feed = toolpath.feed[lo:hi].copy()
    default = settings.feed if settings.feed is not None else machine.feed_default
    if settings.feed is not None:
        feed[:] = settings.feed
    feed = np.where(np.isnan(feed), default, feed)
    return feed / 60.0


@dataclass
class _Timed:
    samples: Samples
    optimum: float
    duration: float
    grid_s: np.ndarray
    grid_sd: np.ndarray
    grid_rows: np.ndarray      # (grid,) toolpath row of each gridpoint (fractional where densified)
    binding: np.ndarray        # (grid,) index of the binding limit at each gridpoint
    executed_at_feed: float = 1.0                 # share of the executed time at the commanded feed
    executed_slow_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    alpha_ends: tuple = (0.0, 0.0)                # centre-limb angles at the ends (positioning paths)


CORNER_DEG = 20.0       # a turn of the actuator path's chords beyond this is a corner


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


def _pieces_at_corners(s, q):
    """(start, stop) sample ranges between corners (each corner in both), or one range."""
    cut = np.concatenate([[0], corners(q), [len(s) - 1]])
    return [(int(a), int(b) + 1) for a, b in zip(cut[:-1], cut[1:])]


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


def time_path(machine: Machine, s, q, sigma, feed, rows, settings: TimingSettings) -> _Timed:
    """Time-parameterise one path: s (k,) increasing, q (k, 7) actuators, sigma (k,) TCP
    arc length, feed (k,) per second (the move ending at sample i uses feed[i]; inf for
    none), rows (k,) toolpath rows of the samples (for reports).

    At the path's corners (:func:`corners`) the machine stops: each stretch between them
    has its own actuator spline and is timed from rest to rest (:func:`_time_stretch`)."""
    parts = [_time_stretch(machine, *_at_least(8, s[a:b], q[a:b], sigma[a:b] - sigma[a], feed[a:b], rows[a:b]),
                           settings) for a, b in _pieces_at_corners(s, q)]
    if len(parts) == 1:
        return parts[0]
    offsets = np.concatenate([[0.0], np.cumsum([p.grid_s[-1] for p in parts])])
    total = sum(p.duration for p in parts)

    def joined(name):             # the corner gridpoint appears once
        return np.concatenate([getattr(p, name)[(1 if i else 0):] for i, p in enumerate(parts)])
    return _Timed(Samples.concatenate([p.samples for p in parts]), sum(p.optimum for p in parts), total,
                  np.concatenate([p.grid_s[(1 if i else 0):] + offsets[i] for i, p in enumerate(parts)]),
                  joined("grid_sd"), joined("grid_rows"), joined("binding"),
                  sum(p.executed_at_feed * p.duration for p in parts) / max(total, 1e-300),
                  np.unique(np.concatenate([p.executed_slow_rows for p in parts])))


def _time_stretch(machine: Machine, s, q, sigma, feed, rows, settings: TimingSettings) -> _Timed:
    """Time one stretch of path without corners, from rest to rest (the arguments of
    :func:`time_path`).

    TOPP-RA gives the velocity- and acceleration-limited optimum (within the margins);
    a linear program below it adds the jerk limits (:func:`_jerk_lp`); the profile is
    sampled with a continuous s_ddot (:func:`_profile_samples`) and every limit is checked
    on the samples. Where a sample exceeds a limit, that limit is tightened at the
    gridpoints around it by the excess and the program solved again; after a few rounds
    the profile is slowed uniformly until every limit holds."""
    import toppra as ta
    from scipy.interpolate import CubicSpline

    ta.setup_logging("WARNING")
    act = machine.actuators
    s0 = s - s[0]
    path = ta.SplineInterpolator(s0, np.column_stack([q, sigma]))
    cspl = CubicSpline(s0, q)            # the same spline as toppra's, with its third derivative
    amax = act.acceleration_max * settings.margin
    feed_limit = np.where(np.isfinite(feed), feed, 1e12)
    optimum = _optimum_duration(machine, path, s0, feed_limit)
    instance, sd = _toppra(path, s0, feed_limit, act.velocity_max * settings.margin, amax)
    if sd is None:
        raise _toppra_failure(machine, instance, path, s0, rows)
    binding = _binding_limits(machine, path, s0, sd, feed_limit, settings)
    xbar = sd ** 2
    n = len(s0)
    acc = np.tile(amax, (n, 1))
    jerk = np.tile(act.jerk_max * settings.margin, (n, 1))
    # A profile far slower than the optimum is a degenerate program, not a plan (and
    # sampling it would ask for billions of samples).
    longest = DEGENERATE * max(optimum, 1.0 / settings.rate)

    def sampled(pieces, slow=1.0):
        try:
            return _sample_pieces(pieces, settings.rate, slow, longest)
        except _Degenerate as exc:
            raise _degenerate_failure(rows, exc.duration, optimum) from None
    for attempt in range(6):
        pieces = _jerk_limited_pieces(cspl, s0, xbar, acc, jerk, settings.jerk_iterations, settings.lp_window)
        t, s_t, sd_t, sdd_t = sampled(pieces)
        position, velocity, acceleration, ratios = _actuator_samples(machine, path, s_t, sd_t, sdd_t, settings.rate)
        over = np.concatenate([a + np.flatnonzero(ratios[a:b].max(axis=1) > 1.0)
                               for a, b in store.chunks(0, len(ratios))])
        if over.size == 0:
            break
        # tighten the limit that a sample exceeds at the gridpoints on either side of it
        k = np.clip(np.searchsorted(s0, s_t[over]), 1, n - 1)
        for col, limit in ((0, xbar), (1, acc), (2, jerk)):
            hit = ratios[over, col] > 1.0
            f = 0.97 / ratios[over, col][hit]
            for kk in (k[hit] - 1, k[hit]):
                np.minimum.at(limit, kk, limit[kk] * (f ** 2 if col == 0 else f[:, None]))
    else:
        # the last resort: slow the whole profile (velocity by c, acceleration by c^2, jerk by c^3)
        c = 1.0
        for _ in range(20):
            c *= max(ratios[:, 0].max(), math.sqrt(ratios[:, 1].max()), ratios[:, 2].max() ** (1 / 3)) * 1.01
            t, s_t, sd_t, sdd_t = sampled(pieces, c)
            position, velocity, acceleration, ratios = _actuator_samples(machine, path, s_t, sd_t, sdd_t,
                                                                         settings.rate)
            if ratios.max() <= 1.0:
                break
    # the samples' rows, and what the executed trajectory does: TCP speed against the feed
    grid_rows = np.asarray(rows, dtype=float)
    row = store.empty(len(s_t))
    at_feed, slow = 0, []
    for a, b in store.chunks(0, len(s_t)):
        row[a:b] = np.interp(s_t[a:b], s0, grid_rows)
        speed = path(s_t[a:b], 1)[:, 7] * sd_t[a:b]
        k = np.clip(np.searchsorted(s0, s_t[a:b], side="left"), 1, len(s0) - 1)
        fed = feed_limit[k] < 1e11
        fast = fed & (speed >= 0.99 * feed_limit[k])
        at_feed += int(fast.sum())
        slow.append(np.floor(np.interp(s_t[a:b][~fast & fed], s0, grid_rows) + 1e-9).astype(int))
    samples = Samples(t, position, velocity, acceleration, row)
    return _Timed(samples, optimum, float(t[-1]), s0, sd, grid_rows, binding,
                  at_feed / len(s_t) if len(s_t) else 1.0, np.unique(np.concatenate(slow or [np.zeros(0, int)])))


def _actuator_samples(machine, path, s, sd, sdd, rate):
    """Actuator positions, velocities, accelerations (N, 7) at path samples s with
    s_dot, s_ddot (N,), and each sample's worst ratio to the velocity, acceleration and
    jerk limits (N, 3); the jerk is the finite difference of the accelerations, as a
    controller would see it."""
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


def _toppra(path, s0, feed_limit, vmax, amax):
    """TOPP-RA on the 8-DOF path (7 actuators, then the TCP arc length with the feed as its
    velocity limit) over the gridpoints s0. Returns the instance and s_dot (None where
    toppra found no parameterisation)."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    big = 1e12

    def velocity_limits(x):
        i = min(max(int(np.searchsorted(s0, x, side="left")), 1), len(s0) - 1)
        lim = np.full((8, 2), [-big, big])
        lim[:7, 0], lim[:7, 1] = -vmax, vmax
        lim[7, 1] = feed_limit[i]
        return lim
    alim = np.vstack([np.column_stack([-amax, amax]), [[-big, big]]])
    instance = algo.TOPPRA([constraint.JointVelocityConstraintVarying(velocity_limits),
                            constraint.JointAccelerationConstraint(alim)], path, gridpoints=s0,
                           parametrizer="ParametrizeConstAccel")
    _, sd, _, _ = instance.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):
        return instance, None
    return instance, np.maximum(sd, 0.0)


def _optimum_duration(machine, path, s0, feed_limit) -> float:
    """Duration of the velocity- and acceleration-limited optimum at the full limits (the
    reference the jerk-limited trajectory is measured against)."""
    _, sd = _toppra(path, s0, feed_limit, machine.actuators.velocity_max, machine.actuators.acceleration_max)
    if sd is None:
        return float("nan")
    return float(np.sum(2.0 * np.diff(s0) / np.maximum(sd[:-1] + sd[1:], 1e-300)))


def _toppra_failure(machine, instance, path, s0, rows) -> RefusedError:
    """Turn toppra's quiet failure into an error naming the region and the tightest limit."""
    try:
        sets = instance.compute_controllable_sets(0.0, 0.0)
        empty = np.flatnonzero(~np.isfinite(sets).all(axis=1) | (sets[:, 1] < sets[:, 0]))
    except Exception:  # noqa: BLE001 - toppra raises assorted errors here; the report stands
        empty = np.zeros(0, dtype=int)
    at = int(empty[-1]) if empty.size else 0
    d1 = np.abs(path(np.array([s0[at]]), 1)[0, :7])
    ratios = np.concatenate([d1 / machine.actuators.velocity_max,
                             np.abs(path(np.array([s0[at]]), 2)[0, :7]) / machine.actuators.acceleration_max])
    k = int(np.argmax(ratios))
    limit = f"{ACTUATOR_NAMES[k % 7]} {'velocity' if k < 7 else 'acceleration'}"
    row = rows[min(at, len(rows) - 1)]
    where = f"around row {int(row) + 1}" if np.isfinite(row) else "on a positioning move"
    return RefusedError(f"toppra found no time parameterisation {where} "
                        f"(path parameter {s0[at]:.6g}): the controllable set is empty there; "
                        f"the tightest limit is {limit}")


def _binding_limits(machine, path, s0, sd, feed_limit, settings) -> np.ndarray:
    """At each gridpoint, which limit binds: 0..6 actuator velocity, 7..13 acceleration,
    14 the feed (the TCP runs at the commanded feed)."""
    d1 = path(s0, 1)
    d2 = path(s0, 2)
    sdd = np.zeros_like(sd)
    ds = np.diff(s0)
    sdd[:-1] = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * np.maximum(ds, 1e-300))
    sdd[-1] = sdd[-2] if len(sdd) > 1 else 0.0
    vel = np.abs(d1[:, :7] * sd[:, None]) / (machine.actuators.velocity_max * settings.margin)
    acc = np.abs(d1[:, :7] * sdd[:, None] + d2[:, :7] * sd[:, None] ** 2) / (
        machine.actuators.acceleration_max * settings.margin)
    feed = np.where(feed_limit < 1e11, d1[:, 7] * sd / feed_limit, 0.0)
    ratios = np.column_stack([vel, acc, feed])
    return np.argmax(ratios, axis=1)


def _jerk_lp(cspl, s0, xbar, acc, jerk, window=2000, overlap=400):
    """The jerk-limited profile x = s_dot^2 on the grid s0 (k,) below the TOPP-RA optimum
    ``xbar`` (k,), by linear programming in overlapping windows. Returns x and its slope
    dx/ds at the gridpoints, (k,) each.

    x(s) is a C1 piecewise quadratic on the grid (the knots of the cubic actuator spline
    ``cspl``): on interval k it runs from (x_k, d_k) to (x_k+1, d_k+1), so that
    d_k + d_k+1 = 2 (x_k+1 - x_k) / h_k and x'' = (d_k+1 - d_k) / h_k there; s_ddot =
    x'/2 is continuous. The first and last intervals are the constant-jerk start from
    rest and stop (d = +-4 x / (3 h), x^1.5 <= 4.5 h^2 j). acc, jerk (k, 7): limits at the
    gridpoints (velocity and feed enter through xbar). With q', q'' at a gridpoint and
    q''' of the interval (constant on each interval of a cubic), the rows are

        |q' d/2 + q'' x| <= acc   at every gridpoint,
        sqrt(x) |q''' x + 1.5 q'' d + 0.5 q' x''| <= jerk   at both ends of every interval.

    The jerk row is linearised at sqrt(xbar), which bounds sqrt(x) from above (x <= xbar
    is a bound; TOPP-RA's optimum is the largest profile that keeps the velocity and
    acceleration limits), so that the linear row is conservative; the caller solves again
    with xbar a narrower box around the solution. The objective is the duration's
    gradient at xbar. A window of the grid is solved with a
    stop at its end (x = x' = 0) and only its first ``window - overlap`` points are kept,
    so the next window always has a feasible continuation (time and memory grow
    linearly); with an overlap longer than any stopping distance the stop does not reach
    back into the kept part, and the profile is that of one window."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    n = len(s0)
    d1, d2 = cspl(s0, 1), cspl(s0, 2)
    h = np.diff(s0)
    d3 = cspl(s0[:-1] + h / 2, 3)                      # (k-1, 7) per interval
    ref = np.maximum(xbar, 0.0)
    weight = (np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]])) / np.maximum(
        ref, 1e-4 * max(ref.max(), 1e-300)) ** 1.5
    weight /= max(weight.max(), 1e-300)              # (a well-scaled program for HiGHS)
    x, d = np.zeros(n), np.zeros(n)
    ub = xbar.copy()
    for k, end in ((1, 0), (n - 2, n - 1)):
        j_s = np.min(jerk[end] / np.maximum(np.abs(d1[end]), 1e-12))
        ub[k] = min(ub[k], (4.5 * (s0[k] - s0[end]) ** 2 * j_s) ** (2 / 3))
    ub[0] = ub[-1] = 0.0
    start = 0
    while True:
        stop = min(n - 1, start + window)
        idx = np.arange(start, stop + 1)
        m = len(idx)                      # variables: x at idx, then d at idx
        xb = np.column_stack([np.zeros(m), ub[idx]])
        db = np.full((m, 2), [-np.inf, np.inf])
        if start == 0:
            db[0] = 0.0
        else:                             # continue from what the previous window kept
            xb[:2, 0] = xb[:2, 1] = x[start:start + 2]
            db[:2, 0] = db[:2, 1] = d[start:start + 2]
        if stop < n - 1:                  # a stop at the window's end, from which staying
            xb[-1] = 0.0                  # at rest is a feasible continuation
        db[-1] = 0.0
        rows, cols, vals, rhs = [], [], [], []
        count = 0

        def add(block_cols, block_vals, bound):
            nonlocal count
            r = count + np.arange(bound.size).reshape(bound.shape)
            for c, v in zip(block_cols, block_vals):
                rows.append(r.ravel())
                cols.append(np.broadcast_to(c, bound.shape).ravel())
                vals.append(np.broadcast_to(v, bound.shape).ravel())
            rhs.append(bound.ravel())
            count += bound.size
        # (rows on the first two gridpoints of a continuing window hold already, and their
        # fixed values may miss them by the solver's tolerance: they are left out)
        first = 0 if start == 0 else 2
        loc = np.arange(first, m)[:, None]
        for sign in (1.0, -1.0):          # acceleration at every gridpoint
            add((loc, m + loc), (sign * d2[idx[first:]], sign * d1[idx[first:]] / 2), acc[idx[first:]])
        ki = np.arange(m - 1)[:, None]
        gi = idx[:-1]
        hk = h[gi][:, None]
        for end in (0, 1):                # jerk at both ends of every inner interval
            on = (ref[gi + end] > 0) & (gi > 0) & (gi < n - 2) & (ki[:, 0] >= first // 2)
            g, kk = gi[on], ki[on]
            bound = jerk[g + end] / np.sqrt(ref[g + end])[:, None]
            for sign in (1.0, -1.0):
                add((kk + end, m + kk + end, m + kk, m + kk + 1),
                    (sign * d3[g], sign * 1.5 * d2[g + end], -sign * 0.5 * d1[g + end] / hk[on],
                     sign * 0.5 * d1[g + end] / hk[on]), bound)
        # x >= 0 between gridpoints too: the middle Bezier point of each inner interval's
        # quadratic, x_k + d_k h_k / 2, is not negative. (At very slow feeds, where the jerk
        # rows carry a tiny sqrt(x), the slopes otherwise swung x below zero between
        # gridpoints, and the machine all but stopped there.)
        # (These rows are added after the round-off cleaning, which their h / 2 would not
        # survive next to the jerk rows' coefficients.)
        vals = np.concatenate(vals)
        vals[np.abs(vals) < 1e-9 * np.abs(vals).max()] = 0.0   # spline round-off, not geometry
        vals = [vals]
        bezier = np.flatnonzero((idx[:-1] > 0) & (idx[:-1] < n - 2))
        bezier = bezier[(start == 0) | (bezier >= 2)][:, None]
        add((bezier, m + bezier), (-2 / h[idx[bezier]], -1.0), np.zeros(bezier.shape))
        # and not above the larger bound of its ends, which also keeps the slopes from
        # alternating freely where x sits at its bound (nothing else fixes them there)
        top = np.maximum(xb[bezier, 1], xb[bezier + 1, 1])
        add((bezier, m + bezier), (2 / h[idx[bezier]], 1.0), 2 / h[idx[bezier]] * top)
        vals = np.concatenate(vals)
        a_ub = coo_matrix((vals, (np.concatenate(rows), np.concatenate(cols))), shape=(count, 2 * m)).tocsr()
        # equalities: C1 quadratics on the inner intervals, the constant-jerk end intervals
        inner = np.flatnonzero((idx[:-1] > 0) & (idx[:-1] < n - 2))
        inner = inner[(start == 0) | (inner >= 1)]    # the fixed first interval of a window holds
        e = np.arange(len(inner))
        hi = h[idx[inner]]
        eq_r = [e, e, e, e]
        eq_c = [inner, inner + 1, m + inner, m + inner + 1]
        eq_v = [2 / hi, -2 / hi, np.ones(len(inner)), np.ones(len(inner))]
        n_eq = len(inner)
        for g, sgn, hh in ((1, 1.0, h[0]), (n - 2, -1.0, h[-1])):
            if start + (0 if start == 0 else 2) <= g <= stop:
                i = g - start
                eq_r.append(np.array([n_eq, n_eq])), eq_c.append(np.array([m + i, i]))
                eq_v.append(np.array([1.0, -sgn * 4 / (3 * hh)]))
                n_eq += 1
        a_eq = coo_matrix((np.concatenate(eq_v), (np.concatenate(eq_r), np.concatenate(eq_c))),
                          shape=(n_eq, 2 * m)).tocsr()
        result = linprog(np.concatenate([-weight[idx], np.zeros(m)]), A_ub=a_ub, b_ub=np.concatenate(rhs),
                         A_eq=a_eq, b_eq=np.zeros(n_eq), bounds=np.vstack([xb, db]), method="highs")
        if result.status != 0:            # numerically lost (x = 0 is always feasible)
            raise _LinearProgramFailure(result.message)
        keep_to = stop if stop == n - 1 else stop - overlap
        x[start:keep_to + 1] = np.maximum(result.x[:keep_to - start + 1], 0.0)
        d[start:keep_to + 1] = result.x[m:m + keep_to - start + 1]
        if stop == n - 1:
            return x, d
        start = keep_to - 1


_GRADING = 1.3 ** -np.arange(1, 15)        # fractions of the end intervals added to the grid


class _LinearProgramFailure(Exception):
    pass


def _jerk_limited_pieces(cspl, s0, xbar, acc, jerk, iterations, window=2000):
    """The jerk-limited profile of :func:`_jerk_lp`, in pieces between the points where
    the optimum itself (almost) stops (a corner of the path: s_dot there is below 3 % of
    its largest value), each piece from
    rest to rest; the linearisation is repeated ``iterations`` times within a box around
    the last solution that narrows from 20 % to 1 % in speed. Returns a list of (s, x, d) for :func:`_sample_pieces`."""
    n = len(s0)
    stops = np.flatnonzero(xbar[1:-1] <= 1e-3 * max(xbar.max(), 1e-300)) + 1
    cuts = np.unique(np.concatenate([[0], stops, [n - 1]]))
    pieces = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        s_p, xb, ac, je = s0[a:b + 1], xbar[a:b + 1].copy(), acc[a:b + 1], jerk[a:b + 1]
        # Near rest x grows like s^(4/3), which a quadratic follows badly; gridpoints
        # graded geometrically towards both ends (and at least four intervals) let the
        # constant-jerk start and stop cover only a sliver.
        grade = (s_p[1] - s_p[0]) * _GRADING, (s_p[-1] - s_p[-2]) * _GRADING
        extra = np.concatenate([np.linspace(s_p[0], s_p[-1], 5), s_p[0] + grade[0], s_p[-1] - grade[1]])
        near = np.abs(extra[:, None] - s_p[None, :]).min(axis=1) <= 1e-6 * (s_p[1] - s_p[0] + s_p[-1] - s_p[-2])
        fine = np.unique(np.concatenate([s_p, extra[~near]]))
        k = np.clip(np.searchsorted(s_p, fine), 1, len(s_p) - 1)
        xb = np.interp(fine, s_p, xb)
        ac, je = np.minimum(ac[k - 1], ac[k]), np.minimum(je[k - 1], je[k])
        exact = np.isin(fine, s_p)
        ac[exact], je[exact] = acc[a:b + 1], jerk[a:b + 1]
        s_p = fine
        xb[0] = xb[-1] = 0.0
        try:
            x, d = _jerk_lp(cspl, s_p, xb, ac, je, window=window, overlap=window // 5)
        except _LinearProgramFailure as e:
            raise RefusedError(f"the jerk-limited time parameterisation found no profile on the path "
                               f"parameter interval [{s_p[0]:.6g}, {s_p[-1]:.6g}] (linear program: {e})") from None
        for f in np.geomspace(2.0, 1.02, iterations) if iterations else ():
            # the box x <= cap around the last solution, and the jerk rows linearised at the
            # box's top, so that each solution keeps the true (nonlinear) jerk rows
            cap = np.minimum(xb, f * np.maximum(x, 1e-4 * x.max()) + 0.01 * xb)
            try:
                x, d = _jerk_lp(cspl, s_p, cap, ac, je, window=window, overlap=window // 5)
            except _LinearProgramFailure:
                break                     # keep the last solution, which holds the limits
        pieces.append((s_p, x, d))
    return pieces


#: A jerk-limited profile more than this many times slower than the velocity- and
#: acceleration-limited optimum is refused as a degenerate program.
DEGENERATE = 100.0


class _Degenerate(Exception):
    def __init__(self, duration):
        self.duration = duration


def _degenerate_failure(rows, duration, optimum) -> RefusedError:
    first, last = rows[0], rows[-1]
    where = (f"of rows {int(first) + 1}-{int(last) + 1}" if np.isfinite(first) and np.isfinite(last)
             else "of a positioning move")
    return RefusedError(f"the jerk-limited profile {where} would take {duration:.4g} s, more than "
                        f"{DEGENERATE:g} times the velocity- and acceleration-limited {optimum:.4g} s: "
                        "the jerk program degenerated; nothing was planned")


def _sample_pieces(pieces, rate, slow=1.0, longest=math.inf):
    """Samples t, s, s_dot, s_ddot of the pieces, one after the other (the rest between
    two appears once), slowed uniformly by ``slow`` >= 1. A piece longer than
    ``longest`` seconds raises _Degenerate before it is sampled."""
    out = [store.Builder() for _ in range(4)]
    offset = 0.0
    for i, (s_p, x, d) in enumerate(pieces):
        t, s, sd, sdd = _profile_samples(s_p, x / slow ** 2, d / slow ** 2, rate, longest)
        first = 1 if i else 0
        for a, b in store.chunks(first, len(t)):
            for o, v in zip(out, (t[a:b] + offset, s[a:b], sd[a:b], sdd[a:b])):
                o.append(v)
        offset += t[-1]
    return tuple(o.finish() for o in out)


def _profile_samples(s0, x, d, rate, longest=math.inf):
    """Sample the profile x = s_dot^2 on s0 (slopes d = dx/ds) at ``rate``: x(s) is the
    C1 piecewise quadratic of :func:`_jerk_lp` between the second and the last-but-one
    gridpoints, and the first and last intervals are the constant-jerk start and stop
    s = j t^3 / 6, which meet it with the same s_dot and s_ddot. t(s) is integrated by
    Gauss-Legendre quadrature on a fine grid and inverted by Newton's method at the
    sample times, so that the samples' finite differences are the profile's. The duration is stretched to a whole number of samples (a slowdown of at
    most one sample period). Returns t, s, s_dot, s_ddot at the samples."""
    n = len(s0)
    x = np.maximum(x, 0.0)
    h = np.diff(s0)
    floor = 1e-9 * max(x.max(), 1e-300)

    def quadratic(sq):
        k = np.clip(np.searchsorted(s0, sq, side="right") - 1, 1, max(n - 3, 1))
        u = sq - s0[k]
        c = (d[k + 1] - d[k]) / (2 * h[k])
        return np.maximum(x[k] + u * (d[k] + c * u), floor), d[k] + 2 * c * u

    x1, x2 = max(x[1], floor), max(x[-2], floor)
    t_a, t_b = 3 * h[0] / math.sqrt(x1), 3 * h[-1] / math.sqrt(x2)
    j_a, j_b = 2 * math.sqrt(x1) / t_a ** 2, 2 * math.sqrt(x2) / t_b ** 2
    nodes, weights = np.polynomial.legendre.leggauss(6)

    def elapsed(a, b):                 # time from s = a to s = b (Gauss-Legendre)
        mid, half = (a + b) / 2, (b - a) / 2
        xq = quadratic(mid[:, None] + half[:, None] * nodes)[0]
        return half * np.sum(weights / np.sqrt(xq), axis=1)
    sub = 8
    frac = np.arange(sub) / sub
    s_f = np.append((s0[1:-2, None] + h[1:-1, None] * frac).ravel(), s0[-2])
    t_f = t_a + np.concatenate([[0.0], np.cumsum(elapsed(s_f[:-1], s_f[1:]))])
    total = t_f[-1] + t_b
    if total > longest:
        raise _Degenerate(total)
    steps = max(1, int(math.ceil(total * rate - 1e-9)))
    c = steps / rate / total                               # the stretch
    count = steps + 1
    t, s, sd, sdd = (store.empty(count) for _ in range(4))
    for a, b in store.chunks(0, count):
        t[a:b] = np.arange(a, b) / rate
        tu = np.minimum(t[a:b] / c, total)                 # unstretched times
        sa, sda, sdda = np.empty(b - a), np.empty(b - a), np.empty(b - a)
        first, last = tu <= t_a, tu >= t_f[-1]
        mid = ~first & ~last
        tau = tu[first]
        sa[first], sda[first], sdda[first] = s0[0] + j_a * tau ** 3 / 6, j_a * tau ** 2 / 2, j_a * tau
        tau = total - tu[last]
        sa[last], sda[last], sdda[last] = s0[-1] - j_b * tau ** 3 / 6, j_b * tau ** 2 / 2, -j_b * tau
        if mid.any() and len(s_f) > 1:
            # invert t(s) by Newton's method within each fine interval: s_dot = sqrt(x(s))
            tm = tu[mid]
            j = np.clip(np.searchsorted(t_f, tm, side="right") - 1, 0, len(s_f) - 2)
            sm = s_f[j] + (tm - t_f[j]) * np.sqrt(quadratic(s_f[j])[0])
            for _ in range(6):
                sm = np.clip(sm, s_f[j], s_f[j + 1])
                sm = sm + (tm - t_f[j] - elapsed(s_f[j], sm)) * np.sqrt(quadratic(sm)[0])
            sa[mid] = np.clip(sm, s_f[j], s_f[j + 1])
            xq, dq = quadratic(sa[mid])
            sda[mid], sdda[mid] = np.sqrt(xq), dq / 2
        if b == count:
            sa[-1] = s0[-1]
        s[a:b], sd[a:b], sdd[a:b] = sa, sda / c, sdda / c ** 2
    return t, s, sd, sdd


# --- positioning moves ----------------------------------------------------------------------

def ruckig_move(machine: Machine, start, target, rate: float):
    """Jerk-limited, time-synchronised move of seven actuators from rest to rest.
    Returns the ruckig trajectory and Samples at ``rate``."""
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
    inp.max_velocity = list(map(float, act.velocity_max))
    inp.max_acceleration = list(map(float, act.acceleration_max))
    inp.max_jerk = list(map(float, act.jerk_max))
    trajectory = Trajectory(7)
    result = otg.calculate(inp, trajectory)
    if result not in (Result.Working, Result.Finished):
        raise RefusedError(f"ruckig could not plan a positioning move ({result})")
    # a whole number of output samples, so that every part of a plan keeps the same rate
    steps = max(1, int(math.ceil(trajectory.duration * rate - 1e-9)))
    if abs(steps / rate - trajectory.duration) > 1e-12:
        inp.minimum_duration = steps / rate
        result = otg.calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RefusedError(f"ruckig could not plan a positioning move ({result})")
    t = np.arange(steps + 1) / rate
    p, v, a = (np.empty((len(t), 7)) for _ in range(3))
    for i, ti in enumerate(t):
        p[i], v[i], a[i] = trajectory.at_time(float(ti))
    return Samples(t, p, v, a, np.full(len(t), np.nan))


def check_move(machine: Machine, samples: Samples, start_pose, end_pose, step: int):
    """Forward kinematics at every ``step``-th sample of a positioning move (warm-started
    along it) and every workspace constraint there. Returns (ok, first failing sample,
    the constraint that fails there)."""
    g = machine.geometry
    idx = np.unique(np.append(np.arange(0, len(samples.t), step), len(samples.t) - 1))
    guess = np.asarray(start_pose, dtype=float)
    for i in idx:
        frac = i / max(len(samples.t) - 1, 1)
        fk = forward_kinematics(g, samples.position[i:i + 1], guess)
        if not fk.converged[0]:
            # restart from the straight-line pose guess once before giving up
            guess2 = interpolate_pose(start_pose, end_pose, frac)
            fk = forward_kinematics(g, samples.position[i:i + 1], guess2)
            if not fk.converged[0]:
                return False, int(i), "forward kinematics: " + fk.reason[0]
        guess = fk.poses[0]
        result = evaluate_constraints(machine, fk.poses, fk.alphas[:, None])
        if result.worst[0, 0] < -1e-9:   # (forward kinematics' round-off on a state at a limit)
            v = result.violations(0, 0)
            return False, int(i), v[0]["constraint"] if v else "?"
    return True, None, None


def pose_path_move(machine: Machine, start_pose, start_alpha, end_pose, end_alpha, settings: TimingSettings,
                   resolution_settings: ResolutionSettings, long_way: bool = False, pinned: bool = True):
    """A positioning move along a straight path in tilt-and-torsion coordinates: position,
    tilt, tilt azimuth and torsion each linearly (angles the short way round), so the
    platform sweeps around its cone instead of passing through the level pose as the
    rotation's geodesic may; its centre-limb angle is resolved like a toolpath, pinned
    to the configurations at both ends."""
    from .frames import wrap_angle
    a, b = np.asarray(start_pose, dtype=float), np.asarray(end_pose, dtype=float)
    ta, tb = a[3] + a[5], b[3] + b[5]                     # torsion
    d_phi, d_tau = wrap_angle(b[3] - a[3]), wrap_angle(tb - ta)
    if long_way:                                          # sweep the tilt azimuth the other way round
        d_phi -= math.copysign(2 * math.pi, d_phi)
    distance = (np.linalg.norm(b[:3] - a[:3])
                + machine.geometry.r * (abs(d_phi) * math.sin(max(a[4], b[4])) + abs(b[4] - a[4]) + abs(d_tau)))
    n = max(3, int(math.ceil(distance / (machine.geometry.r / 100))) + 1)
    u = np.linspace(0.0, 1.0, n)[:, None]
    phi = a[3] + u[:, 0] * d_phi
    tau = ta + u[:, 0] * d_tau
    poses = np.column_stack([a[:3] + u * (b[:3] - a[:3]), phi, a[4] + u[:, 0] * (b[4] - a[4]), tau - phi])
    tools = machine.platform_to_tool_poses(poses_to_transforms(poses))
    euler = transforms_to_poses(tools)[:, 3:]
    path = Toolpath("positioning move", tools[:, :3, 3], None, euler, None, np.full(n, np.nan),
                    np.zeros(n, dtype=bool), np.arange(n))
    # enough knots that alpha can travel between its pinned ends through feasible cells
    from dataclasses import replace
    fine = replace(resolution_settings, knot_spacing=min(machine.geometry.r / 20, max(distance, 1e-9) / 64))
    res = resolve(machine, path, fine, compare=False,
                  alpha_ends=(start_alpha, end_alpha) if pinned else None)
    if not res.ok:
        return None
    timed = time_path(machine, res.s, res.actuators, np.zeros(n), np.full(n, np.inf), np.full(n, np.nan), settings)
    timed.samples.row[:] = np.nan
    timed.alpha_ends = (float(res.alpha[0]), float(res.alpha[-1]))
    return timed


def alpha_move(machine: Machine, pose, alpha_from: float, alpha_to: float, settings: TimingSettings):
    """Turn the centre limb alone at a fixed platform pose: L1..L5 stay, the sliders L6, L7
    follow the circle of radius rho from alpha_from to alpha_to, the way round along which
    every angle is feasible. None if neither way is."""
    from .frames import wrap_angle
    short = float(wrap_angle(alpha_to - alpha_from))
    for sweep in (short, short - math.copysign(2 * math.pi, short) if short else 0.0):
        n = max(3, int(math.ceil(abs(sweep) / math.radians(1.0))) + 1)
        alphas = alpha_from + np.linspace(0.0, sweep, n)
        poses = np.repeat(np.asarray(pose, dtype=float)[None, :], n, axis=0)
        if not evaluate_constraints(machine, poses, alphas[:, None]).feasible.all():
            continue
        if abs(sweep) < 1e-12:
            return None
        q = inverse_kinematics(machine.geometry, poses, alphas[:, None]).actuators[:, 0]
        rho = float(np.hypot(q[0, 5] - q[-1, 5], q[0, 6] - q[-1, 6])) or 1.0
        s = np.abs(alphas - alpha_from) * max(rho, machine.geometry.r)
        timed = time_path(machine, s, q, np.zeros(n), np.full(n, np.inf), np.full(n, np.nan), settings)
        timed.samples.row[:] = np.nan
        return timed
    return None


# --- the whole plan ---------------------------------------------------------------------------

def time_plan(machine: Machine, toolpath: Toolpath, resolution: Resolution,
              settings: TimingSettings | None = None, progress=None) -> TimingResult:
    """Every cutting segment and every positioning move, rest to rest.
    ``progress(fraction)`` hears the share of rows timed, after each segment."""
    settings = settings or TimingSettings()
    if not resolution.ok:
        raise RefusedError("the path was not resolved feasibly; nothing to time")
    g = machine.geometry
    rest_q = inverse_kinematics(g, machine.rest_pose[None, :], [machine.rest_alpha]).actuators[0, 0]
    parts: list[Samples] = []
    moves: list[MoveReport] = []
    warnings: list[str] = []
    resolver = resolution.resolver or Resolver(machine, toolpath, resolution.settings)
    cut_time = cut_opt = 0.0
    at_feed_time = 0.0
    reductions = []
    max_dev = 0.0
    densified = 0
    current_q, current_pose, current_alpha, current_row = rest_q, machine.rest_pose, machine.rest_alpha, None

    def position(start_q, start_pose, start_alpha, from_row, end_q, end_pose, end_alpha, to_row):
        """A positioning move between two configurations (rows 0-based; None: rest)."""
        source = "the rest configuration" if from_row is None else f"row {from_row + 1}"
        target = "rest" if to_row is None else f"row {to_row + 1}"
        label = f"the positioning move from {source} to {target}"
        move, replaced, optimum = _positioning(machine, start_q, start_pose, start_alpha, end_q, end_pose,
                                               end_alpha, settings, resolution.settings, label)
        parts.append(move)
        moves.append(MoveReport("positioning", from_row, to_row, float(move.t[-1]), optimum, replaced))
        if replaced:
            warnings.append(f"{label} would leave the workspace in joint space; it follows a path "
                            "through feasible poses instead")
    for seg in resolution.segments:
        lo, hi = seg.lo, seg.hi
        # positioning move to the segment's first row
        target_q = resolution.actuators[lo]
        position(current_q, current_pose, current_alpha, current_row,
                 target_q, resolution.poses[lo], resolution.alpha[lo], lo)
        if hi - lo >= 2:
            timed, dev, added = _time_cut(machine, toolpath, resolver, resolution, lo, hi, settings)
            store.release()
            max_dev = max(max_dev, dev)
            densified += added
            parts.append(timed.samples)
            cut_time += timed.duration
            cut_opt += timed.optimum
            moves.append(MoveReport("cut", lo, hi - 1, timed.duration, timed.optimum))
            share, reds = _feed_report(timed)
            at_feed_time += share * timed.duration
            reductions.extend(reds)
        current_q, current_pose, current_alpha, current_row = (
            resolution.actuators[hi - 1], resolution.poses[hi - 1], resolution.alpha[hi - 1], hi - 1)
        if progress:
            progress(hi / len(toolpath))
    position(current_q, current_pose, current_alpha, current_row,
             rest_q, machine.rest_pose, machine.rest_alpha, None)
    samples = Samples.concatenate(parts)
    if max_dev > settings.tolerance:
        raise RefusedError(f"the TCP leaves the programmed path by {max_dev:.3g} "
                           f"(tolerance {settings.tolerance:g}) even after densifying the path")
    return TimingResult(samples, moves, float(samples.t[-1]), cut_time, cut_opt,
                        at_feed_time / cut_time if cut_time > 0 else 1.0, _merge_reductions(reductions),
                        max_dev, densified, warnings)


def _positioning(machine, start_q, start_pose, start_alpha, target_q, target_pose, target_alpha,
                 settings, resolution_settings, label="a positioning move"):
    move = ruckig_move(machine, start_q, target_q, settings.rate)
    step = max(1, int(round(settings.check_step * settings.rate)))

    def valid(samples):              # the executed move, by forward kinematics, not the plan
        return check_move(machine, samples, start_pose, target_pose, step)[0]
    if np.allclose(start_q, target_q) or valid(move):
        return move, False, float(move.t[-1])
    for long_way in (False, True):
        timed = pose_path_move(machine, start_pose, start_alpha, target_pose, target_alpha, settings,
                               resolution_settings, long_way)
        if timed is not None and valid(timed.samples):
            return timed.samples, True, timed.optimum
    route = _via_route(machine, start_pose, start_alpha, target_pose, target_alpha, settings,
                       resolution_settings, valid)
    if route is not None:
        return route
    raise RefusedError(f"{label} leaves the workspace in joint space, and no path through feasible "
                       "poses (straight in position, tilt and torsion, directly or by one via pose, "
                       "with the centre limb turned where the legs meet) joins its ends")


def _via_route(machine, start_pose, start_alpha, target_pose, target_alpha, settings, resolution_settings,
               valid=lambda samples: True):
    """Legs of straight tilt-and-torsion pose paths, directly or through one via pose (the
    midpoint, tilted or raised a little), each leg with its own best centre-limb angles,
    and the centre limb turned at a fixed pose wherever consecutive legs meet with
    different angles. Samples of the first route that works and that ``valid`` accepts
    (the forward-kinematics check of the executed samples), or None."""
    from .frames import wrap_angle
    a, b = np.asarray(start_pose, dtype=float), np.asarray(target_pose, dtype=float)
    size = machine.geometry.c
    vias = [None]
    for long_way in (False, True):
        d_phi = wrap_angle(b[3] - a[3])
        if long_way:
            d_phi -= math.copysign(2 * math.pi, d_phi)
        tau = a[3] + a[5] + wrap_angle(b[3] + b[5] - a[3] - a[5]) / 2
        phi = a[3] + d_phi / 2
        for d_tilt, d_z in ((0, 0), (10, 0), (20, 0), (0, 0.05), (10, 0.05), (0, -0.05), (-10, 0)):
            tilt = min((a[4] + b[4]) / 2 + math.radians(d_tilt), machine.tilt_max - math.radians(2))
            mid = np.concatenate([(a[:3] + b[:3]) / 2 + [0, 0, d_z * size], [phi, tilt, tau - phi]])
            vias.append(mid)
    for via in vias:
        stops = [a] + ([] if via is None else [via]) + [b]
        legs = []
        for p, q in zip(stops[:-1], stops[1:]):
            leg = None
            for long_way in (False, True):
                leg = pose_path_move(machine, p, 0.0, q, 0.0, settings, resolution_settings, long_way, pinned=False)
                if leg is not None:
                    break
            if leg is None:
                break
            legs.append(leg)
        if len(legs) != len(stops) - 1:
            continue
        alphas = [start_alpha] + [x for leg in legs for x in leg.alpha_ends] + [target_alpha]
        parts, ok = [], True
        for k, pose in enumerate(stops):
            frm, to = alphas[2 * k], alphas[2 * k + 1]
            if abs(float(wrap_angle(to - frm))) > 1e-9:
                turn = alpha_move(machine, pose, frm, to, settings)
                if turn is None:
                    ok = False
                    break
                parts.append(turn)
            if k < len(legs):
                parts.append(legs[k])
        if ok:
            samples = Samples.concatenate([p.samples for p in parts])
            if valid(samples):
                return samples, True, float(sum(p.optimum for p in parts))
    return None


def _time_cut(machine, toolpath, resolver, resolution, lo, hi, settings):
    """Time one cutting segment. The actuator spline runs through a subset of the samples
    about r / 50 apart in s (a spline through every sample of a dense piecewise-linear
    path would reproduce each corner and its noise, and crawl); wherever the TCP it
    produces strays from the programmed path by more than the tolerance, the programmed
    poses are inserted and the spline fitted again."""
    s_all = resolution.s[lo:hi]
    spacing = machine.geometry.r / 50
    marks = np.arange(s_all[0], s_all[-1], spacing)
    keep = np.unique(np.concatenate([np.searchsorted(s_all, marks), [len(s_all) - 1]]))
    keep = keep[np.concatenate([[True], np.diff(s_all[keep]) > 1e-12 * max(s_all[-1] - s_all[0], 1e-300)])]
    s, q = s_all[keep], resolution.actuators[lo + keep]
    tcp = toolpath.positions[lo + keep]
    rows = (lo + keep).astype(float)
    alpha, tau = resolution.alpha[lo + keep], resolution.tau[lo + keep]
    poses = resolution.poses[lo + keep]
    feed = _slowest_feed(toolpath, lo, hi, keep, settings, machine)
    added = 0
    dev = 0.0
    for _ in range(8):
        mid_s = (s[:-1] + s[1:]) / 2
        programmed, _ = resolver.path.interpolate(resolution.s, mid_s, lo, hi)
        dev, worst = _tcp_deviation(machine, s, q, programmed, poses)
        if dev <= settings.tolerance:
            break
        bad = np.flatnonzero(worst > settings.tolerance)
        mid_s = mid_s[bad]
        pos, rot = resolver.path.interpolate(resolution.s, mid_s, lo, hi)
        mid_alpha = np.interp(mid_s, resolution.s[lo:hi], resolution.alpha[lo:hi])
        mid_tau = np.interp(mid_s, resolution.s[lo:hi], resolution.tau[lo:hi])
        mid_poses = resolver.path.platform_poses(pos, rot, mid_tau if toolpath.five_axis else None)
        mid_q = inverse_kinematics(machine.geometry, mid_poses, mid_alpha[:, None]).actuators[:, 0]
        order = np.argsort(np.concatenate([s, mid_s]), kind="stable")
        s = np.concatenate([s, mid_s])[order]
        q = np.concatenate([q, mid_q])[order]
        tcp = np.concatenate([tcp, pos])[order]
        poses = np.concatenate([poses, mid_poses])[order]
        alpha = np.concatenate([alpha, mid_alpha])[order]
        tau = np.concatenate([tau, mid_tau])[order]
        j, frac = bracket(s_all, mid_s)                  # the fractional rows of the midpoints
        rows = np.concatenate([rows, lo + (j + frac)])[order]
        feed = np.concatenate([feed, feed[bad + 1]])[order]
        added += len(bad)
    sigma = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tcp, axis=0), axis=1))])
    timed = time_path(machine, s, q, sigma, feed, rows, settings)
    return timed, dev, added


def _slowest_feed(toolpath, lo, hi, keep, settings, machine):
    """(len(keep),) feed (length units per second) of each interval between kept samples
    (rows lo + keep): the slowest commanded since the previous kept sample. A chunk of
    rows at a time."""
    starts = np.concatenate([[0], keep[:-1] + 1])       # intervals tile 0..keep[-1] = hi - lo - 1
    out = np.full(len(keep), np.inf)
    for a, b in store.chunks(lo, hi):
        first = np.searchsorted(keep, a - lo)            # intervals ending at or after row a
        last = np.searchsorted(starts, b - lo)           # intervals starting before row b
        clipped = np.maximum(starts[first:last], a - lo) - (a - lo)
        feed = _feed_per_second(toolpath, a, b, settings, machine)
        out[first:last] = np.minimum(out[first:last], np.minimum.reduceat(feed, clipped))
    return out


def _tcp_deviation(machine, s, q, programmed_mid, poses):
    """Largest distance between the TCP that the actuator spline produces halfway between
    consecutive spline points (forward kinematics) and the programmed TCP there."""
    import toppra as ta
    if len(s) < 2:
        return 0.0, np.zeros(0)
    # the actuator splines that time_path follows: one per stretch between corners
    q_mid = np.concatenate([ta.SplineInterpolator(s[a:b] - s[a], q[a:b])((s[a:b - 1] + s[a + 1:b]) / 2 - s[a])
                            for a, b in _pieces_at_corners(s, q)])
    fk = forward_kinematics(machine.geometry, q_mid, poses[:-1])   # warm start: the point before
    tcp_mid = machine.platform_to_tool_poses(poses_to_transforms(fk.poses))[:, :3, 3]
    worst = np.linalg.norm(tcp_mid - programmed_mid, axis=1)
    worst[~fk.converged] = np.inf
    return float(worst.max()), worst


LIMIT_NAMES = ([f"{a} velocity" for a in ACTUATOR_NAMES] + [f"{a} acceleration" for a in ACTUATOR_NAMES]
               + ["feed"])


def _feed_report(timed: _Timed):
    """Share of the executed segment's time at the commanded feed (TCP speed within 1 %),
    and the rows (0-based) where the feed was reduced, each with the limit that bound it:
    an actuator's velocity or acceleration at the velocity- and acceleration-limited
    optimum, else the jerk limit (the optimum ran at the feed there, the executed
    trajectory does not)."""
    b = timed.binding
    rows = np.floor(timed.grid_rows + 1e-9).astype(int)
    by_row = {}
    for i in range(1, len(b) - 1):
        if b[i] != 14:
            by_row.setdefault(int(rows[i]), LIMIT_NAMES[b[i]])
    for r in timed.executed_slow_rows:
        by_row.setdefault(int(r), "jerk")
    return timed.executed_at_feed, sorted(by_row.items())


def _merge_reductions(reds):
    """Runs of consecutive rows where the feed was reduced, each with the limits that
    bound there, most rows first (``limit``: them joined by commas)."""
    runs = []
    for row, limit in sorted(reds):
        if runs and row - runs[-1][-1][0] <= 1:
            runs[-1].append((row, limit))
        else:
            runs.append([(row, limit)])
    out = []
    for run in runs:
        names = [limit for _, limit in run]
        order = sorted(dict.fromkeys(names), key=lambda x: -names.count(x))
        out.append({"first_row": run[0][0], "last_row": run[-1][0], "limit": ", ".join(order)})
    return out
