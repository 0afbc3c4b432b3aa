import numpy as np
import pytest

from pmcam.machine.frames import (axis_to_tilt_azimuth, invert_transforms, matrix_to_zyz,
                          poses_to_transforms, rotation_about_axis, torsion,
                          transforms_to_poses, wrap_angle, zyz_to_matrix)

from conftest import random_poses


def test_zyz_matrix_matches_spec_entries():
    phi, theta, psi = 0.3, 0.7, -1.1
    rz = lambda a: np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = lambda a: np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    np.testing.assert_allclose(zyz_to_matrix(phi, theta, psi), rz(phi) @ ry(theta) @ rz(psi),
                               atol=1e-15)


def test_zyz_round_trip_and_batch_shapes():
    poses = random_poses(200, seed=1)
    rot = zyz_to_matrix(poses[:, 3], poses[:, 4], poses[:, 5])
    assert rot.shape == (200, 3, 3)
    back = zyz_to_matrix(*matrix_to_zyz(rot))
    np.testing.assert_allclose(back, rot, atol=1e-13)
    one = zyz_to_matrix(np.array([0.1]), np.array([0.2]), np.array([0.3]))
    assert one.shape == (1, 3, 3)


def test_level_rotation_keeps_torsion():
    rot = zyz_to_matrix(0.4, 0.0, 0.5)
    phi, theta, psi = matrix_to_zyz(rot)
    assert theta == pytest.approx(0.0)
    assert torsion(phi, psi) == pytest.approx(0.9)


@pytest.mark.parametrize("angle, wrapped", [(np.pi, np.pi), (-np.pi, np.pi), (3 * np.pi / 2, -np.pi / 2),
                                            (0.25, 0.25), (-7.0, -7.0 + 2 * np.pi)])
def test_wrap_angle(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped)


def test_transform_inverse_and_pose_round_trip():
    poses = random_poses(50, seed=2)
    t = poses_to_transforms(poses)
    np.testing.assert_allclose(t @ invert_transforms(t), np.broadcast_to(np.eye(4), t.shape), atol=1e-13)
    np.testing.assert_allclose(poses_to_transforms(transforms_to_poses(t)), t, atol=1e-13)


def test_rotation_about_axis_is_rodrigues():
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    rot = rotation_about_axis(axis, 0.8)
    np.testing.assert_allclose(rot @ axis, axis, atol=1e-15)
    np.testing.assert_allclose(np.trace(rot), 1 + 2 * np.cos(0.8))


def test_axis_to_tilt_azimuth_inverts_third_column():
    poses = random_poses(30, seed=4, tilt=(0.05, 1.0))
    axes = zyz_to_matrix(poses[:, 3], poses[:, 4], poses[:, 5])[:, :, 2]
    theta, phi = axis_to_tilt_azimuth(axes)
    np.testing.assert_allclose(theta, poses[:, 4], atol=1e-12)
    np.testing.assert_allclose(np.cos(phi - poses[:, 3]), 1.0, atol=1e-12)


def test_interpolate_pose_follows_the_geodesic_across_the_wrap():
    from pmcam.machine.frames import interpolate_pose
    a = np.array([0.0, 0.0, 2.0, np.radians(170), 0.5, np.radians(-170)])
    b = np.array([0.2, 0.0, 2.0, np.radians(-170), 0.5, np.radians(170)])
    mid = interpolate_pose(a, b, 0.5)
    np.testing.assert_allclose(mid[:3], [0.1, 0.0, 2.0])
    ra, rb, rm = (zyz_to_matrix(*p[3:]) for p in (a, b, mid))
    # halfway: equal rotation angles from both ends, each half of the whole turn
    angle = lambda r1, r2: np.arccos(np.clip((np.trace(r1.T @ r2) - 1) / 2, -1, 1))
    assert angle(ra, rm) == pytest.approx(angle(rm, rb), abs=1e-12)
    assert angle(ra, rm) == pytest.approx(angle(ra, rb) / 2, abs=1e-12)
    np.testing.assert_allclose(interpolate_pose(a, b, 0.0), a, atol=1e-12)
