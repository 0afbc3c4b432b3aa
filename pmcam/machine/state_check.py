"""One state at a time: every workspace constraint of a (pose, centre-limb angle), compiled,
stopping at the first that fails.

The searches that ask one state or a few at a time (OMPL's validity, the checks along a
move) paid numpy's per-call overhead, about 1.5 ms a call whatever its size. Here a state
costs microseconds: the inverse kinematics, the strokes, the passive-joint angles, the
Jacobian indices of Table 1 (J_a and J = J_a^-1 J_theta formed and their singular values
taken, as :func:`pmcam.machine.dexterity.reference_indices` does), the tilt and torsion, the
working mode and the bodies' clearance, cheapest first. The vectorised kernel
(:func:`pmcam.machine.constraints.evaluate_constraints`) stays the one that reports values
and margins; this one answers yes or no, and agrees with it wherever a state is not within
rounding of a limit (tested over random states and at every constraint's boundary).

Units: the machine's length unit, rad; poses (n, 6), alphas (n,). A machine with part or
fixture meshes is checked by the vectorised kernel (their distances are FCL's).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from pmcam.machine.bodies import CENTRE, CENTRE_PAIRS, FREE_PAIRS, _least_of_pairs, _least_to_centre, body_radii
from pmcam.machine.constraints import constraint_limits, machine_mode, CONSTRAINT_INDEX
from pmcam.machine.dexterity import SINGULAR_RATIO

#: States from which a batch is spread over threads (below, starting them costs more).
PARALLEL_FROM = 256


class StateChecker:
    """The compiled check of one machine (its parameters gathered once)."""

    def __init__(self, machine):
        g, act = machine.geometry, machine.actuators
        limits, _ = constraint_limits(machine)
        self.machine = machine
        self.fallback = bool(machine.obstacles)
        # a, c, the passive-joint limit, the five Table 1 thresholds, tilt and torsion limits,
        # the rest's working mode, the clearance (the order _one reads them in)
        self.params = np.array([g.a, g.c, limits[CONSTRAINT_INDEX["passive_base_limb1"]],
                                limits[CONSTRAINT_INDEX["det_jtheta5"]], limits[CONSTRAINT_INDEX["sigma_min_jtheta"]],
                                limits[CONSTRAINT_INDEX["sigma_min_ja"]], limits[CONSTRAINT_INDEX["kappa_v"]],
                                limits[CONSTRAINT_INDEX["kappa_w"]], limits[CONSTRAINT_INDEX["tilt"]],
                                limits[CONSTRAINT_INDEX["torsion"]], machine_mode(machine),
                                machine.bodies.clearance if machine.bodies else -np.inf])
        self.strokes = np.vstack([act.stroke_min, act.stroke_max]).astype(float)
        self.base = np.ascontiguousarray(g.base_points)
        self.points = np.ascontiguousarray(g.platform_points)
        self.tool = np.ascontiguousarray(machine.tool_in_platform[:3, 2:4].T)      # axis, then TCP offset
        if machine.bodies is not None:
            b = machine.bodies
            self.radii = body_radii(machine)
            self.spindle = np.array([b.spindle_from, b.spindle_to])
            self.has_bodies = True
        else:
            self.radii, self.spindle, self.has_bodies = np.zeros(10), np.zeros(2), False

    def valid(self, poses, alphas) -> np.ndarray:
        """(n,) every constraint holds at each (pose (6,), alpha) pair."""
        poses = np.ascontiguousarray(np.asarray(poses, dtype=float).reshape(-1, 6))
        alphas = np.ascontiguousarray(np.asarray(alphas, dtype=float).reshape(-1))
        if self.fallback:
            from pmcam.machine.constraints import evaluate_constraints
            return evaluate_constraints(self.machine, poses, alphas[:, None]).worst[:, 0] >= 0
        out = np.empty(len(poses), dtype=np.bool_)
        kernel = _valid_states if len(poses) >= PARALLEL_FROM else _valid_states_serial
        kernel(poses, alphas, self.params, self.strokes, self.base, self.points, self.tool, self.radii,
                      self.spindle, self.has_bodies, FREE_PAIRS, out)
        return out


@njit(cache=True)
def _degrees_round(x):
    """Degrees to 1e-10, as numpy's round(x, 10) takes them (scaled, rounded to even, scaled back)."""
    return np.rint(math.degrees(x) * 1e10) / 1e10


@njit(cache=True)
def _angle_deg(x, y, z, ax, ay, az, length):
    """The angle (deg) between a vector of ``length`` and a unit axis, as the kernel takes it."""
    c = (x * ax + y * ay + z * az) / length
    c = min(max(c, -1.0), 1.0)
    return math.degrees(math.acos(c))


@njit(cache=True)
def _orientation_ok(phi, theta, psi, tilt_max, torsion_max):
    """Tilt and torsion (deg, to 1e-10, as the kernel takes them) within their limits."""
    if _degrees_round(theta) > tilt_max:
        return False
    tau = np.fmod(phi + psi + math.pi, 2.0 * math.pi)          # wrapped to (-pi, pi], as numpy's mod
    if tau < 0:
        tau += 2.0 * math.pi
    tau -= math.pi
    if tau == -math.pi:
        tau = math.pi
    return _degrees_round(abs(tau)) <= torsion_max


@njit(cache=True)
def _rotation(phi, theta, psi):
    cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cf * ct * cp - sf * sp, -cf * ct * sp - sf * cp, cf * st
    R[1, 0], R[1, 1], R[1, 2] = sf * ct * cp + cf * sp, -sf * ct * sp + cf * cp, sf * st
    R[2, 0], R[2, 1], R[2, 2] = -st * cp, st * sp, ct
    return R


@njit(cache=True)
def _inverse(pose, alpha, R, a_len, c_len, points, base):
    """The inverse kinematics of one state: (real, arms (6, 3), joints, links n_i, L (7,), rho)."""
    arms, joints, links, L = np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 3)), np.empty(7)
    for k in range(6):
        for i in range(3):
            arms[k, i] = R[i, 0] * points[k, 0] + R[i, 1] * points[k, 1] + R[i, 2] * points[k, 2]
            joints[k, i] = pose[i] + arms[k, i]
    for k in range(5):
        hx, hy = joints[k, 0] - base[k, 0], joints[k, 1] - base[k, 1]
        links[k, 0], links[k, 1] = hx, hy
        if k == 0 or k == 1 or k == 3:
            sq = a_len ** 2 - (hx ** 2 + hy ** 2)
            if not sq >= 0:
                return False, arms, joints, links, L, 0.0
            links[k, 2] = math.sqrt(sq)
            L[k] = joints[k, 2] - links[k, 2]
        else:
            links[k, 2] = joints[k, 2] - base[k, 2]
            L[k] = math.sqrt(hx * hx + hy * hy + links[k, 2] * links[k, 2])
    z6 = joints[5, 2]
    csq = c_len ** 2 - z6 ** 2
    if not csq >= 0:
        return False, arms, joints, links, L, 0.0
    rho = math.sqrt(csq)
    L[5], L[6] = joints[5, 0] + rho * math.cos(alpha), joints[5, 1] + rho * math.sin(alpha)
    links[5, 0], links[5, 1], links[5, 2] = -rho * math.cos(alpha), -rho * math.sin(alpha), z6
    return True, arms, joints, links, L, rho


@njit(cache=True)
def _joints_ok(links, L, R, rho, alpha, c_len, strokes, passive):
    """Strokes and passive-joint angles (base side against +z, platform side against +z')."""
    for k in range(7):
        if not (L[k] >= strokes[0, k] and L[k] <= strokes[1, k]):
            return False
    for k in range(5):
        length = math.sqrt(links[k, 0] ** 2 + links[k, 1] ** 2 + links[k, 2] ** 2)
        if _angle_deg(links[k, 0], links[k, 1], links[k, 2], 0.0, 0.0, 1.0, length) > passive:
            return False
        if _angle_deg(links[k, 0], links[k, 1], links[k, 2], R[0, 2], R[1, 2], R[2, 2], length) > passive:
            return False
    z6 = links[5, 2]
    if math.degrees(math.acos(min(max(z6 / c_len, -1.0), 1.0))) > passive:
        return False
    along = z6 * R[2, 2] - rho * (math.cos(alpha) * R[0, 2] + math.sin(alpha) * R[1, 2])
    return math.degrees(math.acos(min(max(along / c_len, -1.0), 1.0))) <= passive


@njit(cache=True)
def _dexterity_ok(links, arms, d, smin_a_min, kv_min, kw_min, mode):
    """J_a's smallest singular value and its determinant's sign, and J's dexterity kappa_v,
    kappa_w; ``d`` the diagonal of J_theta's first five columns."""
    ja = np.empty((6, 6))
    for k in range(6):
        nx, ny, nz = links[k, 0], links[k, 1], links[k, 2]
        qx, qy, qz = arms[k, 0], arms[k, 1], arms[k, 2]
        ja[k, 0], ja[k, 1], ja[k, 2] = nx, ny, nz
        ja[k, 3], ja[k, 4], ja[k, 5] = qy * nz - qz * ny, qz * nx - qx * nz, qx * ny - qy * nx
    lo, hi = _extreme_eigenvalues(ja.T @ ja)
    smin, smax = math.sqrt(max(lo, 0.0)), math.sqrt(max(hi, 0.0))
    if smin < smin_a_min or smin <= SINGULAR_RATIO * smax:
        return False
    jt = np.zeros((6, 7))
    for k in range(5):
        jt[k, k] = d[k]
    jt[5, 5], jt[5, 6] = links[5, 0], links[5, 1]
    jac, sign = _solve(ja, jt)
    if mode * sign < 0:
        return False
    for first, least in ((0, kv_min), (3, kw_min)):
        block = jac[first:first + 3, :]
        lo, hi = _extreme_eigenvalues(block @ block.T)
        if not hi > 0 or math.sqrt(max(lo, 0.0) / hi) < least:
            return False
    return True


@njit(cache=True)
def _one(pose, alpha, params, strokes, base, points, tool, radii, spindle, has_bodies, pairs):
    """Every constraint of one state, cheapest first, stopping at the first that fails."""
    if not _orientation_ok(pose[3], pose[4], pose[5], params[8], params[9]):
        return False
    R = _rotation(pose[3], pose[4], pose[5])
    real, arms, joints, links, L, rho = _inverse(pose, alpha, R, params[0], params[1], points, base)
    if not real or not _joints_ok(links, L, R, rho, alpha, params[1], strokes, params[2]):
        return False
    d = np.array([links[0, 2], links[1, 2], L[2], links[3, 2], L[4]])
    if abs(d[0] * d[1] * d[2] * d[3] * d[4]) < params[3]:
        return False
    if min(abs(d[0]), abs(d[1]), abs(d[2]), abs(d[3]), abs(d[4]), abs(rho)) < params[4]:
        return False
    if has_bodies and _least_clearance(joints, links, arms, R, tool, radii, spindle, strokes, base, pairs) < params[11]:
        return False
    return _dexterity_ok(links, arms, d, params[5], params[6], params[7], params[10])


@njit(cache=True)
def _extreme_eigenvalues(a):
    """Least and greatest eigenvalue of a symmetric matrix (cyclic Jacobi rotations)."""
    a = a.copy()
    n = a.shape[0]
    for _ in range(50):
        off = 0.0
        for p in range(n):
            for q in range(p + 1, n):
                off += a[p, q] * a[p, q]
        scale = 0.0
        for p in range(n):
            scale += a[p, p] * a[p, p]
        if off <= 1e-32 * scale:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp, akq = a[k, p], a[k, q]
                    a[k, p], a[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k], a[q, k] = c * apk - s * aqk, s * apk + c * aqk
    lo, hi = a[0, 0], a[0, 0]
    for p in range(1, n):
        lo, hi = min(lo, a[p, p]), max(hi, a[p, p])
    return lo, hi


@njit(cache=True)
def _solve(a, b):
    """x with a x = b (Gaussian elimination, partial pivoting) and the sign of det(a)."""
    a, x = a.copy(), b.copy()
    n, sign = a.shape[0], 1.0
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(a[row, col]) > abs(a[pivot, col]):
                pivot = row
        if a[pivot, col] == 0.0:
            return x, 0.0
        if pivot != col:
            sign = -sign
            for k in range(n):
                a[col, k], a[pivot, k] = a[pivot, k], a[col, k]
            for k in range(x.shape[1]):
                x[col, k], x[pivot, k] = x[pivot, k], x[col, k]
        if a[col, col] < 0:
            sign = -sign
        for row in range(col + 1, n):
            f = a[row, col] / a[col, col]
            for k in range(col, n):
                a[row, k] -= f * a[col, k]
            for k in range(x.shape[1]):
                x[row, k] -= f * x[col, k]
    for col in range(n - 1, -1, -1):
        for k in range(x.shape[1]):
            v = x[col, k]
            for j in range(col + 1, n):
                v -= a[col, j] * x[j, k]
            x[col, k] = v / a[col, col]
    return x, sign


@njit(cache=True)
def _least_clearance(joints, links, arms, R, tool, radii, spindle, strokes, base, pairs):
    """The bodies' least clearance, their segments as :func:`pmcam.machine.bodies.body_segments`
    makes them (the TCP from N6, as it does)."""
    starts = np.empty((9, 3))
    ends = np.empty((9, 3))
    for k in range(5):
        for i in range(3):
            ends[k, i] = joints[k, i]
            starts[k, i] = joints[k, i] - links[k, i]
    for j in range(3):
        k = 0 if j == 0 else (1 if j == 1 else 3)
        starts[5 + j, 0], starts[5 + j, 1], starts[5 + j, 2] = base[k, 0], base[k, 1], strokes[0, k]
        ends[5 + j, 0], ends[5 + j, 1], ends[5 + j, 2] = base[k, 0], base[k, 1], strokes[1, k]
    for i in range(3):
        axis = R[i, 0] * tool[0, 0] + R[i, 1] * tool[0, 1] + R[i, 2] * tool[0, 2]
        offset = R[i, 0] * tool[1, 0] + R[i, 1] * tool[1, 1] + R[i, 2] * tool[1, 2]
        tcp = joints[5, i] - arms[5, i] + offset
        starts[8, i], ends[8, i] = tcp + spindle[0] * axis, tcp + spindle[1] * axis
    return _clearance_from(starts, ends, joints, links, radii, pairs)


@njit(cache=True)
def _clearance_from(starts, ends, joints, links, radii, pairs):
    best = _least_of_pairs(starts, ends, radii, pairs)[0]
    u6 = np.array([joints[5, 0] - links[5, 0], joints[5, 1] - links[5, 1], 0.0])      # U6 = (L6, L7, 0)
    return _least_to_centre(u6, joints[5], starts, ends, radii, radii[CENTRE], CENTRE_PAIRS,
                            np.full(CENTRE_PAIRS.shape[0], -np.inf), best)[0]


@njit(cache=True, parallel=True)
def _valid_states(poses, alphas, params, strokes, base, points, tool, radii, spindle, has_bodies, pairs, out):
    for i in prange(poses.shape[0]):
        out[i] = _one(poses[i], alphas[i], params, strokes, base, points, tool, radii, spindle, has_bodies, pairs)


@njit(cache=True)
def _valid_states_serial(poses, alphas, params, strokes, base, points, tool, radii, spindle, has_bodies, pairs, out):
    for i in range(poses.shape[0]):
        out[i] = _one(poses[i], alphas[i], params, strokes, base, points, tool, radii, spindle, has_bodies, pairs)
