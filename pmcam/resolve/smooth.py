"""Knot smoothing and the curve between knots.

Between knots alpha and tau follow a clamped cubic B-spline with the knot values as
control points (:func:`knot_curves`): C2, so the centre-limb sliders get bounded jerk
along the path, and, unlike an interpolating spline, it never leaves the range of four
neighbouring knots, so it cannot overshoot a limit that the knots keep.

The DP's first-difference objective leaves corners; the sliders' jerk along the path
follows alpha''' (and every actuator's tau'''), so the knot values are smoothed where
the workspace lets them be (:func:`smooth_knots`). Angles rad, K knots, lengths in the
machine unit.
"""

from __future__ import annotations

import numpy as np

from pmcam.resolve.grid import StateSpace
from pmcam.resolve.refine import KnotFrames
from pmcam.resolve.settings import SMOOTHING_PULL, SMOOTHING_ROUNDS


def clamped_knot_vector(s_k: np.ndarray) -> np.ndarray:
    """The knot vector (K + 4,) of a clamped cubic B-spline with K control points at s_k."""
    return np.concatenate([np.full(4, s_k[0]), s_k[2:-2], np.full(4, s_k[-1])])


def knot_curves(s_knots: np.ndarray, alpha: np.ndarray, tau: np.ndarray, s):
    """alpha(s) and tau(s), each (len(s),), between knots s_knots (K,) with values alpha,
    tau (K,), at path parameters s clamped to the knots' span (module docstring; fewer
    than four knots: linear)."""
    n = len(s_knots)
    if n == 1:
        return np.full(len(s), alpha[0]), np.full(len(s), tau[0])
    s = np.clip(s, s_knots[0], s_knots[-1])
    if n < 4:
        return np.interp(s, s_knots, alpha), np.interp(s, s_knots, tau)
    from scipy.interpolate import BSpline
    both = BSpline(clamped_knot_vector(s_knots), np.column_stack([alpha, tau]), 3)(s)
    # A B-spline lies in the convex hull of its control points; the clip removes the
    # round-off of its basis (a torsion at its limit came out 1e-14 deg beyond it).
    return np.clip(both[:, 0], alpha.min(), alpha.max()), np.clip(both[:, 1], tau.min(), tau.max())


def _third_derivative_map(t, k):
    """Sparse (k - 3, k) map from the k control points of a clamped cubic B-spline on the
    knot vector t to the (piecewise constant) coefficients of its third derivative."""
    from scipy.sparse import diags, identity
    m = identity(k, format="csr")
    for p in (3, 2, 1):
        rows = m.shape[0]
        span = t[p + 1:p + rows] - t[1:rows]              # t_{i+p+1} - t_{i+1}
        inv = np.where(span > 0, p / np.where(span > 0, span, 1.0), 0.0)
        m = diags([-inv, inv], [0, 1], shape=(rows - 1, rows), format="csr") @ m
        t = t[1:-1]
    return m


class _Checker:
    """Which knots a smoothed choice spoils: they leave the workspace or the dexterity
    floor, or border an interval midpoint or a probe (path parameters where an earlier
    smoothing failed between knots) that leaves the workspace."""

    def __init__(self, space: StateSpace, lo, hi, s_k, knots: KnotFrames, floor, probes=()):
        self.space, self.knots, self.s_k, self.floor = space, knots, s_k, floor
        probes = np.asarray(probes, dtype=float)
        probes = probes[(probes > s_k[0]) & (probes < s_k[-1])]
        self.mid_s = np.concatenate([(s_k[:-1] + s_k[1:]) / 2, probes])
        # the knot interval of each point: the knots either side of it are the ones to pull
        self.interval = np.clip(np.searchsorted(s_k, self.mid_s, side="right") - 1, 0, len(s_k) - 2)
        self.mid_pos, self.mid_rot = space.path.interpolate(self.mid_s, lo, hi)

    def failing(self, a, tt) -> np.ndarray:
        space = self.space
        poses = space.path.platform_poses(self.knots.positions, self.knots.rotations, tt)
        dex, worst = space.evaluate(poses, a[:, None])
        bad = (worst[:, 0] < 0) | (dex[:, 0] < self.floor)
        mid_a, mid_t = knot_curves(self.s_k, a, tt, self.mid_s)
        mid_poses = space.path.platform_poses(self.mid_pos, self.mid_rot, mid_t)
        mid_bad = self.interval[space.evaluate(mid_poses, mid_a[:, None])[1][:, 0] < 0]
        bad[mid_bad] = True
        bad[mid_bad + 1] = True
        return bad


def _smoothed(penalty, c, keep, weight):
    """The knot values c (K,) smoothed: the correction delta = new - c solves
    (W + P) delta = -P c on the free knots (~keep)."""
    from scipy.sparse import diags
    from scipy.sparse.linalg import splu
    free = np.flatnonzero(~keep)
    out = c.copy()
    out[free] -= splu((diags(weight[free]) + penalty[free][:, free]).tocsc()).solve((penalty @ c)[free])
    return out


def smooth_knots(space: StateSpace, lo: int, hi: int, s_k, knots: KnotFrames, alpha, tau, floor: float,
                 length: float, probes=()):
    """Smooth the knot values alpha, tau (K,) at s_k (K,) of samples lo..hi-1: minimise

        sum w (c - c*)^2 + mu integral (c''')^2 ds,   mu = length^6 / h

    (h the knot spacing; shapes shorter than about ``length`` are flattened), with the
    end knots and pinned torsions kept. Where the smoothed state leaves the workspace or
    the dexterity floor (at a knot, or at an interval midpoint), w there and next to it
    grows SMOOTHING_PULL-fold, pulling the curve back to the knot values, and the check
    is repeated (also at ``probes``, path parameters where samples failed before); knots
    the unsmoothed choice already fails are the repairs' business. After
    SMOOTHING_ROUNDS rounds the knots stay as they were."""
    from scipy.sparse import diags
    k = len(s_k)
    if k < 6 or length <= 0:
        return alpha, tau
    t = clamped_knot_vector(s_k)
    d3 = _third_derivative_map(t, k)
    h = (s_k[-1] - s_k[0]) / (k - 1)
    penalty = (length ** 6 / h) * (d3.T @ diags(np.diff(t[3:-3])) @ d3)
    five = space.path.five_axis
    held = np.zeros(k, dtype=bool)             # kept exactly: the ends (a free smoother
    held[[0, -1]] = True                       # would swing them about) and pinned torsions
    held_tau = held | (np.zeros(k, dtype=bool) if knots.pinned is None else ~np.isnan(knots.pinned))
    checker = _Checker(space, lo, hi, s_k, knots, floor, probes)
    before = checker.failing(alpha, tau)
    weight = np.ones(k)
    for _ in range(SMOOTHING_ROUNDS):
        a_new = _smoothed(penalty, alpha, held, weight)
        # (within the choice's own torsions: a torsion the DP put at its limit stays there,
        # and the curve, in its control points' hull, never crosses it by round-off)
        t_new = np.clip(_smoothed(penalty, tau, held_tau, weight), tau.min(), tau.max()) if five else tau
        bad = checker.failing(a_new, t_new) & ~before
        if not bad.any():
            return a_new, t_new
        near = bad.copy()
        near[1:] |= bad[:-1]
        near[:-1] |= bad[1:]
        weight[near] *= SMOOTHING_PULL
    return alpha, tau
