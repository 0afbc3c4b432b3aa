"""The machine's limbs as bodies: capsules about their axes, and the least clearance
between every pair of bodies that can meet.

Bodies (``[bodies]`` of the machine file; lengths in the machine unit), each a capsule:
its segment and a radius (every point within the radius of the segment):

- ``link``: the links of the PUS limbs 1, 2, 4, from the slider's joint U_i to N_i;
- ``strut``: the SPU limbs 3, 5, their actuator housing and rod as one, from A_i to N_i;
- ``centre``: the centre limb's link from its base sliders' joint U6 = (L6, L7, 0) to N6
  (the capsule's end at U6 stands for the sliders' carriage);
- ``rail``: the PUS sliders' rails, vertical through A_i from the lowest to the highest
  joint height their strokes allow;
- ``spindle``: along the tool axis, from ``spindle_from`` to ``spindle_to`` beyond the TCP.

Pairs never checked: a limb's link and its own rail (they meet at U_i by design), rails
with rails (fixed to the base). Every other pair is. A pair's clearance is the distance
between the segments less both radii; the machine's is the least over its pairs, and must
stay at least ``clearance``. Only the centre limb moves with alpha: the other pairs are
computed once per pose.

Shapes: n poses, m centre-limb angles; B = 9 fixed-per-pose bodies (5 peripheral links,
3 rails, the spindle) indexed as :data:`BODY_NAMES`, the centre link last.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

BODY_NAMES = ("L1 link", "L2 link", "L3 strut", "L4 link", "L5 strut", "L1 rail", "L2 rail", "L4 rail",
              "spindle", "centre link")
CENTRE = len(BODY_NAMES) - 1
_OWN_RAIL = {0: 5, 1: 6, 3: 7}
#: Pairs of the fixed-per-pose bodies that can meet (indices into BODY_NAMES).
FREE_PAIRS = np.array([(i, j) for i in range(9) for j in range(i + 1, 9)
                       if not (5 <= i <= 7 and 5 <= j <= 7) and _OWN_RAIL.get(i) != j], dtype=np.int64)
#: The bodies the centre link is checked against.
CENTRE_PAIRS = np.arange(9, dtype=np.int64)
#: Pair numbers: FREE_PAIRS first, then the centre link with each of CENTRE_PAIRS.
PAIR_NAMES = tuple(f"{BODY_NAMES[i]} / {BODY_NAMES[j]}" for i, j in FREE_PAIRS) + tuple(
    f"centre link / {BODY_NAMES[j]}" for j in CENTRE_PAIRS)


@njit(cache=True, fastmath=False)
def _segment_distance(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):
    """Distance between segments P(0..1) from p to q and R(0..1) from r to s (Ericson's
    closest points of two segments, degenerate segments included)."""
    d1x, d1y, d1z = q0 - p0, q1 - p1, q2 - p2
    d2x, d2y, d2z = s0 - r0, s1 - r1, s2 - r2
    rx, ry, rz = p0 - r0, p1 - r1, p2 - r2
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    eps = 1e-300
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= eps:
            t = 0.0
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    dx = rx + d1x * s - d2x * t
    dy = ry + d1y * s - d2y * t
    dz = rz + d1z * s - d2z * t
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def _least_of_pairs(starts, ends, radii, pairs):
    """The least clearance (and its pair's number) of ``pairs`` of bodies whose segments
    are ``starts``, ``ends`` (B, 3) and radii ``radii`` (B,)."""
    best, which = np.inf, -1
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        d = _segment_distance(starts[a, 0], starts[a, 1], starts[a, 2], ends[a, 0], ends[a, 1], ends[a, 2],
                              starts[b, 0], starts[b, 1], starts[b, 2], ends[b, 0], ends[b, 1], ends[b, 2]) \
            - radii[a] - radii[b]
        if d < best:
            best, which = d, k
    return best, which


@njit(cache=True)
def _least_to_centre(u, n6, starts, ends, radii, centre_radius, bodies, bound, best):
    """The least clearance of the centre link from U6 ``u`` to N6 ``n6`` (3,) with
    ``bodies``, below ``best`` (and which of them gives it, -1 where none is below it);
    a body whose ``bound`` is at or above the least so far is skipped."""
    which = -1
    for k in range(bodies.shape[0]):
        if bound[k] >= best:
            continue
        b = bodies[k]
        d = _segment_distance(u[0], u[1], u[2], n6[0], n6[1], n6[2], starts[b, 0], starts[b, 1], starts[b, 2],
                              ends[b, 0], ends[b, 1], ends[b, 2]) - centre_radius - radii[b]
        if d < best:
            best, which = d, k
    return best, which


@njit(cache=True, parallel=True)
def _clearances(starts, ends, radii, pairs, centre_start, centre_end, centre_radius, centre_pairs, reach,
                free_out, free_pair, dep_out, dep_pair):
    n, m = centre_start.shape[0], centre_start.shape[1]
    n_free = pairs.shape[0]
    for i in prange(n):
        best, which = _least_of_pairs(starts[i], ends[i], radii, pairs)
        free_out[i], free_pair[i] = best, which
        # the centre link lies within `reach` of N6, whatever alpha: a bound per body
        bound = np.empty(centre_pairs.shape[0])
        for k in range(centre_pairs.shape[0]):
            b = centre_pairs[k]
            bound[k] = _segment_distance(centre_end[i, 0], centre_end[i, 1], centre_end[i, 2], centre_end[i, 0],
                                         centre_end[i, 1], centre_end[i, 2], starts[i, b, 0], starts[i, b, 1],
                                         starts[i, b, 2], ends[i, b, 0], ends[i, b, 1], ends[i, b, 2]) \
                - reach - centre_radius - radii[b]
        for j in range(m):
            dbest, dwhich = _least_to_centre(centre_start[i, j], centre_end[i], starts[i], ends[i], radii,
                                             centre_radius, centre_pairs, bound, best)
            dep_out[i, j] = dbest
            dep_pair[i, j] = which if dwhich < 0 else n_free + dwhich


def body_segments(machine, platform) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends (n, 9, 3) of the fixed-per-pose bodies' segments, base frame."""
    g, act, bodies = machine.geometry, machine.actuators, machine.bodies
    joints, links = platform.joints, platform.fixed_links
    n = len(joints)
    starts, ends = np.empty((n, 9, 3)), np.empty((n, 9, 3))
    ends[:, :5] = joints[:, :5]
    starts[:, :5] = joints[:, :5] - links
    for k, limb in enumerate((0, 1, 3)):
        starts[:, 5 + k, :2] = ends[:, 5 + k, :2] = g.base_points[limb, :2]
        starts[:, 5 + k, 2] = act.stroke_min[limb]
        ends[:, 5 + k, 2] = act.stroke_max[limb]
    tool = np.einsum("nij,j->ni", platform.rotation, machine.tool_in_platform[:3, 2])
    tcp = joints[:, 5] - platform.arms[:, 5] + np.einsum("nij,j->ni", platform.rotation, machine.tool_in_platform[:3, 3])
    starts[:, 8] = tcp + bodies.spindle_from * tool
    ends[:, 8] = tcp + bodies.spindle_to * tool
    return starts, ends


def body_radii(machine) -> np.ndarray:
    """Radii (10,) of BODY_NAMES' bodies."""
    b = machine.bodies
    return np.array([b.link, b.link, b.strut, b.link, b.strut, b.rail, b.rail, b.rail, b.spindle, b.centre])


def clearances(machine, platform, L6, L7) -> tuple[np.ndarray, np.ndarray]:
    """Least clearance (n, m) over every pair that can meet, at the centre-limb positions
    L6, L7 (n, m), and the pair (n, m) that gives it (index into PAIR_NAMES; -1 where no
    real solution, the clearance NaN there)."""
    n, m = L6.shape
    starts, ends = body_segments(machine, platform)
    centre_start = np.zeros((n, m, 3))
    centre_start[..., 0], centre_start[..., 1] = L6, L7
    radii = body_radii(machine)
    free, free_pair = np.empty(n), np.empty(n, dtype=np.int64)
    dep, dep_pair = np.empty((n, m)), np.empty((n, m), dtype=np.int64)
    ok = np.isfinite(starts).all(axis=(1, 2)) & np.isfinite(centre_start).all(axis=(1, 2))
    clean_s, clean_e, clean_c = (np.where(ok[:, None, None], x, 0.0) for x in (starts, ends, centre_start))
    _clearances(clean_s, clean_e, radii[:9], FREE_PAIRS, clean_c, np.ascontiguousarray(platform.joints[:, 5]),
                float(radii[CENTRE]), CENTRE_PAIRS, float(machine.geometry.c), free, free_pair, dep, dep_pair)
    if machine.obstacles:
        dep, dep_pair = _with_obstacles(machine, starts, ends, clean_c, platform.joints[:, 5], radii, dep, dep_pair)
    dep[~ok] = np.nan
    dep_pair[~ok] = -1
    return dep, dep_pair


def pair_names(machine) -> tuple:
    """Every pair's name for ``machine``: PAIR_NAMES, then each body with each obstacle
    (index ``len(PAIR_NAMES) + body * len(obstacles) + k``)."""
    return PAIR_NAMES + tuple(f"{body} / {o.name}" for body in BODY_NAMES for o in machine.obstacles)


def _with_obstacles(machine, starts, ends, centre_start, centre_end, radii, dep, dep_pair):
    """The least of the bodies' clearance and their clearance from the obstacles."""
    from pmcam.machine.obstacles import obstacle_clearances
    n, m = dep.shape
    limit, count = machine.bodies.clearance, len(machine.obstacles)
    fixed, fixed_which = obstacle_clearances(machine.obstacles, machine.workpiece_in_base, starts, ends,
                                             radii[:9], limit)
    centre_end = np.broadcast_to(centre_end[:, None, None, :], (n, m, 1, 3))
    centre, centre_which = obstacle_clearances(machine.obstacles, machine.workpiece_in_base, centre_start[:, :, None, :],
                                               centre_end, radii[CENTRE:], limit)
    base = len(PAIR_NAMES)
    out, pair = dep.copy(), dep_pair.copy()
    for values, which in ((np.broadcast_to(fixed[:, None], (n, m)), np.broadcast_to(fixed_which[:, None], (n, m))),
                          (centre, centre_which + CENTRE * count)):
        better = values < out
        out = np.where(better, values, out)
        pair = np.where(better, base + which, pair)
    return out, pair

