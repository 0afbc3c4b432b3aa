"""The jerk-limited profile below the TOPP-RA optimum, by linear programming.

Actuator i's jerk along the path is ``s_dot (q_i''' x + 1.5 q_i'' x' + 0.5 q_i' x'')``
with x = s_dot^2 a function of s. x(s) is a C1 piecewise quadratic on the grid s0 (the
knots of the cubic actuator spline): on interval k it runs from (x_k, d_k) to
(x_k+1, d_k+1), so that ``d_k + d_k+1 = 2 (x_k+1 - x_k) / h_k`` and ``x'' = (d_k+1 - d_k) / h_k``
there; s_ddot = x'/2 is continuous. The first and last intervals are the constant-jerk
start from rest and stop (``d = +-4 x / (3 h)``, ``x^1.5 <= 4.5 h^2 j``). With q', q'' at a
gridpoint and q''' of the interval (constant on each interval of a cubic), the rows are

    |q' d/2 + q'' x| <= acc   at every gridpoint,
    sqrt(x) |q''' x + 1.5 q'' d + 0.5 q' x''| <= jerk   at both ends of every interval.

The jerk row is linearised at sqrt(xbar), which bounds sqrt(x) from above (x <= xbar is
a bound; TOPP-RA's optimum is the largest profile that keeps the velocity and
acceleration limits), so that the linear row is conservative; the caller solves again
with xbar a narrower box around the solution (:func:`jerk_limited_pieces`). The
objective is the duration's gradient at xbar.

A window of the grid is solved with a stop at its end (x = x' = 0) and only its first
``window - overlap`` points are kept, so the next window always has a feasible
continuation (time and memory grow linearly); with an overlap longer than any stopping
distance the stop does not reach back into the kept part, and the profile is that of
one window (:func:`jerk_profile`). Units: s in the path parameter's unit, x in its
square per second squared; acc, jerk (k, 7) per second squared and cubed.
"""

from __future__ import annotations

import numpy as np

from pmcam.errors import RefusedError

#: Fractions of the end intervals added to the grid, graded towards each rest.
GRADING = 1.3 ** -np.arange(1, 15)
#: The optimum counts as stopped where x is below this share of its largest value.
STOPPED = 1e-3
#: Re-linearisation boxes: x <= f x_last + BOX_SLACK xbar, f from BOX_WIDEST to BOX_NARROWEST.
BOX_WIDEST, BOX_NARROWEST, BOX_SLACK = 2.0, 1.02, 0.01
#: Matrix entries below this share of the largest are spline round-off, not geometry.
ROUND_OFF = 1e-9


class LinearProgramFailure(Exception):
    """HiGHS found no solution (numerically lost: x = 0 is always feasible)."""


class _Rows:
    """Sparse inequality rows ``A x <= b`` accumulated block by block."""

    def __init__(self):
        self.rows, self.cols, self.vals, self.rhs = [], [], [], []
        self.count = 0

    def add(self, block_cols, block_vals, bound):
        r = self.count + np.arange(bound.size).reshape(bound.shape)
        for c, v in zip(block_cols, block_vals):
            self.rows.append(r.ravel())
            self.cols.append(np.broadcast_to(c, bound.shape).ravel())
            self.vals.append(np.broadcast_to(v, bound.shape).ravel())
        self.rhs.append(bound.ravel())
        self.count += bound.size

    def clean_round_off(self):
        vals = np.concatenate(self.vals)
        vals[np.abs(vals) < ROUND_OFF * np.abs(vals).max()] = 0.0
        self.vals = [vals]

    def matrix(self, width):
        from scipy.sparse import coo_matrix
        return (coo_matrix((np.concatenate(self.vals), (np.concatenate(self.rows), np.concatenate(self.cols))),
                           shape=(self.count, width)).tocsr(), np.concatenate(self.rhs))


class _Spline:
    """What the rows need of the actuator spline on the grid s0 (k,)."""

    def __init__(self, cspl, s0):
        self.s0 = s0
        self.d1, self.d2 = cspl(s0, 1), cspl(s0, 2)
        self.h = np.diff(s0)
        self.d3 = cspl(s0[:-1] + self.h / 2, 3)                      # (k-1, 7) per interval


def _inequalities(sp: _Spline, ref, acc, jerk, idx, start, xb) -> _Rows:
    """Acceleration rows at the window's gridpoints idx, jerk rows at both ends of its inner
    intervals, then the Bezier rows that keep x between 0 and its bound inside them."""
    n, m = len(sp.s0), len(idx)
    d1, d2, d3, h = sp.d1, sp.d2, sp.d3, sp.h
    rows = _Rows()
    # (rows on the first two gridpoints of a continuing window hold already, and their
    # fixed values may miss them by the solver's tolerance: they are left out)
    first = 0 if start == 0 else 2
    loc = np.arange(first, m)[:, None]
    for sign in (1.0, -1.0):          # acceleration at every gridpoint
        rows.add((loc, m + loc), (sign * d2[idx[first:]], sign * d1[idx[first:]] / 2), acc[idx[first:]])
    ki = np.arange(m - 1)[:, None]
    gi = idx[:-1]
    hk = h[gi][:, None]
    for end in (0, 1):                # jerk at both ends of every inner interval
        on = (ref[gi + end] > 0) & (gi > 0) & (gi < n - 2) & (ki[:, 0] >= first // 2)
        g, kk = gi[on], ki[on]
        bound = jerk[g + end] / np.sqrt(ref[g + end])[:, None]
        for sign in (1.0, -1.0):
            rows.add((kk + end, m + kk + end, m + kk, m + kk + 1),
                     (sign * d3[g], sign * 1.5 * d2[g + end], -sign * 0.5 * d1[g + end] / hk[on],
                      sign * 0.5 * d1[g + end] / hk[on]), bound)
    # x >= 0 between gridpoints too: the middle Bezier point of each inner interval's
    # quadratic, x_k + d_k h_k / 2, is not negative. (At very slow feeds, where the jerk
    # rows carry a tiny sqrt(x), the slopes otherwise swung x below zero between
    # gridpoints, and the machine all but stopped there.) These rows are added after the
    # round-off cleaning, which their h / 2 would not survive next to the jerk rows'.
    rows.clean_round_off()
    bezier = np.flatnonzero((idx[:-1] > 0) & (idx[:-1] < n - 2))
    bezier = bezier[(start == 0) | (bezier >= 2)][:, None]
    rows.add((bezier, m + bezier), (-2 / h[idx[bezier]], -1.0), np.zeros(bezier.shape))
    # and not above the larger bound of its ends, which also keeps the slopes from
    # alternating freely where x sits at its bound (nothing else fixes them there)
    top = np.maximum(xb[bezier, 1], xb[bezier + 1, 1])
    rows.add((bezier, m + bezier), (2 / h[idx[bezier]], 1.0), 2 / h[idx[bezier]] * top)
    return rows


def _equalities(sp: _Spline, idx, start, stop):
    """C1 quadratics on the inner intervals of the window, and the constant-jerk end
    intervals where the window holds them: the sparse matrix (rows, 2 m) of ``A x = 0``."""
    from scipy.sparse import coo_matrix
    n, m, h = len(sp.s0), len(idx), sp.h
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
    return coo_matrix((np.concatenate(eq_v), (np.concatenate(eq_r), np.concatenate(eq_c))),
                      shape=(n_eq, 2 * m)).tocsr(), n_eq


def _bounds(x, d, ub, idx, start, stop, n):
    """Bounds (m, 2) of x and of d at the window's gridpoints: continuing from what the
    previous window kept, ending at rest where the grid goes on."""
    m = len(idx)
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
    return xb, db


def _upper_bounds(sp: _Spline, xbar, jerk):
    """xbar (k,) with the constant-jerk start and stop's cap on the end intervals and rest
    at both ends."""
    s0, d1 = sp.s0, sp.d1
    ub = xbar.copy()
    for k, end in ((1, 0), (len(s0) - 2, len(s0) - 1)):
        j_s = np.min(jerk[end] / np.maximum(np.abs(d1[end]), 1e-12))
        ub[k] = min(ub[k], (4.5 * (s0[k] - s0[end]) ** 2 * j_s) ** (2 / 3))
    ub[0] = ub[-1] = 0.0
    return ub


def jerk_profile(cspl, s0, xbar, acc, jerk, window=2000, overlap=400):
    """The jerk-limited profile x = s_dot^2 on the grid s0 (k,) below the TOPP-RA optimum
    ``xbar`` (k,), in overlapping windows (module docstring). acc, jerk (k, 7): limits at
    the gridpoints (velocity and feed enter through xbar). Returns x and its slope dx/ds
    at the gridpoints, (k,) each."""
    from scipy.optimize import linprog
    sp = _Spline(cspl, s0)
    n = len(s0)
    ref = np.maximum(xbar, 0.0)
    weight = (np.concatenate([[0.0], sp.h]) + np.concatenate([sp.h, [0.0]])) / np.maximum(
        ref, 1e-4 * max(ref.max(), 1e-300)) ** 1.5
    weight /= max(weight.max(), 1e-300)              # (a well-scaled program for HiGHS)
    x, d = np.zeros(n), np.zeros(n)
    ub = _upper_bounds(sp, xbar, jerk)
    start = 0
    while True:
        stop = min(n - 1, start + window)
        idx = np.arange(start, stop + 1)
        m = len(idx)                      # variables: x at idx, then d at idx
        xb, db = _bounds(x, d, ub, idx, start, stop, n)
        a_ub, b_ub = _inequalities(sp, ref, acc, jerk, idx, start, xb).matrix(2 * m)
        a_eq, n_eq = _equalities(sp, idx, start, stop)
        result = linprog(np.concatenate([-weight[idx], np.zeros(m)]), A_ub=a_ub, b_ub=b_ub,
                         A_eq=a_eq, b_eq=np.zeros(n_eq), bounds=np.vstack([xb, db]), method="highs")
        if result.status != 0:            # numerically lost (x = 0 is always feasible)
            raise LinearProgramFailure(result.message)
        keep_to = stop if stop == n - 1 else stop - overlap
        x[start:keep_to + 1] = np.maximum(result.x[:keep_to - start + 1], 0.0)
        d[start:keep_to + 1] = result.x[m:m + keep_to - start + 1]
        if stop == n - 1:
            return x, d
        start = keep_to - 1


def _graded_grid(s_p, xb, acc, jerk):
    """The piece's grid with gridpoints graded geometrically towards both ends (and at
    least four intervals), its bound xb interpolated and the tighter neighbouring limits
    at the new points. Near rest x grows like s^(4/3), which a quadratic follows badly;
    the grading lets the constant-jerk start and stop cover only a sliver."""
    grade = (s_p[1] - s_p[0]) * GRADING, (s_p[-1] - s_p[-2]) * GRADING
    extra = np.concatenate([np.linspace(s_p[0], s_p[-1], 5), s_p[0] + grade[0], s_p[-1] - grade[1]])
    near = np.abs(extra[:, None] - s_p[None, :]).min(axis=1) <= 1e-6 * (s_p[1] - s_p[0] + s_p[-1] - s_p[-2])
    fine = np.unique(np.concatenate([s_p, extra[~near]]))
    k = np.clip(np.searchsorted(s_p, fine), 1, len(s_p) - 1)
    xb = np.interp(fine, s_p, xb)
    ac, je = np.minimum(acc[k - 1], acc[k]), np.minimum(jerk[k - 1], jerk[k])
    exact = np.isin(fine, s_p)
    ac[exact], je[exact] = acc, jerk
    xb[0] = xb[-1] = 0.0
    return fine, xb, ac, je


def jerk_limited_pieces(cspl, s0, xbar, acc, jerk, iterations, window=2000):
    """The jerk-limited profile of :func:`jerk_profile`, in pieces between the points
    where the optimum itself (almost) stops (a corner of the path: x there is below
    STOPPED of its largest value), each piece from rest to rest; the linearisation is
    repeated ``iterations`` times within a box around the last solution that narrows from
    BOX_WIDEST to BOX_NARROWEST. Returns a list of (s, x, d) for
    :func:`pmcam.timing.profile_samples.sample_pieces`."""
    n = len(s0)
    stops = np.flatnonzero(xbar[1:-1] <= STOPPED * max(xbar.max(), 1e-300)) + 1
    cuts = np.unique(np.concatenate([[0], stops, [n - 1]]))
    pieces = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        s_p, xb, ac, je = _graded_grid(s0[a:b + 1], xbar[a:b + 1], acc[a:b + 1], jerk[a:b + 1])
        try:
            x, d = jerk_profile(cspl, s_p, xb, ac, je, window=window, overlap=window // 5)
        except LinearProgramFailure as e:
            raise RefusedError(f"the jerk-limited time parameterisation found no profile on the path "
                               f"parameter interval [{s_p[0]:.6g}, {s_p[-1]:.6g}] (linear program: {e})") from None
        for f in np.geomspace(BOX_WIDEST, BOX_NARROWEST, iterations) if iterations else ():
            # the box x <= cap around the last solution, and the jerk rows linearised at the
            # box's top, so that each solution keeps the true (nonlinear) jerk rows
            cap = np.minimum(xb, f * np.maximum(x, 1e-4 * x.max()) + BOX_SLACK * xb)
            try:
                x, d = jerk_profile(cspl, s_p, cap, ac, je, window=window, overlap=window // 5)
            except LinearProgramFailure:
                break                     # keep the last solution, which holds the limits
        pieces.append((s_p, x, d))
    return pieces
