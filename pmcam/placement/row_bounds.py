"""Bounds on the rows a placement of the part can hold, cheap enough to count on every row
at every evaluation of the placement search (:mod:`pmcam.placement.search`): the rows whose tool
orientation alone the tilt and torsion limits allow (:class:`OrientationBound`, in closed
form, no inverse kinematics) and the rows the alpha-free constraints allow at some torsion
(:func:`free_rows`, the peripheral limbs alone). Both are the resolution grid's own prune,
so no row outside them is feasible there. Frames: rotations (n, 3, 3) in the workpiece
frame; angles in rad.
"""

from __future__ import annotations

import numpy as np

from pmcam.machine.model import Machine
from pmcam.resolve import PathPoses, ResolutionSettings, StateSpace
from pmcam.resolve.grid import worst_of_free
from pmcam.resolve.settings import ANGLE_SLACK
from pmcam.toolpath import Toolpath


class OrientationBound:
    """The rows whose tool orientation alone the tilt and torsion limits allow, at some
    torsion of the sparse grid (the grid's own prune: no row outside it is feasible there),
    for any turn of the part, without inverse kinematics.

    ``rotations`` (n, 3, 3) are the rows' tool frames in the workpiece frame (untwisted for
    five-axis input, the file's for six-axis); the platform's rotation at tool torsion tau
    is ``R_part @ rotations @ Rz(tau) @ M^T`` (M the tool's rotation in the platform), its
    tilt and torsion read off in closed form (``frames``: tilt = theta, torsion = phi + psi).
    """

    def __init__(self, machine: Machine, rotations: np.ndarray, taus: np.ndarray):
        self.flat = np.asarray(rotations, dtype=float).reshape(-1, 9)     # (n, 9), row-major
        c, s = np.cos(taus), np.sin(taus)
        rz = np.zeros((len(taus), 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
        turns = rz @ machine.tool_in_platform[:3, :3].T      # (t, 3, 3)
        # r = B @ turns with B = R_part @ rotations: its entries the bound needs, each a
        # product of B's nine (flattened i * 3 + k) and a (9, t) column of turns:
        # cos(tilt) = r22, and the torsion's x = r00 + r11, y = r10 - r01
        t = len(taus)
        tilt, x, y = np.zeros((3, 9, t))
        tilt[6:9] = turns[:, :, 2].T
        x[0:3], x[3:6] = turns[:, :, 0].T, turns[:, :, 1].T
        y[3:6], y[0:3] = turns[:, :, 0].T, -turns[:, :, 1].T
        self.columns = np.concatenate([tilt, x, y], axis=1)      # (9, 3t)
        self.cos_tilt = np.cos(min(machine.tilt_max + ANGLE_SLACK, np.pi))
        self.cos_torsion = np.cos(min(machine.torsion_max + ANGLE_SLACK, np.pi))

    @classmethod
    def of(cls, machine: Machine, toolpath: Toolpath, settings: ResolutionSettings) -> "OrientationBound | None":
        """The bound for every row of ``toolpath`` on ``settings``' torsion grid; None where
        the file pins some torsion (five-axis input with a torsion column)."""
        path = PathPoses(machine, toolpath)
        if path.pinned is not None and not np.isnan(path.pinned[:]).all():
            return None
        space = StateSpace(machine, path, settings)
        return cls(machine, path.rotations[:], space.taus)

    def allowed(self, part_rotation: np.ndarray, rows=slice(None)) -> np.ndarray:
        """(len(rows),) True where some torsion keeps the tilt and torsion limits with the
        part turned by ``part_rotation`` (3, 3)."""
        # B = R_part @ rotations, flattened: (n, 9) @ kron(R_part^T, I3)
        r = self.flat[rows] @ (np.kron(np.asarray(part_rotation).T, np.eye(3)) @ self.columns)
        cos_tilt, x, y = np.split(r, 3, axis=1)
        # tilt = arccos(r22); |torsion| = |atan2(y, x)| <= limit where x >= cos(limit) |(x, y)|
        c = self.cos_torsion
        if c >= 0.0:
            torsion_ok = (x >= 0.0) & (x * x * (1.0 - c * c) >= c * c * y * y)
        else:
            torsion_ok = (x >= 0.0) | (x * x * (1.0 - c * c) <= c * c * y * y)
        return ((cos_tilt >= self.cos_tilt) & torsion_ok).any(axis=1)


def free_rows(machine: Machine, toolpath: Toolpath, settings: ResolutionSettings) -> np.ndarray:
    """(n,) True where some torsion of the grid keeps the tilt and torsion limits and every
    alpha-free constraint (the grid's prune before it evaluates states in full: the
    peripheral limbs alone, no centre limb and no dexterity); a bound on the rows feasible."""
    path = PathPoses(machine, toolpath)
    space = StateSpace(machine, path, settings)
    poses, keep = space.limited_poses(path.positions[:], path.rotations[:],
                                      None if path.pinned is None else path.pinned[:], space.taus)
    kk, jj = np.nonzero(keep)
    ok = np.zeros(keep.shape, dtype=bool)
    ok[kk, jj] = worst_of_free(machine, poses[kk, jj]) >= 0
    return ok.any(axis=1)
