import numpy as np
import pytest

from pmcam.dexterity import dexterity_indices, reference_indices

from conftest import random_poses


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_indices_equal_reference(seed, seed_machine=None):
    from pmcam.machine import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    poses = random_poses(300, seed=seed)
    # Singular cases on purpose: level, centred, untwisted poses.
    poses[:10] = [[0.0, 0.0, 2.0 + 0.02 * k, 0.0, 0.0, 0.0] for k in range(10)]
    alphas = np.radians(np.arange(0.0, 360.0, 15.0))
    fast = dexterity_indices(g, poses, alphas)
    ref = reference_indices(g, poses, alphas)
    np.testing.assert_array_equal(fast.real, ref.real)
    for name in ("det_jtheta5", "sigma_min_jtheta", "sigma_min_ja", "kappa_v", "kappa_w"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), atol=1e-9, rtol=0,
                                   err_msg=name)
    assert np.all(fast.kappa_v[:10] == 0) and np.all(fast.singular[:10])


def test_threads_and_blocks_do_not_change_values():
    from pmcam.machine import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    poses = random_poses(700, seed=9)
    alphas = np.radians(np.arange(0.0, 360.0, 20.0))
    a = dexterity_indices(g, poses, alphas, threads=1, block=10_000)
    b = dexterity_indices(g, poses, alphas, threads=2, block=37)
    for name in ("sigma_min_ja", "kappa_v", "kappa_w"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_measures_by_name():
    from pmcam.machine import Geometry
    g = Geometry(1.5, 0.5, 2.0, 0.5, 2.0)
    dex = dexterity_indices(g, random_poses(20, seed=4), [0.0, 1.0])
    np.testing.assert_array_equal(dex.measure("min_kappa"), np.minimum(dex.kappa_v, dex.kappa_w))
    with pytest.raises(ValueError, match="unknown dexterity measure 'speed'"):
        dex.measure("speed")
