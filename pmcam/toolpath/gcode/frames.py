"""Tilted working planes and datum shifts (3+2 work): the frame a program's X Y Z are in,
within the workpiece frame.

A frame is a rotation R (3, 3) and an origin o (3,) in the workpiece frame, file units: a
programmed point p is the workpiece point ``o + R p`` and the tool, once the plane is
tilted, points along ``R z`` (the plane's normal), as every 3+2 post has it. The frames of
each dialect, with the conventions used (R(u, q): active right-handed rotation, degrees):

- Fanuc ``G68.2 X Y Z I J K``: origin (X, Y, Z), Euler angles ZXZ, R = Rz(I) Rx(J) Rz(K);
  ``G69`` cancels (``G53.1`` turns the tool to the plane: it is the default here);
- Sinumerik ``TRANS``/``ROT`` set the programmable frame (each clears the other's part),
  ``ATRANS``/``AROT`` add to it in the frame as it stands; rotations of one block turn about
  Z, then Y, then X of the turning frame (RPY, the control's default), R = Rz Ry Rx;
  ``CYCLE800(_FR, _TC, _ST, _MODE, _X0, _Y0, _Z0, _A, _B, _C, _X1, _Y1, _Z1, ...)``: the shift
  (_X0.._Z0), the rotation, then the shift (_X1.._Z1) in the turned frame; ``_MODE`` bits 7-6
  choose axis by axis (00: the sequence in bits 5-0, two bits an axis, 01 X, 10 Y, 11 Z, the
  first rotation in bits 1-0 and its angle _A, the second's _B, the third's _C, each about the
  frame the rotations before it turned, as Autodesk's posts write 27 with C, B, A and 57 with
  A, B, C) or solid angles (01: Rz(_A) Ry(_B)); ``CYCLE800()`` resets;
- Heidenhain ``PLANE SPATIAL SPA SPB SPC``: R = Rz(SPC) Ry(SPB) Rx(SPA) about the datum;
  ``PLANE EULER EULPR EULNU EULROT``: R = Rz(PR) Rx(NU) Rz(ROT); ``PLANE VECTOR BX.. NZ``: x' along
  the base vector, z' along the normal; ``PLANE RESET``; ``CYCL DEF 19`` angles as spatial
  angles; ``CYCL DEF 7`` datum shift (the origin, in the untilted frame).

Where a control's documentation left a convention open, it is the one stated here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def rotation(axis: str, degrees: float) -> np.ndarray:
    """The active rotation (3, 3) about X, Y or Z by ``degrees``."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotations(*turns) -> np.ndarray:
    """The product R(a1, q1) R(a2, q2) .. of (axis, degrees) pairs."""
    out = np.eye(3)
    for axis, degrees in turns:
        out = out @ rotation(axis, degrees)
    return out


@dataclass
class Frame:
    """Where programmed X Y Z are: the shift (a datum shift, the Heidenhain ``CYCL DEF 7``)
    and within it the tilt (R, its own origin), in file units (module docstring)."""
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def tilted(self) -> bool:
        return not np.allclose(self.rotation, np.eye(3), atol=1e-12)

    @property
    def identity(self) -> bool:
        return not self.tilted and not self.shift.any() and not self.origin.any()

    def to_workpiece(self, point) -> np.ndarray:
        return self.shift + self.origin + self.rotation @ np.asarray(point, dtype=float)

    def to_program(self, point) -> np.ndarray:
        return self.rotation.T @ (np.asarray(point, dtype=float) - self.shift - self.origin)

    def copy(self) -> "Frame":
        return Frame(self.shift.copy(), self.rotation.copy(), self.origin.copy())

    def without_tilt(self) -> "Frame":
        """The frame with its tilt reset (the datum shift kept)."""
        out = self.copy()
        out.reset_tilt()
        return out

    def normal(self) -> tuple:
        return tuple(float(c) for c in self.rotation[:, 2])

    # --- the operations of the dialects
    def set_tilt(self, rotation_matrix, origin=(0.0, 0.0, 0.0)) -> None:
        self.rotation, self.origin = np.asarray(rotation_matrix, dtype=float), np.asarray(origin, dtype=float)

    def add_tilt(self, rotation_matrix=None, translation=(0.0, 0.0, 0.0)) -> None:
        """Shift by ``translation`` in the frame as it stands, then turn by ``rotation_matrix``."""
        self.origin = self.origin + self.rotation @ np.asarray(translation, dtype=float)
        if rotation_matrix is not None:
            self.rotation = self.rotation @ np.asarray(rotation_matrix, dtype=float)

    def reset_tilt(self) -> None:
        self.rotation, self.origin = np.eye(3), np.zeros(3)


def rpy(x: float, y: float, z: float) -> np.ndarray:
    """Sinumerik's rotations of one block: about Z, then Y, then X of the turning frame."""
    return rotations(("Z", z), ("Y", y), ("X", x))


def fanuc_g68_2(i: float, j: float, k: float) -> np.ndarray:
    return rotations(("Z", i), ("X", j), ("Z", k))


def heidenhain_spatial(a: float, b: float, c: float) -> np.ndarray:
    return rotations(("Z", c), ("Y", b), ("X", a))


def heidenhain_euler(precession: float, nutation: float, rot: float) -> np.ndarray:
    return rotations(("Z", precession), ("X", nutation), ("Z", rot))


def from_vectors(base, normal) -> np.ndarray | None:
    """x' along ``base`` made normal to ``normal``, z' along ``normal``; None if degenerate."""
    n = np.asarray(normal, dtype=float)
    b = np.asarray(base, dtype=float)
    if np.linalg.norm(n) < 1e-12:
        return None
    n = n / np.linalg.norm(n)
    b = b - (b @ n) * n
    if np.linalg.norm(b) < 1e-12:
        return None
    b = b / np.linalg.norm(b)
    return np.column_stack([b, np.cross(n, b), n])


def cycle800_rotation(mode: int, a: float, b: float, c: float) -> np.ndarray | None:
    """CYCLE800's rotation for ``_MODE`` (module docstring), or None for a mode not read."""
    kind = (mode >> 6) & 3
    if kind == 0:
        turns = []
        for slot, angle in enumerate((a, b, c)):
            code = (mode >> (2 * slot)) & 3
            if code:
                turns.append(("XYZ"[code - 1], angle))
        return rotations(*turns)
    if kind == 1:
        return rotations(("Z", a), ("Y", b))
    return None
