"""A placement of the part on the machine: six numbers q = (cx, cy, cz, yaw, tx, ty), the
box ``pmcam setup`` searches them in, and the workpiece frame they give.

The bounding-box centre c of the toolpath's cut rows (workpiece frame) goes to (cx, cy, cz)
in the base frame, the part first tilted by the rotation vector (tx, ty, 0) (deg; its length
clipped to the machine's ``setup.tilt_max_deg``), then turned by ``yaw`` (deg) about the
base z axis: ``workpiece_in_base = T(cx, cy, cz) Rz(yaw) R(tx, ty) T(-c)`` (4, 4). Lengths in
the machine unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmcam.machine.model import Machine
from pmcam.toolpath import Toolpath


@dataclass(frozen=True)
class Bounds:
    """The search box of q = (cx, cy, cz, yaw, tx, ty): ``low`` and ``high`` (6,); ``tilt_max``
    (deg) bounds the length of (tx, ty)."""
    low: np.ndarray
    high: np.ndarray
    tilt_max: float

    @classmethod
    def of(cls, machine: Machine, centre_x=None, centre_y=None, centre_z=None, yaw=None, tilt_max=None) -> "Bounds":
        """The machine file's bounds, each narrowed where given ((min, max), or a tilt in deg)."""
        b = machine.setup
        low = np.array([*b.centre_min, b.yaw_deg[0], 0.0, 0.0])
        high = np.array([*b.centre_max, b.yaw_deg[1], 0.0, 0.0])
        for i, given in enumerate((centre_x, centre_y, centre_z, yaw)):
            if given is not None:
                low[i], high[i] = given
        tilt = b.tilt_max_deg if tilt_max is None else float(tilt_max)
        low[4:], high[4:] = 0.0 - tilt, tilt       # (0.0 - 0.0 is 0.0, where -0.0 would print as -0)
        return cls(low, high, tilt)


def rotation_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def tilt_rotation(tx: float, ty: float, tilt_max: float) -> np.ndarray:
    """Rotation by the vector (tx, ty, 0) deg, its length clipped to ``tilt_max``."""
    from scipy.spatial.transform import Rotation
    v = np.array([tx, ty, 0.0])
    length = float(np.linalg.norm(v))
    if length > tilt_max > 0:
        v *= tilt_max / length
    elif tilt_max <= 0:
        v[:] = 0.0
    return Rotation.from_rotvec(np.radians(v)).as_matrix()


def placement_transform(q, centre, tilt_max: float) -> np.ndarray:
    """workpiece_in_base (4, 4) of placement q (6,) for a part whose cut rows' bounding-box
    centre is ``centre`` (3,), workpiece frame."""
    q = np.asarray(q, dtype=float)
    out = np.eye(4)
    out[:3, :3] = rotation_z(q[3]) @ tilt_rotation(q[4], q[5], tilt_max)
    out[:3, 3] = q[:3] - out[:3, :3] @ np.asarray(centre, dtype=float)
    return out


def cut_rows(toolpath: Toolpath) -> np.ndarray:
    """Rows the tool cuts at (not the targets of rapid moves)."""
    return np.flatnonzero(~np.asarray(toolpath.rapid, dtype=bool))


def bounding_centre(toolpath: Toolpath, rows) -> np.ndarray:
    p = np.asarray(toolpath.positions)[rows]
    return (p.min(axis=0) + p.max(axis=0)) / 2
