import json
from pathlib import Path

import numpy as np
import pytest

from pmcam.machine.dexterity import dexterity_indices, reference_indices
from pmcam.errors import ForwardKinematicsError
from pmcam.machine.frames import matrix_to_zyz, rotation_about_axis, zyz_to_matrix
from pmcam.machine.kinematics import (forward_jacobian, forward_kinematics, inverse_kinematics,
                              jacobians, platform_geometry)
from pmcam.machine.model import Geometry
from pmcam.machine.constraints import evaluate_constraints

from conftest import random_poses

REFERENCE = json.loads((Path(__file__).parent / "kinematics_reference.json").read_text())
GEOMETRY = Geometry(**REFERENCE["machine"])


def case_pose(case):
    p = case["pose"]
    return np.array([[p["x"], p["y"], p["z"],
                      *np.radians([p["phi_deg"], p["theta_deg"], p["psi_deg"]])]])


def case_id(case):
    p = case["pose"]
    return (f"{p['x']},{p['y']},{p['z']},{p['phi_deg']},{p['theta_deg']},{p['psi_deg']}"
            f"@{case['alpha_deg']}")


INDEX_KEYS = {"sigma_min_Ja": "sigma_min_ja", "sigma_min_Jtheta": "sigma_min_jtheta",
              "det_Jtheta5": "det_jtheta5", "kappa_v": "kappa_v", "kappa_w": "kappa_w"}


@pytest.mark.parametrize("case", REFERENCE["cases"], ids=case_id)
def test_reference_values(case):
    pose, alpha = case_pose(case), np.radians([case["alpha_deg"]])
    solution = inverse_kinematics(GEOMETRY, pose, alpha)
    assert bool(solution.real[0]) is case["reachable"]
    if not case["reachable"]:
        return
    np.testing.assert_allclose(solution.actuators[0, 0], case["L"], atol=1e-9, rtol=0)
    for indices in (dexterity_indices(GEOMETRY, pose, alpha), reference_indices(GEOMETRY, pose, alpha)):
        for key, name in INDEX_KEYS.items():
            assert getattr(indices, name)[0, 0] == pytest.approx(case[key], abs=1e-9), name


def twist_step(poses, twist, h):
    """Poses moved by the twist (v, w) (base frame) for a time h."""
    rot = zyz_to_matrix(poses[:, 3], poses[:, 4], poses[:, 5])
    w = twist[:, 3:]
    angle = np.linalg.norm(w, axis=1) * h
    rot = rotation_about_axis(w / np.linalg.norm(w, axis=1)[:, None], angle) @ rot
    return np.column_stack([poses[:, :3] + h * twist[:, :3], *matrix_to_zyz(rot)])


def test_jacobians_match_finite_differences():
    poses = random_poses(300, seed=21, tilt=(0.2, 1.0))
    rng = np.random.default_rng(22)
    alphas = rng.uniform(-np.pi, np.pi, (300, 1))
    keep = inverse_kinematics(GEOMETRY, poses, alphas).real
    poses, alphas = poses[keep], alphas[keep]
    twist = rng.normal(size=(len(poses), 6))
    h = 1e-6
    plus = inverse_kinematics(GEOMETRY, twist_step(poses, twist, h), alphas).actuators[:, 0]
    minus = inverse_kinematics(GEOMETRY, twist_step(poses, twist, -h), alphas).actuators[:, 0]
    ldot = (plus - minus) / (2 * h)
    solution = inverse_kinematics(GEOMETRY, poses, alphas)
    ja, jtheta = jacobians(solution)
    lhs = np.einsum("nij,nj->ni", ja[:, 0], twist)
    rhs = np.einsum("nij,nj->ni", jtheta[:, 0], ldot)
    np.testing.assert_allclose(lhs, rhs, atol=1e-6, rtol=1e-5)
    # V = J Ldot where J_a is well conditioned.
    jac = forward_jacobian(solution)[:, 0]
    good = np.linalg.svd(ja[:, 0], compute_uv=False)[:, -1] > 0.05
    assert good.sum() > 50
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jac[good], ldot[good]), twist[good], atol=1e-5)


def test_batch_equals_loop(poses):
    alphas = np.radians(np.arange(-180, 180, 30.0))
    batch = inverse_kinematics(GEOMETRY, poses[:40], alphas)
    dex = dexterity_indices(GEOMETRY, poses[:40], alphas)
    for i in range(40):
        one = inverse_kinematics(GEOMETRY, poses[i:i + 1], alphas)
        np.testing.assert_array_equal(one.actuators[0], batch.actuators[i])
        dex_one = dexterity_indices(GEOMETRY, poses[i:i + 1], alphas, threads=1)
        for name in ("kappa_v", "kappa_w", "sigma_min_ja", "det_jtheta5", "sigma_min_jtheta"):
            np.testing.assert_allclose(getattr(dex_one, name)[0], getattr(dex, name)[i], atol=1e-14)


def test_per_pose_alpha_rows_equal_shared_grid(poses):
    alphas = np.radians([10.0, 100.0, -70.0])
    shared = inverse_kinematics(GEOMETRY, poses, alphas)
    rows = inverse_kinematics(GEOMETRY, poses, np.tile(alphas, (len(poses), 1)))
    np.testing.assert_array_equal(shared.actuators, rows.actuators)


@pytest.mark.parametrize("z", [1.9, 2.0, 2.2])
def test_level_centred_untwisted_pose_is_singular_for_every_alpha(z):
    pose = np.array([[0.0, 0.0, z, 0.0, 0.0, 0.0]])
    alphas = np.radians(np.arange(0.0, 360.0, 7.5))
    dex = dexterity_indices(GEOMETRY, pose, alphas)
    assert dex.real.all()
    np.testing.assert_array_equal(dex.kappa_v, 0.0)
    np.testing.assert_array_equal(dex.kappa_w, 0.0)
    assert np.all(dex.sigma_min_ja < 1e-12)
    ref = reference_indices(GEOMETRY, pose, alphas)
    np.testing.assert_array_equal(ref.kappa_v, 0.0)


def test_torsion_breaks_the_home_singularity():
    pose = np.array([[0.0, 0.0, 2.0, 0.0, 0.0, np.radians(30)]])
    dex = dexterity_indices(GEOMETRY, pose, np.radians(np.arange(0, 360, 30.0)))
    assert np.all(dex.sigma_min_ja > 1e-3)


def test_unreachable_pose_has_no_real_solution_and_zero_indices():
    pose = np.array([[0.0, 0.0, 3.0, 0.0, 0.3, 0.3]])          # Z_N6 > c
    solution = inverse_kinematics(GEOMETRY, pose, [0.0])
    assert not solution.real[0]
    assert np.isnan(solution.L6[0, 0])
    dex = dexterity_indices(GEOMETRY, pose, [0.0])
    assert dex.kappa_v[0, 0] == 0.0 and dex.sigma_min_ja[0, 0] == 0.0


def test_platform_geometry_pus_sliders_sit_below_their_joints(poses):
    platform = platform_geometry(GEOMETRY, poses)
    real = platform.real
    assert np.all(platform.fixed_links[real][:, [0, 1, 3], 2] >= 0)


def feasible_samples(seed, n=3000):
    from pmcam.machine.rest import load_machine
    machine = load_machine("seed")
    poses = random_poses(n, seed=seed, tilt=(0.2, np.pi / 3))
    alphas = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 1))
    ok = evaluate_constraints(machine, poses, alphas).feasible[:, 0]
    return poses[ok], alphas[ok]


def test_forward_of_inverse_is_identity():
    poses, alphas = feasible_samples(31)
    assert len(poses) > 100
    actuators = inverse_kinematics(GEOMETRY, poses, alphas).actuators[:, 0]
    start = poses + np.random.default_rng(32).normal(0, 0.01, poses.shape)
    fk = forward_kinematics(GEOMETRY, actuators, start).raise_on_failure()
    assert fk.iterations <= 8
    np.testing.assert_allclose(fk.poses[:, :3], poses[:, :3], atol=1e-9)
    np.testing.assert_allclose(zyz_to_matrix(*fk.poses[:, 3:].T), zyz_to_matrix(*poses[:, 3:].T), atol=1e-9)
    np.testing.assert_allclose(np.cos(fk.alphas - alphas[:, 0]), 1.0, atol=1e-12)


def test_forward_kinematics_warm_started_along_a_path():
    poses, alphas = feasible_samples(33)
    path = poses[0] + np.linspace(0, 1, 50)[:, None] * np.array([0.02, -0.01, 0.01, 0, 0.02, 0.0])
    actuators = inverse_kinematics(GEOMETRY, path, alphas[0]).actuators[:, 0]
    previous = path[0]
    for k in range(len(path)):
        fk = forward_kinematics(GEOMETRY, actuators[k:k + 1], previous).raise_on_failure()
        assert fk.iterations <= 5
        previous = fk.poses[0]
        np.testing.assert_allclose(previous[:3], path[k, :3], atol=1e-9)


def test_forward_kinematics_reports_values_that_admit_no_pose():
    poses, alphas = feasible_samples(34, n=500)
    actuators = inverse_kinematics(GEOMETRY, poses[:3], alphas[:3]).actuators[:, 0]
    actuators[:, 2] += 10.0                 # an SPU strut far longer than any pose allows
    fk = forward_kinematics(GEOMETRY, actuators, poses[:3])
    assert not fk.converged.any()
    with pytest.raises(ForwardKinematicsError, match=r"forward kinematics failed at sample\(s\) 0, 1, 2: "):
        fk.raise_on_failure()
