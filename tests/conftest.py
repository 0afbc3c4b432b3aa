"""Shared fixtures and helpers: the bundled samples, the seed machine and seeded random
poses in its working region."""

from pathlib import Path

import numpy as np
import pytest

from pmcam.rest import load_machine

SAMPLES = Path(__file__).parent.parent / "samples"


def write_file(tmp_path, text: str, name: str = "input.txt") -> Path:
    """``text`` written to ``tmp_path / name``; the path."""
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def seed():
    return load_machine("seed")


def random_poses(n, seed=0, tilt=(0.0, np.pi / 3), torsion=(-np.pi / 3, np.pi / 3),
                 xy=0.4, z=(1.9, 2.3)):
    """n poses (n, 6) with tilt and torsion in the given ranges (rad), uniformly."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-np.pi, np.pi, n)
    tau = rng.uniform(*torsion, n)
    return np.column_stack([rng.uniform(-xy, xy, n), rng.uniform(-xy, xy, n),
                            rng.uniform(*z, n), phi, rng.uniform(*tilt, n), tau - phi])


@pytest.fixture(scope="session")
def poses():
    return random_poses(400, seed=11)


def output_modes(machine, resolution, timing) -> np.ndarray:
    """The sign of det(J_a) at every output sample of a timed plan (N,), by forward
    kinematics of the executed actuator values."""
    from pmcam.dexterity import dexterity_indices
    from pmcam.log.writer import sample_poses
    poses, alphas = sample_poses(machine, timing.samples, resolution)
    return np.sign(dexterity_indices(machine.geometry, poses, alphas[:, None]).det_ja[:, 0])
