import numpy as np
import pytest

from pmcam.machine.dexterity import dexterity_indices, reference_indices

from conftest import random_poses


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_indices_equal_reference(seed, seed_machine=None):
    from pmcam.machine.model import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    poses = random_poses(300, seed=seed)
    # Singular cases on purpose: level, centred, untwisted poses.
    poses[:10] = [[0.0, 0.0, 2.0 + 0.02 * k, 0.0, 0.0, 0.0] for k in range(10)]
    alphas = np.radians(np.arange(0.0, 360.0, 15.0))
    fast = dexterity_indices(g, poses, alphas)
    ref = reference_indices(g, poses, alphas)
    np.testing.assert_array_equal(fast.real, ref.real)
    for name in ("det_jtheta5", "sigma_min_jtheta", "sigma_min_ja", "kappa_v", "kappa_w", "det_ja"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), atol=1e-9, rtol=0,
                                   err_msg=name)
    assert np.all(fast.kappa_v[:10] == 0) and np.all(fast.singular[:10])


def test_threads_and_blocks_do_not_change_values():
    from pmcam.machine.model import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    poses = random_poses(700, seed=9)
    alphas = np.radians(np.arange(0.0, 360.0, 20.0))
    a = dexterity_indices(g, poses, alphas, threads=1, block=10_000)
    b = dexterity_indices(g, poses, alphas, threads=2, block=37)
    for name in ("sigma_min_ja", "kappa_v", "kappa_w", "det_ja"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_the_normalised_determinant_is_that_of_j_a_and_its_sign_is_the_working_mode(seed):
    """det_ja = det(J_a D) / prod |rows of J_a D|, D scaling the moment columns by 1/r (a
    loop of numpy determinants); at the rest
    configuration of seed it is positive (det(J_a) = +0.79 there), and it is scale-free:
    the same on seed-dm (the same machine in decimetres)."""
    from pmcam.machine.kinematics import inverse_kinematics, jacobians
    from pmcam.machine.model import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    poses = random_poses(50, seed=5)
    alphas = np.radians([-170.0, -36.0, 10.0, 95.0])
    dex = dexterity_indices(g, poses, alphas)
    ja, _ = jacobians(inverse_kinematics(g, poses, alphas))
    for i in range(len(poses)):
        for j in range(len(alphas)):
            if dex.real[i]:
                scaled = ja[i, j] * [1, 1, 1, 1 / g.r, 1 / g.r, 1 / g.r]
                expected = np.linalg.det(scaled) / np.prod(np.linalg.norm(scaled, axis=1))
                assert dex.det_ja[i, j] == pytest.approx(expected, abs=1e-10)
    rest = dexterity_indices(g, seed.rest_pose[None, :], [seed.rest_alpha])
    assert rest.det_ja[0, 0] > 0
    ja_rest, _ = jacobians(inverse_kinematics(g, seed.rest_pose[None, :], [seed.rest_alpha]))
    assert np.linalg.det(ja_rest[0, 0]) == pytest.approx(0.79, abs=0.005)
    g_dm = Geometry(*(10 * v for v in (1.5, 0.5, 2.0, 0.5, 2.0)))
    big = poses.copy()
    big[:, :3] *= 10
    np.testing.assert_allclose(dexterity_indices(g_dm, big, alphas).det_ja, dex.det_ja, atol=1e-9)


def test_measures_by_name():
    from pmcam.machine.model import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    dex = dexterity_indices(g, random_poses(20, seed=4), [0.0, 1.0])
    np.testing.assert_array_equal(dex.measure("min_kappa"), np.minimum(dex.kappa_v, dex.kappa_w))
    with pytest.raises(ValueError, match="unknown dexterity measure 'speed'"):
        dex.measure("speed")


def test_secular_root_at_the_pole_is_the_eigenvalue_not_a_division_by_zero():
    """j6 with no component along the eigenvector of lambda_4 (c_4 = 0) leaves lambda_4 an
    eigenvalue of J5^T J5 + j6 j6^T; the smallest root is then at that pole (this raised
    ZeroDivisionError in the compiled kernel, from the workspace boundary search)."""
    from pmcam.machine.dexterity import _smallest_secular_roots
    lam = np.array([4.0, 3.0, 2.0, 1.0, 1e-3, 0.0])
    rng = np.random.default_rng(3)
    for c5 in (1e-2, 1.0, 1e3):
        c = rng.normal(size=6)
        c[4], c[5] = 0.0, np.sqrt(c5)
        root = _smallest_secular_roots((c ** 2)[:, None, None], lam[None, :])[0, 0]
        exact = np.linalg.eigvalsh(np.diag(lam) + np.outer(c, c))[0]
        assert root == pytest.approx(exact, rel=1e-9)
