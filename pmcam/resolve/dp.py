"""Dynamic programming over the state grids: plain arrays in and out.

The DP maximises, over one (torsion j, alpha i) cell per knot k,

    sum_k w_k score[k, j_k, i_k]  -  ca_k d(i_k, i_k+1)^2  -  cb_k d(j_k, j_k+1)^2

with at most ``wa_k`` (``wt_k``) cells of alpha (torsion) per step, moving only through
``passable`` cells (feasible at one of the two knots: a jump between disconnected
feasible sets would leave the workspace between knots), separably in alpha then tau.
alpha is circular; tau is circular or an arc. Scores are (K, p, m) with -inf where a
knot may not sit. The trapezoid weights w and ``ca = lambda da^2 / ds`` discretise the
objective of :mod:`pmcam.resolve`. A max-min DP with the same transitions gives the
dexterity floor's reference; the DP itself keeps a floor a little above the one kept
along the path (FLOOR_HEADROOM), which leaves the knot smoothing room.

A long run of knots is processed a chunk at a time (:func:`solve_run`): the value at
each chunk's start is kept, and each chunk's choices are recomputed from there on the
way back, the same arithmetic in the same order as one pass over all knots.

The kernels are numba: the loops are sequential along the path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

#: The DP's own dexterity floor lies this share of the way from the floor kept along the
#: path to the best achievable minimum: the knot smoothing after it then has room to
#: move its choice without falling below the kept floor.
FLOOR_HEADROOM = 0.25


@njit(cache=True)
def _window_max_circular(f, through, c, width, out, arg, circular=True):
    """out[x] = max of f[y] - c d(x, y)^2 over cells y reached from x through a contiguous
    run of ``through`` cells (feasible at one knot or the next), at most ``width`` cells
    away, on a circle of len(f) cells; arg[x] the maximising cell (-1 where none)."""
    m = f.size
    w = min(width, m // 2) if circular else width
    for x in range(m):
        best = -np.inf
        bi = -1
        for direction in (1, -1):
            for d in range(0, w + 1):
                y = x + direction * d
                if circular:
                    y = y % m
                elif y < 0 or y >= m:
                    break
                if not through[y]:
                    break
                if f[y] == -np.inf:
                    continue
                v = f[y] - c * d * d
                if v > best:
                    best = v
                    bi = y
        out[x] = best
        arg[x] = bi


@njit(cache=True)
def _bottleneck_pass(score, passable, wa, wt, circular_t, value):
    """Rows 1.. of the max-min DP that gives the dexterity floor's reference (the best
    achievable minimum of score along a path obeying the transitions of :func:`dp`),
    from ``value`` (p, m), the best minimum reaching each state of row 0, updated in
    place to that of the last row (so that a long run of knots can be processed a chunk
    at a time)."""
    kn, p, m = score.shape
    nxt = np.empty((p, m))
    for k in range(1, kn):
        for j in range(p):
            for i in range(m):
                if score[k, j, i] == -np.inf:
                    nxt[j, i] = -np.inf
                    continue
                best = -np.inf
                reach = min(wt[k - 1], p // 2) if circular_t else wt[k - 1]
                for dj in range(-reach, reach + 1):
                    jj = j + dj
                    if circular_t:
                        jj = jj % p
                    elif jj < 0 or jj >= p:
                        continue
                    if not (passable[k - 1, jj, i] or passable[k, jj, i]):
                        continue
                    for direction in (1, -1):
                        for d in range(0, min(wa[k - 1], m // 2) + 1):
                            ii = (i + direction * d) % m
                            if not (passable[k - 1, jj, ii] or passable[k, jj, ii]):
                                break
                            if value[jj, ii] > best:
                                best = value[jj, ii]
                nxt[j, i] = min(best, score[k, j, i])
        value[:, :] = nxt


@njit(cache=True)
def _dp_pass(score, passable, weights, ca, cb, wa, wt, circular_t, value, arg_a, arg_t, alive):
    """Rows 1.. of the DP of :func:`dp`: ``value`` (p, m), the best objective reaching
    each state of row 0, is updated in place to that of the last row, and arg_a, arg_t
    (kn, p, m) receive each row's best predecessor (alpha index, then torsion index);
    alive (kn,) whether some state of each row is reached. A long run of knots can so be
    processed a chunk at a time, from checkpoints."""
    kn, p, m = score.shape
    mid = np.empty((p, m))
    col_in = np.empty(p)
    col_out = np.empty(p)
    col_arg = np.empty(p, dtype=np.int64)
    row_out = np.empty(m)
    row_arg = np.empty(m, dtype=np.int64)
    row_through = np.empty(m, dtype=np.bool_)
    col_through = np.empty(p, dtype=np.bool_)
    for k in range(1, kn):
        for j in range(p):
            for i in range(m):
                row_through[i] = passable[k - 1, j, i] or passable[k, j, i]
            _window_max_circular(value[j], row_through, ca[k - 1], wa[k - 1], row_out, row_arg)
            for i in range(m):
                mid[j, i] = row_out[i]
                arg_a[k, j, i] = row_arg[i]
        for i in range(m):
            if p > 1:
                for j in range(p):
                    col_in[j] = mid[j, i]
                    col_through[j] = passable[k - 1, j, i] or passable[k, j, i]
                _window_max_circular(col_in, col_through, cb[k - 1], wt[k - 1], col_out, col_arg, circular_t)
            else:
                col_out[0] = mid[0, i]
                col_arg[0] = 0
            for j in range(p):
                arg_t[k, j, i] = col_arg[j]
                sc = score[k, j, i]
                if sc > -np.inf and col_out[j] > -np.inf:
                    value[j, i] = col_out[j] + weights[k] * sc
                else:
                    value[j, i] = -np.inf
        reached = False
        for j in range(p):
            for i in range(m):
                if value[j, i] > -np.inf:
                    reached = True
        alive[k] = reached


@njit(cache=True)
def _dp_backtrack(arg_a, arg_t, bj, bi):
    """Alpha and torsion indices (kn,) of the rows of a :func:`_dp_pass`, ending at
    state (torsion bj, alpha bi) in its last row."""
    kn = arg_a.shape[0]
    ia = np.zeros(kn, dtype=np.int64)
    it = np.zeros(kn, dtype=np.int64)
    ia[kn - 1], it[kn - 1] = bi, bj
    for k in range(kn - 1, 0, -1):
        jt = arg_t[k, bj, bi]
        ii = arg_a[k, jt, bi]
        bj, bi = jt, ii
        ia[k - 1], it[k - 1] = bi, bj
    return ia, it


def _dp_start(score0, weight0):
    """The DP's value at its first row: weighted scores, -inf where a knot may not sit."""
    return np.where(score0 > -np.inf, weight0 * score0, -np.inf).astype(np.float64)


def _best_state(value):
    """(found, torsion index, alpha index) of the first largest value (row-major)."""
    flat = int(np.argmax(value))
    if not value.flat[flat] > -np.inf:
        return False, 0, 0
    return True, flat // value.shape[1], flat % value.shape[1]


def dp(score, passable, weights, ca, cb, wa, wt, circular_t=True):
    """The DP of the module docstring over all knots at once. score (K, p, m), passable
    (K, p, m) bool, weights (K,), ca, cb (K - 1,) step costs per cell^2, wa, wt (K - 1,)
    int64 widths. Returns the alpha and torsion index (K,) of every knot, and whether a
    path exists."""
    kn, p, m = score.shape
    value = _dp_start(score[0], weights[0])
    arg_a = np.empty((kn, p, m), dtype=np.int32)
    arg_t = np.empty((kn, p, m), dtype=np.int32)
    _dp_pass(score, passable, weights, ca, cb, wa, wt, circular_t, value, arg_a, arg_t, np.ones(kn, dtype=np.bool_))
    found, bj, bi = _best_state(value)
    if not found:
        return np.zeros(kn, dtype=np.int64), np.zeros(kn, dtype=np.int64), False
    ia, it = _dp_backtrack(arg_a, arg_t, bj, bi)
    return ia, it, True


def trapezoid_weights(ds: np.ndarray) -> np.ndarray:
    """Trapezoid-rule weights (K,) of knots K whose intervals are ds (K - 1,)."""
    if len(ds) == 0:
        return np.ones(1)
    w = np.zeros(len(ds) + 1)
    w[:-1] += ds / 2
    w[1:] += ds / 2
    return w


@dataclass(frozen=True)
class RunProblem:
    """One run of K knots that all have a feasible state, for :func:`solve_run`.

    s_knots (K,): knot path parameters. view(u, v): the scores (v - u, p, m) float64 of
    knots u..v-1 and which of their cells a transition may pass through (bool, same
    shape). lam: lambda (length^2). torsion_weight: mu. m, p: alpha and torsion cells on
    their full circles (for the cell sizes). max_cells: transition width, or ``widths``
    (K - 1,) one per knot interval. floor_share: the dexterity floor's share of the best
    achievable minimum.
    """
    s_knots: np.ndarray
    view: Callable[[int, int], np.ndarray]
    lam: float
    torsion_weight: float
    m: int
    p: int
    max_cells: int
    floor_share: float
    circular_t: bool
    chunk: int
    widths: np.ndarray | None = None


@dataclass(frozen=True)
class RunChoice:
    """The DP's choice for a run: alpha and torsion cell indices (K,), the trapezoid
    weights (K,), the dexterity floor it kept (0 where none), and whether a path through
    passable cells exists at all (else the indices are 0, and ``died_at`` is the first
    knot that no path from the first reaches)."""
    alpha_index: np.ndarray
    tau_index: np.ndarray
    weights: np.ndarray
    floor: float
    found: bool = True
    died_at: int = -1


def _floor(run: RunProblem, spans, w) -> tuple[float, float]:
    """The dexterity floor (a share of the max-min DP's best minimum along the run) and
    the DP's own, FLOOR_HEADROOM of the way from it to the best."""
    if run.floor_share <= 0:
        return 0.0, 0.0
    value = None
    for u, v in spans:
        sc, passable = run.view(u, v)
        if value is None:
            value = sc[0].copy()
        _bottleneck_pass(sc, passable, w[u:], w[u:], run.circular_t, value)
    best = float(value.max())
    if not np.isfinite(best):
        return 0.0, 0.0
    floor = run.floor_share * best
    return floor, floor + FLOOR_HEADROOM * (best - floor)


def solve_run(run: RunProblem) -> RunChoice:
    """The DP over a run of knots: the dexterity floor (a share of the max-min DP's best,
    dropped where it disconnects the path), then the DP, forward over the chunks keeping
    the value at each chunk's start and backward recomputing each earlier chunk's
    choices (the last chunk's, and so those of a run that fits one chunk, come from the
    forward pass)."""
    k = len(run.s_knots)
    ds = np.diff(run.s_knots)
    weights = trapezoid_weights(ds)
    lam = run.lam / np.maximum(ds, 1e-300)
    da = 2 * np.pi / run.m
    dt = 2 * np.pi / run.p if run.p > 1 else 1.0
    ca, cb = lam * da * da, lam * run.torsion_weight * dt * dt
    w = (np.full(max(k - 1, 0), run.max_cells, dtype=np.int64) if run.widths is None
         else np.asarray(run.widths, dtype=np.int64))
    # chunk c covers knots starts[c]..ends[c]-1, and its rows start one knot earlier
    spans = [(max(a - 1, 0), min(a + run.chunk, k)) for a in range(0, k, run.chunk)]
    floor, own = _floor(run, spans, w)

    def scored(u, v, floor):
        sc, passable = run.view(u, v)
        return (np.where(sc >= floor, sc, -np.inf) if floor > 0 else sc), passable

    alive = np.ones(k, dtype=np.bool_)

    def forward(sc, passable, u, v, value):
        args = tuple(np.empty((v - u, *sc.shape[1:]), dtype=np.int32) for _ in range(2))
        _dp_pass(sc, passable, weights[u:v], ca[u:], cb[u:], w[u:], w[u:], run.circular_t, value, *args,
                 alive[u:v])
        return args
    # the DP keeps its own floor, above the one kept after it, so that the smoothing of
    # its choice has room; where the floor disconnects the path it is dropped
    for attempt_floor in ((own, 0.0) if floor > 0 else (0.0,)):
        checkpoints = []
        value = None
        for u, v in spans:
            sc, passable = scored(u, v, attempt_floor)
            if value is None:
                value = _dp_start(sc[0], weights[0])
            checkpoints.append(value.copy())
            args = forward(sc, passable, u, v, value)
        found, bj, bi = _best_state(value)
        if found:
            break
    ia = np.zeros(k, dtype=np.int64)
    it = np.zeros(k, dtype=np.int64)
    if not found:
        dead = np.flatnonzero(~alive)
        return RunChoice(ia, it, weights, 0.0, False, int(dead[0]) if dead.size else k - 1)
    for c in range(len(spans) - 1, -1, -1):
        u, v = spans[c]
        if c < len(spans) - 1:         # (the last chunk's choices are still those of the forward pass)
            args = forward(*scored(u, v, attempt_floor), u, v, checkpoints[c].copy())
        ca_idx, ct_idx = _dp_backtrack(*args, bj, bi)
        ia[u:v], it[u:v] = ca_idx, ct_idx
        bj, bi = int(ct_idx[0]), int(ca_idx[0])
    return RunChoice(ia, it, weights, floor if attempt_floor else 0.0)
