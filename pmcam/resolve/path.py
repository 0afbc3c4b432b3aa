"""The path parameter and the poses along a toolpath, at its samples or between them.

Path parameter: ``ds^2 = |dp|^2 + (r dtheta)^2``, p the TCP (workpiece frame, machine
length unit), dtheta the turn of the tool frame (rad) and r the platform radius, so pure
reorientations have length too. Five-axis input turns only by its tool axis (the torsion
is the planner's, not the path's).

Between samples positions are interpolated linearly and orientations along the geodesic
(five-axis: the tool axis along its great circle, untwisted). Shapes: n samples, k
query points; rotations (k, 3, 3) are tool frames in the workpiece frame.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from pmcam.files import arrays as store
from pmcam.machine.frames import axis_to_tilt_azimuth, frame_to_poses, zyz_to_matrix
from pmcam.machine.model import Machine
from pmcam.toolpath import Toolpath


class PathPoses:
    """Platform poses of a toolpath for any tool torsion, at samples or interpolated knots.

    ``rotations`` (n, 3, 3) are the tool frames in the workpiece frame: as given for
    six-axis input, untwisted (torsion 0) for five-axis input, whose torsion is then a
    free parameter tau (``pinned`` (n,) holds the file's torsion column, rad, NaN where
    free). ``s`` (n,) is the cumulative path parameter (it does not restart at rapids).
    """

    def __init__(self, machine: Machine, toolpath: Toolpath):
        self.machine = machine
        self.five_axis = toolpath.five_axis
        self.positions = toolpath.positions
        n = len(toolpath)
        if self.five_axis:
            self.rotations = store.computed((n, 3, 3), lambda a, b: untwisted_frames(toolpath.axes[a:b]))
        else:
            e = toolpath.euler
            self.rotations = store.computed((n, 3, 3), lambda a, b: zyz_to_matrix(e[a:b, 0], e[a:b, 1], e[a:b, 2]))
        self.pinned = None
        if self.five_axis:
            self.pinned = (toolpath.torsion if toolpath.torsion is not None else store.full(n, np.nan))
        self.s = self._arc_length()

    def _arc_length(self) -> np.ndarray:
        n = len(self.positions)
        s = store.empty(n)
        s[0] = 0.0
        for a, b in store.chunks(0, n - 1):
            # the steps from rows a..b-1 to a+1..b, summed on from s[a] in order
            ds = self._steps(self.positions[a:b + 1], self.rotations[a:b + 1])
            s[a + 1:b + 1] = np.cumsum(np.concatenate([[s[a]], ds]))[1:]
        return s

    def _steps(self, positions, rotations):
        dp = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        if self.five_axis:     # the turn of the tool axis: torsion is the planner's, not the path's
            za, zb = rotations[:-1, :, 2], rotations[1:, :, 2]
            turn = np.arctan2(np.linalg.norm(np.cross(za, zb), axis=1), np.einsum("ni,ni->n", za, zb))
        else:
            rel = np.einsum("nji,njk->nik", rotations[:-1], rotations[1:])
            turn = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
        return np.hypot(dp, self.machine.geometry.r * turn)

    def knots(self, lo: int, hi: int, spacing: float, max_knots: int, extra=()) -> np.ndarray:
        """Knots (K,) uniform in s over samples lo..hi-1, about ``spacing`` apart (at most
        ``max_knots`` + 1), with the path parameters ``extra`` added."""
        s0, s1 = self.s[lo], self.s[hi - 1]
        length = s1 - s0
        if length <= 0:
            return np.array([s0])
        count = min(max_knots, int(math.ceil(length / spacing))) + 1
        knots = np.linspace(s0, s1, count)
        if len(extra):
            knots = np.unique(np.concatenate([knots, extra]))
        return knots

    def interpolate(self, s_query: np.ndarray, lo: int, hi: int):
        """Tool positions (k, 3) and rotations (k, 3, 3) at path parameters ``s_query``
        (k,) within samples lo..hi-1 (positions linearly, rotations along the geodesic)."""
        if hi - lo == 1:
            return self.positions[lo:hi].repeat(len(s_query), 0), self.rotations[lo:hi].repeat(len(s_query), 0)
        idx, t = bracket(self.s[lo:hi], s_query)
        a, b = lo + idx, lo + idx + 1
        pos = self.positions[a] + t[:, None] * (self.positions[b] - self.positions[a])
        if self.five_axis:
            rot = _geodesic_axes_frames(self.rotations[a], self.rotations[b], t)
        else:
            ra, rb = Rotation.from_matrix(self.rotations[a]), Rotation.from_matrix(self.rotations[b])
            rot = (ra * Rotation.from_rotvec((ra.inv() * rb).as_rotvec() * t[:, None])).as_matrix()
        return pos, rot

    def interpolate_pinned(self, lo: int, hi: int, s_query: np.ndarray) -> np.ndarray | None:
        """The file's torsion (k,) at path parameters ``s_query`` within samples lo..hi-1,
        NaN where either neighbouring sample leaves it free; None for six-axis input."""
        if self.pinned is None:
            return None
        pins = self.pinned[lo:hi]
        if all(np.isnan(pins[a:b]).all() for a, b in store.chunks(0, hi - lo)):
            return np.full(len(s_query), np.nan)
        idx, t = bracket(self.s[lo:hi], s_query)
        nxt = np.minimum(idx + 1, hi - lo - 1)
        return pins[idx] + t * (pins[nxt] - pins[idx])     # NaN where either is free

    def platform_poses(self, positions, rotations, tau) -> np.ndarray:
        """Platform poses (k, 6) for tool positions (k, 3), zero-torsion tool rotations
        (k, 3, 3) and tool torsion tau ((k,) rad; five-axis only, else ignored); with
        tau (k, p), the poses (k, p, 6) at each knot's p torsions, in one batch.

        The platform's rotation ``W R Rz(tau) P^T`` (W the workpiece's, R the tool's, P the
        tool's in the platform; t_i the columns of W R, b_i the rows of P^T) is
        ``cos(tau) (t0 b0 + t1 b1) + sin(tau) (t1 b0 - t0 b1) + t2 b2`` (outer products),
        and its origin the TCP less that rotation times P's offset: no product of 4 x 4
        transforms per torsion."""
        tau = np.asarray(tau, dtype=float)
        extra = (slice(None),) + (None,) * (tau.ndim - 1) + (Ellipsis,)
        workpiece, tool = self.machine.workpiece_in_base, self.machine.tool_in_platform
        turned = workpiece[:3, :3] @ rotations                          # (k, 3, 3)
        back = tool[:3, :3].T
        if self.five_axis:
            c, s = np.cos(tau)[..., None, None], np.sin(tau)[..., None, None]
            t0, t1, t2 = (turned[:, :, i, None] for i in range(3))     # columns of W R, (k, 3, 1)
            b0, b1, b2 = back                                              # rows of P^T
            rot = (c * (t0 * b0 + t1 * b1)[extra] + s * (t1 * b0 - t0 * b1)[extra]
                   + (t2 * b2)[extra])
        else:
            rot = np.broadcast_to((turned @ back)[extra], tau.shape + (3, 3))
        tcp = positions @ workpiece[:3, :3].T + workpiece[:3, 3]
        origin = tcp[extra] - rot @ tool[:3, 3]
        return frame_to_poses(origin, rot)

    def sample_poses(self, a: int, b: int, tau) -> np.ndarray:
        """Platform poses (b - a, 6) of samples a..b-1 at torsions tau ((b - a,) rad)."""
        return self.platform_poses(self.positions[a:b], self.rotations[a:b], tau)


def bracket(s, query):
    """For path parameters ``query`` (k,) along non-decreasing samples s (n,): the index
    j (k,) of the sample interval each falls in (0 <= j <= n - 2; 0 when n < 2) and the
    share t (k,) of the way through it, clipped to 0..1 (0 on an empty interval)."""
    j = np.clip(np.searchsorted(s, query, side="right") - 1, 0, max(len(s) - 2, 0))
    if len(s) < 2:
        return j, np.zeros(len(query))
    span = s[j + 1] - s[j]
    return j, np.clip(np.where(span > 0, (query - s[j]) / np.where(span > 0, span, 1.0), 0.0), 0.0, 1.0)


def _geodesic_axes_frames(ra, rb, t):
    """Untwisted tool frames whose axes follow the great circle from ra[:, :, 2] to rb[:, :, 2]."""
    za, zb = ra[:, :, 2], rb[:, :, 2]
    cos_w = np.clip(np.einsum("ni,ni->n", za, zb), -1.0, 1.0)
    omega = np.arccos(cos_w)
    sin_w = np.sin(omega)
    small = sin_w < 1e-12
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / np.where(small, 1.0, sin_w))
    wb = np.where(small, t, np.sin(t * omega) / np.where(small, 1.0, sin_w))
    axis = wa[:, None] * za + wb[:, None] * zb
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    return untwisted_frames(axis)


def untwisted_frames(axes):
    """Tool frames Rz(phi) Ry(theta) Rz(-phi) (torsion 0) of unit axes (k, 3), (k, 3, 3)."""
    theta, phi = axis_to_tilt_azimuth(axes)
    return zyz_to_matrix(phi, theta, -phi)
