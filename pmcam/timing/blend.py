"""Corner blends: where the programmed path turns, the actuator spline leaves the corner
out and rounds it, within the TCP and tool-axis tolerances.

A corner is a row where the resolved actuator path's chords turn by more than
CORNER_DEG (:func:`corner_rows`). Around a corner at path parameter s_c the spline has
no point inside its window ``(s_c - L, s_c + L)``: one cubic spans it from the window's
edges, which lie on the legs, and cuts the corner by about ``L sin(turn) / 4``. L starts at what the tolerances allow for the
turn, at most half the way to the neighbouring corner or the segment's end, and halves
where the blend, measured, breaks a tolerance. At a turn of more than the settings'
``blend_max_deg`` (at most REVERSAL_DEG, the default: a reversal) the machine stops, as
it does where no blend holds the tolerances and where a corner has too little room
(:func:`window_half_lengths`).

Measuring (:func:`polyline_deviation`): the TCP's distance to the programmed path and
the tool axis's angle to the programmed axis, both at the one point of the path (near
the sample's own row) where they are jointly smallest against the tolerances. Units: the machine length unit, deg for
angles; rows 0-based (fractional between rows); m query points.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.files import arrays as store

#: A turn of the row chords (actuator space) beyond CORNER_DEG is a corner; one beyond
#: REVERSAL_DEG a reversal, always a stop, and the default of
#: ``TimingSettings.blend_max_deg``, beyond which the machine stops: every other corner is
#: blended. (Measured against stopping at the jerk limit, within 0.001: below 45 deg a blend
#: is faster; 60, 90, 135 and 170 deg zig-zags +0.4, +3.5, +1.8 and -2.2 %; the raster
#: sample's cut +8 %, the reconfigure sample's -7.5 %.)
CORNER_DEG, REVERSAL_DEG = 10.0, 175.0
#: First half-length: WINDOW_GAIN tolerance / sin(turn). Spline points on the legs at
#: these half-lengths beyond the window's edges (graded points, 0.5, 1, 2, ... half-lengths
#: out, held the legs straight but made the third derivative ring there: slower at the
#: jerk limit on the dome raster, so only the edges).
WINDOW_GAIN = 8.0
GRADING = np.array([0.0])
#: The smallest window blended, as a share of the first; below it the machine stops.
MIN_SHARE = 0.125
#: Points of a row segment tried between the TCP's nearest (0) and the axis's nearest (1).
MEASURE_SHARES = np.linspace(0.0, 1.0, 7)
#: Rounds of halving the windows whose blend breaks a tolerance (down to MIN_SHARE).
BLEND_ROUNDS = 4
#: Row segments either side of a point's own row searched for the nearest polyline point.
REACH = 24
#: Query points measured at a time.
CHECK_CHUNK = 8192


def corner_rows(actuators, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows (c,) of lo+1..hi-2 where the actuator path (rows ``actuators[lo:hi]``, (n, 7))
    turns by more than CORNER_DEG between the chords into and out of the row, and the
    turns (c,) in deg. Rows that do not move are skipped (the turn is measured between the
    moving chords either side), a chunk of rows at a time."""
    rows, turns = [], []
    last_u, last_row = None, None          # the last moving chord's direction and its end row
    for a, b in store.chunks(lo, hi - 1):
        q = np.asarray(actuators[a:b + 1])
        chord = np.diff(q, axis=0)
        norm = np.linalg.norm(chord, axis=1)
        moving = np.flatnonzero(norm > 1e-12)
        if moving.size == 0:
            continue
        u = chord[moving] / norm[moving, None]
        start = a + moving                  # chord k runs from row start[k] to start[k] + 1
        if last_u is not None:
            u = np.vstack([last_u, u])
            start = np.concatenate([[last_row - 1], start])
        cos = np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)
        turn = np.degrees(np.arccos(cos))
        hit = np.flatnonzero(turn > CORNER_DEG)
        rows.append(start[1:][hit])         # the row where the later chord starts
        turns.append(turn[hit])
        last_u, last_row = u[-1:], start[-1] + 1
    if not rows:
        return np.zeros(0, dtype=int), np.zeros(0)
    return np.concatenate(rows).astype(int), np.concatenate(turns)


def window_half_lengths(s_corner, turn_deg, s_ends, tolerance, angle_tolerance_deg, r, spacing,
                        blend_max_deg: float):
    """Blend half-lengths L (c,) in s for corners at s_corner (c,) turning by turn_deg,
    and the smallest worth blending (c,). The first: WINDOW_GAIN times what the cut
    ``L sin(turn) / 4`` allows within the TCP tolerance and, the path parameter counting
    a turn of the tool frame at radius r, within the angle tolerance; at most half the
    spline spacing. A corner with less room than MIN_SHARE of that (half the way to the
    neighbouring corners and to the segment's ends s_ends (2,)), or a turn beyond
    ``blend_max_deg`` (or REVERSAL_DEG), stops instead (L = 0 there)."""
    sin = np.maximum(np.sin(np.radians(np.minimum(turn_deg, 90.0))), 0.1)
    ideal = np.minimum(WINDOW_GAIN * np.minimum(tolerance, r * math.radians(angle_tolerance_deg)) / sin, spacing / 2)
    gaps = np.diff(np.concatenate([[s_ends[0]], s_corner, [s_ends[1]]]))
    room = np.minimum(gaps[:-1], gaps[1:]) / 2
    smallest = MIN_SHARE * ideal
    half = np.minimum(ideal, room)
    half[(half < smallest) | (turn_deg > min(blend_max_deg, REVERSAL_DEG))] = 0.0
    return half, smallest


def graded_points(s_corner, half, s_ends, spacing) -> np.ndarray:
    """Points on the legs of each window (s_corner - half, s_corner + half): GRADING
    half-lengths beyond its edges, up to the spline spacing, never inside another window
    nor beyond the segment's ends."""
    steps = GRADING
    left = (s_corner - half)[:, None] - half[:, None] * steps
    right = (s_corner + half)[:, None] + half[:, None] * steps
    near = np.concatenate([np.where(half[:, None] * steps <= spacing, left, np.nan),
                           np.where(half[:, None] * steps <= spacing, right, np.nan)]).ravel()
    near = near[np.isfinite(near) & (near > s_ends[0]) & (near < s_ends[1])]
    return np.unique(near[~inside_windows(near, s_corner, half)])


def inside_windows(s, s_corner, half) -> np.ndarray:
    """(len(s),) bool: strictly inside a window (s_corner - half, s_corner + half); the
    windows (sorted, not overlapping) may be empty."""
    if len(s_corner) == 0:
        return np.zeros(len(s), dtype=bool)
    k = np.clip(np.searchsorted(s_corner, s), 0, len(s_corner) - 1)
    near = np.minimum(np.abs(s - s_corner[k]) - half[k],
                      np.abs(s - s_corner[np.maximum(k - 1, 0)]) - half[np.maximum(k - 1, 0)])
    return near < -1e-12 * np.maximum(half[k], 1e-300)


def _nearest_direction(a, d, u) -> np.ndarray:
    """The t in [0, 1] where a + t d (directions, (..., 3)) makes the least angle with the
    unit u (..., 3): where the line meets the plane through u and the normal of the line's
    own plane (the foot of the perpendicular from u onto the chord is not that point: it
    lies up to a third of a degree off along a 36 deg turn). 0 where d vanishes."""
    n = np.cross(a, a + d)
    across = np.einsum("...i,...i->...", np.cross(d, u), n)
    along = np.einsum("...i,...i->...", np.cross(a, u), n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(across) > 1e-300, -along / across, 0.0)
    return np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)


def polyline_deviation(positions, axes, lo: int, hi: int, rows, tcp, axis,
                       tolerances=(1.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """Deviations of TCP positions tcp (m, 3) and tool axes axis (m, 3) (workpiece frame)
    at fractional rows (m,) from the programmed path of rows lo..hi-1 (``positions`` and
    unit ``axes`` row arrays; between rows both linear, the axis normalised), measured at
    one point of it: among the row segments within REACH of the point's own row and the
    points of each between the TCP's nearest and the axis's nearest, the one where the
    larger of deviation / tolerance (``tolerances``: length, deg) is smallest. (The axis
    at the TCP's nearest point alone is no measure where the TCP stands still and the
    axis turns.) Returns the TCP distance and the axis angle (deg) there, (m,) each,
    CHECK_CHUNK points at a time."""
    m = len(rows)
    tcp_dev, axis_dev = np.empty(m), np.empty(m)
    width = min(2 * REACH + 1, max(hi - lo - 1, 1))
    tol, ang_tol = tolerances
    for c0 in range(0, m, CHECK_CHUNK):
        c1 = min(m, c0 + CHECK_CHUNK)
        first = np.clip(np.floor(rows[c0:c1]).astype(int) - REACH, lo, max(lo, hi - 1 - width))
        span_lo, span_hi = int(first.min()), int(min(first.max() + width + 1, hi))
        p, a = np.asarray(positions[span_lo:span_hi]), np.asarray(axes[span_lo:span_hi])
        idx = first[:, None] - span_lo + np.arange(width)[None, :]        # (chunk, width) segment starts
        nxt = np.minimum(idx + 1, len(p) - 1)
        pa, d = p[idx], p[nxt] - p[idx]
        aa, da = a[idx], a[nxt] - a[idx]
        x = tcp[c0:c1, None, :]
        u = (axis[c0:c1] / np.linalg.norm(axis[c0:c1], axis=1)[:, None])[:, None, :]
        t_pos = np.clip(np.einsum("mwi,mwi->mw", x - pa, d) / np.maximum(np.einsum("mwi,mwi->mw", d, d), 1e-300), 0, 1)
        t_ang = _nearest_direction(aa, da, u)
        best = np.full(t_pos.shape, np.inf)
        dist_best, ang_best = np.empty(t_pos.shape), np.empty(t_pos.shape)
        for share in MEASURE_SHARES:
            t = (t_pos + share * (t_ang - t_pos))[..., None]
            dist = np.linalg.norm(x - (pa + t * d), axis=2)
            programmed = aa + t * da
            cos = np.einsum("mwi,mwi->mw", programmed, u) / np.linalg.norm(programmed, axis=2)
            ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
            score = np.maximum(dist / tol, ang / ang_tol)
            better = score < best
            best = np.where(better, score, best)
            dist_best = np.where(better, dist, dist_best)
            ang_best = np.where(better, ang, ang_best)
        k = np.argmin(best, axis=1)
        pick = np.arange(c1 - c0)
        tcp_dev[c0:c1], axis_dev[c0:c1] = dist_best[pick, k], ang_best[pick, k]
    return tcp_dev, axis_dev
