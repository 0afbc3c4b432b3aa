"""Rotations and rigid frames: ZYZ Euler angles, tilt and torsion, frame chains.

Conventions (docs/model.md, "Pose and orientation"):

- A pose is ``(x, y, z, phi, theta, psi)``: the platform origin O' in the base frame
  (machine length unit) and the orientation ``R = Rz(phi) Ry(theta) Rz(psi)`` (rad).
- Tilt is ``theta``; torsion is ``tau = phi + psi`` wrapped to (-pi, pi].
- The tool axis is the third column of R.
- A rigid transform is a ``(..., 4, 4)`` homogeneous matrix ``T_a_in_b`` that maps
  coordinates in frame a to coordinates in frame b.

Every function takes any leading batch dimensions and returns batch shapes.
"""

from __future__ import annotations

import numpy as np


def wrap_angle(angle):
    """Wrap angles (rad, any shape) to (-pi, pi]."""
    angle = np.asarray(angle, dtype=float)
    wrapped = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def zyz_to_matrix(phi, theta, psi):
    """Rotation matrices ``Rz(phi) Ry(theta) Rz(psi)``.

    phi, theta, psi : arrays of one broadcast shape ``S``, rad.
    Returns ``(*S, 3, 3)``.
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi, theta, psi)))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    out = np.empty(phi.shape + (3, 3))
    out[..., 0, 0] = cf * ct * cp - sf * sp
    out[..., 0, 1] = -cf * ct * sp - sf * cp
    out[..., 0, 2] = cf * st
    out[..., 1, 0] = sf * ct * cp + cf * sp
    out[..., 1, 1] = -sf * ct * sp + cf * cp
    out[..., 1, 2] = sf * st
    out[..., 2, 0] = -st * cp
    out[..., 2, 1] = st * sp
    out[..., 2, 2] = ct
    return out


def matrix_to_zyz(rotation):
    """ZYZ Euler angles ``(phi, theta, psi)`` of rotation matrices ``(..., 3, 3)``, rad.

    theta is in [0, pi]. Where theta is 0 (or pi) only phi + psi (or phi - psi) is
    defined; phi is then set to 0 and psi carries the whole torsion.
    Returns three arrays of shape ``(...)``.
    """
    rotation = np.asarray(rotation, dtype=float)
    r02, r12, r22 = rotation[..., 0, 2], rotation[..., 1, 2], rotation[..., 2, 2]
    r20, r21 = rotation[..., 2, 0], rotation[..., 2, 1]
    st = np.hypot(r02, r12)
    theta = np.arctan2(st, r22)
    regular = st > 1e-12
    phi = np.where(regular, np.arctan2(r12, r02), 0.0)
    psi_regular = np.arctan2(r21, -r20)
    # theta = 0: R = Rz(phi + psi); theta = pi: R = Rz(phi) Ry(pi) Rz(psi) -> [-c(phi-psi) ...]
    psi_level = np.where(r22 > 0, np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0]),
                         np.arctan2(rotation[..., 1, 0], -rotation[..., 0, 0]))
    psi = np.where(regular, psi_regular, psi_level)
    return phi, theta, psi


def torsion(phi, psi):
    """Torsion ``tau = phi + psi`` wrapped to (-pi, pi], rad, any broadcast shape."""
    return wrap_angle(np.asarray(phi) + np.asarray(psi))


def poses_to_transforms(poses):
    """Homogeneous transforms of poses.

    poses : (..., 6) array ``(x, y, z, phi, theta, psi)``, length unit and rad.
    Returns ``(..., 4, 4)``: the moving frame in the reference frame.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.shape[-1] != 6:
        raise ValueError(f"poses must have shape (..., 6), got {poses.shape}")
    out = np.zeros(poses.shape[:-1] + (4, 4))
    out[..., :3, :3] = zyz_to_matrix(poses[..., 3], poses[..., 4], poses[..., 5])
    out[..., :3, 3] = poses[..., :3]
    out[..., 3, 3] = 1.0
    return out


def transforms_to_poses(transforms):
    """Inverse of :func:`poses_to_transforms`: ``(..., 4, 4)`` to ``(..., 6)``, rad."""
    transforms = np.asarray(transforms, dtype=float)
    return frame_to_poses(transforms[..., :3, 3], transforms[..., :3, :3])


def frame_to_poses(origin, rotation):
    """Poses ``(..., 6)`` of frames given by their origins ``(..., 3)`` and rotation
    matrices ``(..., 3, 3)``, rad."""
    phi, theta, psi = matrix_to_zyz(rotation)
    return np.concatenate([np.asarray(origin, dtype=float), np.stack([phi, theta, psi], axis=-1)], axis=-1)


def invert_transforms(transforms):
    """Inverse rigid transforms, ``(..., 4, 4)``."""
    transforms = np.asarray(transforms, dtype=float)
    rot_t = np.swapaxes(transforms[..., :3, :3], -1, -2)
    out = np.zeros_like(transforms)
    out[..., :3, :3] = rot_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, transforms[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def axis_to_tilt_azimuth(axes):
    """Tilt and azimuth of unit axis vectors ``(..., 3)``: ``theta = acos(k_z)``,
    ``phi = atan2(k_y, k_x)`` (docs/model.md, five-axis input), rad.
    A vertical axis has azimuth 0."""
    axes = np.asarray(axes, dtype=float)
    theta = np.arccos(np.clip(axes[..., 2], -1.0, 1.0))
    phi = np.where(np.hypot(axes[..., 0], axes[..., 1]) > 1e-15,
                   np.arctan2(axes[..., 1], axes[..., 0]), 0.0)
    return theta, phi


def rotation_about_axis(axes, angles):
    """Rotation matrices ``(..., 3, 3)`` by ``angles`` (rad) about unit ``axes`` (..., 3)
    (Rodrigues' formula)."""
    axes = np.asarray(axes, dtype=float)
    angles = np.asarray(angles, dtype=float)
    c, s = np.cos(angles)[..., None, None], np.sin(angles)[..., None, None]
    kx, ky, kz = axes[..., 0], axes[..., 1], axes[..., 2]
    cross = np.zeros(np.broadcast_shapes(axes.shape[:-1], angles.shape) + (3, 3))
    cross[..., 0, 1], cross[..., 0, 2] = -kz, ky
    cross[..., 1, 0], cross[..., 1, 2] = kz, -kx
    cross[..., 2, 0], cross[..., 2, 1] = -ky, kx
    outer = axes[..., :, None] * axes[..., None, :]
    return c * np.eye(3) + s * cross + (1.0 - c) * outer


def interpolate_pose(start, end, u: float) -> np.ndarray:
    """The pose (6,) a share ``u`` of the way from pose ``start`` to ``end`` (6,): position
    linearly, orientation along the rotation's geodesic (never by averaging Euler angles,
    which breaks where an angle wraps)."""
    from scipy.spatial.transform import Rotation, Slerp
    a, b = poses_to_transforms(np.asarray(start, dtype=float)), poses_to_transforms(np.asarray(end, dtype=float))
    rot = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a[:3, :3], b[:3, :3]])))([u]).as_matrix()[0]
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = (1.0 - u) * a[:3, 3] + u * b[:3, 3]
    return transforms_to_poses(out)
