import math

import numpy as np
import pytest

from pmcam.machine.constraints import CONSTRAINTS, CONSTRAINT_INDEX, evaluate_constraints
from pmcam.machine.kinematics import inverse_kinematics, passive_joint_angles
from pmcam.machine.model import Machine

from conftest import random_poses

HOME = np.array([[0.0, 0.0, 2.0, 0.0, 0.0, 0.0]])


def machine(text=""):
    return Machine.from_toml_text(text)


def names(violations):
    return [v["constraint"] for v in violations]


def test_worst_margin_agrees_with_every_single_margin(seed):
    poses = random_poses(500, seed=3)
    result = evaluate_constraints(seed, poses, np.radians(np.arange(0, 360, 30.0)))
    every = np.all(result.normalised >= 0, axis=-1)
    np.testing.assert_array_equal(result.feasible, every)
    assert 0.05 < every.mean() < 0.9
    finite = np.isfinite(result.worst)
    np.testing.assert_allclose(result.worst[finite & (result.worst > -1)],
                               result.normalised.min(axis=-1)[finite & (result.worst > -1)])


def test_stroke_violation_names_actuator_value_and_limit():
    m = machine("[actuators]\nstroke_max = [2.5, 2.5, 2.0, 2.5, 3.5, 2.0, 2.0]\n")
    pose = np.array([[0.0, 0.0, 2.0, 0.0, np.radians(30), np.radians(-45)]])
    result = evaluate_constraints(m, pose, [0.0])
    l3 = inverse_kinematics(m.geometry, pose, [0.0]).actuators[0, 0, 2]
    assert l3 > 2.0
    found = [v for v in result.violations(0, 0) if v["constraint"] == "stroke_max_L3"]
    assert found == [{"constraint": "stroke_max_L3", "value": pytest.approx(l3), "limit": 2.0}]
    k = CONSTRAINT_INDEX["stroke_max_L3"]
    assert result.margins[0, 0, k] == pytest.approx(2.0 - l3)


def test_tilt_and_torsion_limits(seed):
    pose = np.array([[0.0, 0.0, 2.0, np.radians(50), np.radians(70), np.radians(30)]])
    result = evaluate_constraints(seed, pose, [0.0])
    by_name = {v["constraint"]: v for v in result.violations(0, 0)}
    assert by_name["tilt"]["value"] == pytest.approx(70.0) and by_name["tilt"]["limit"] == 60.0
    assert by_name["torsion"]["value"] == pytest.approx(80.0)


def test_unreachable_pose_fails_on_reach_and_ranks_below_reachable(seed):
    far = np.array([[0.0, 0.0, 3.0, 0.0, 0.5, 0.5], [0.0, 0.0, 3.5, 0.0, 0.5, 0.5]])
    result = evaluate_constraints(seed, far, [0.0])
    v = result.violations(0, 0)
    assert v[0] == {"constraint": "real_L6L7", "value": pytest.approx(3.0 - 0.5 * np.cos(0.5)),
                    "limit": 2.0}
    assert "kappa_v" not in names(v)                 # undefined without a real solution
    assert result.worst[1, 0] < result.worst[0, 0] < -1


def test_home_pose_fails_only_on_singularity(seed):
    result = evaluate_constraints(seed, HOME, np.radians(np.arange(0, 360, 45.0)))
    for j in range(8):
        failing = set(names(result.violations(0, j)))
        assert {"sigma_min_ja", "kappa_v", "kappa_w"} <= failing
        assert failing <= {"sigma_min_ja", "kappa_v", "kappa_w", "stroke_min_L6", "stroke_max_L6",
                            "stroke_min_L7", "stroke_max_L7"}


def test_passive_limit_matches_the_link_angle():
    pose = np.array([[0.1, -0.1, 2.0, 0.2, np.radians(35), np.radians(-40)]])
    solution = inverse_kinematics(machine().geometry, pose, [0.3])
    base, plat = passive_joint_angles(solution)
    angle = math.degrees(plat[0, 0, 0])
    tight = machine(f"[passive_joints]\nmax_angle_deg = {angle - 0.01}\n")
    loose = machine(f"[passive_joints]\nmax_angle_deg = {angle + 0.01}\n")
    assert "passive_platform_limb1" in names(evaluate_constraints(tight, pose, [0.3]).violations(0, 0))
    assert "passive_platform_limb1" not in names(evaluate_constraints(loose, pose, [0.3]).violations(0, 0))


@pytest.mark.parametrize("key, looser", [
    ("singularity.kappa_v_min", 0.05), ("singularity.sigma_min_ja_min", 0.02),
    ("orientation.tilt_max_deg", 80.0), ("passive_joints.max_angle_deg", 120.0),
], ids=lambda x: str(x))
def test_relaxing_a_threshold_never_shrinks_the_feasible_set(seed, key, looser):
    section, name = key.split(".")
    relaxed = machine(f"[{section}]\n{name} = {looser}\n")
    poses = random_poses(400, seed=8, tilt=(0, 1.4))
    alphas = np.radians(np.arange(0, 360, 20.0))
    before = evaluate_constraints(seed, poses, alphas).feasible
    after = evaluate_constraints(relaxed, poses, alphas).feasible
    assert np.all(after[before])
    assert after.sum() > before.sum()


def test_every_constraint_has_a_unique_name():
    assert len({c.name for c in CONSTRAINTS}) == len(CONSTRAINTS) == 39


def test_a_pose_at_the_torsion_and_tilt_limits_holds_them(seed):
    """A torsion or tilt set exactly at its limit holds it, however the ZYZ angles that
    carry it round off (phi + psi came out 1e-14 deg beyond the limit on some rows, and
    states at the limit failed)."""
    from pmcam.machine.constraints import alpha_free_values, normalised_free, ALPHA_FREE
    rng = np.random.default_rng(3)
    phi = rng.uniform(-math.pi, math.pi, 2000)
    for sign in (1.0, -1.0):
        poses = np.column_stack([np.zeros(2000), np.zeros(2000), np.full(2000, 1.95), phi,
                                 np.full(2000, seed.tilt_max), sign * seed.torsion_max - phi])
        norm = normalised_free(seed, alpha_free_values(seed, poses))
        for name in ("tilt", "torsion"):
            column = list(ALPHA_FREE).index(CONSTRAINT_INDEX[name])
            assert np.all(norm[:, column] >= 0.0)
            assert np.all(norm[:, column] < 1e-9)
