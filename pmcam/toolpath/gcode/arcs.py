"""Arcs of G-code (``G2``/``G3`` in ``G17``/``G18``/``G19``) as chords within a tolerance.
Points (3,) in the file's unit; angles rad."""

from __future__ import annotations

import math

import numpy as np

from pmcam.errors import ToolpathError

#: The largest angle one chord of an arc spans, deg, whatever the tolerance.
ARC_MAX_STEP_DEG = 10.0

PLANES = {"17": (0, 1, 2), "18": (2, 0, 1), "19": (1, 2, 0)}     # (u, v, normal) axis indices


def arc_points(start, end, centre, plane: str, clockwise: bool, tolerance: float, full: bool):
    """(m, 3) points of an arc after ``start`` up to ``end`` (exact), (3,) each: centre
    (3,) in the plane (its normal component ignored), the normal coordinate linear in the
    angle (a helix), the radius linear from start to end; chords with sagitta within
    ``tolerance`` and at most ARC_MAX_STEP_DEG each."""
    u, v, w = PLANES[plane]
    r0 = math.hypot(start[u] - centre[u], start[v] - centre[v])
    r1 = math.hypot(end[u] - centre[u], end[v] - centre[v])
    a0 = math.atan2(start[v] - centre[v], start[u] - centre[u])
    a1 = math.atan2(end[v] - centre[v], end[u] - centre[u])
    sweep = (a0 - a1) % (2 * math.pi) if clockwise else (a1 - a0) % (2 * math.pi)
    if full and sweep < 1e-12:
        sweep = 2 * math.pi
    sweep = -sweep if clockwise else sweep
    r = max(r0, r1)
    step = math.radians(ARC_MAX_STEP_DEG)
    if tolerance < r:
        step = min(step, 2 * math.acos(1 - tolerance / r))
    m = max(1, math.ceil(abs(sweep) / step - 1e-12))
    f = np.arange(1, m + 1) / m
    radius = r0 + (r1 - r0) * f
    out = np.empty((m, 3))
    out[:, u] = centre[u] + radius * np.cos(a0 + sweep * f)
    out[:, v] = centre[v] + radius * np.sin(a0 + sweep * f)
    out[:, w] = start[w] + (end[w] - start[w]) * f
    out[-1] = end
    return out


def offset_centre(source, lineno, col, start, end, plane: str, offsets, absolute: bool = False):
    """The centre of an arc given by its offsets from the start (I, J, K; (3,), None where
    not given), or by its coordinates where ``absolute`` (G90.1; one not given: the start's),
    checked: the end on the circle, to 1e-3 of its radius."""
    u, v, _ = PLANES[plane]
    if offsets[u] is None and offsets[v] is None:
        raise ToolpathError(source, lineno, col, "an arc needs its centre (I, J, K) or its radius (R)")
    if absolute:
        c = [start[i] if offsets[i] is None else offsets[i] for i in range(3)]
    else:
        c = [start[i] + (offsets[i] or 0.0) for i in range(3)]
    r0 = math.hypot(start[u] - c[u], start[v] - c[v])
    r1 = math.hypot(end[u] - c[u], end[v] - c[v])
    if abs(r0 - r1) > 1e-3 * max(r0, r1) + 1e-9:
        raise ToolpathError(source, lineno, col, f"the arc's end is not on its circle (radius {r0:.6g} at the "
                                                 f"start, {r1:.6g} at the end)")
    return c


def radius_centre(source, lineno, col, start, end, plane: str, clockwise: bool, radius: float):
    """The centre (3,) of an arc given by its radius (R > 0: at most a half circle,
    R < 0: more), in the plane."""
    u, v, _ = PLANES[plane]
    du, dv = end[u] - start[u], end[v] - start[v]
    chord = math.hypot(du, dv)
    if chord < 1e-12:
        raise ToolpathError(source, lineno, col, "an arc given by R cannot be a full circle: give I, J, K")
    if chord > 2 * abs(radius) * (1 + 1e-9):
        raise ToolpathError(source, lineno, col, f"R{radius:g} is shorter than half the chord ({chord / 2:.6g})")
    h = math.sqrt(max(radius * radius - chord * chord / 4, 0.0))
    # to the left of the chord for a counter-clockwise arc of at most 180 deg
    side = (1 if not clockwise else -1) * (1 if radius > 0 else -1)
    centre = list(start)
    centre[u] = start[u] + du / 2 - side * h * dv / chord
    centre[v] = start[v] + dv / 2 + side * h * du / chord
    return centre
