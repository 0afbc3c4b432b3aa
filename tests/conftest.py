"""Shared fixtures and helpers: the bundled samples, the seed machine, seeded random
poses in its working region and a zig-zag toolpath."""

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from pmcam.machine.rest import load_machine

SAMPLES = Path(__file__).parent.parent / "samples"


def write_file(tmp_path, text: str, name: str = "input.txt") -> Path:
    """``text`` written to ``tmp_path / name``; the path."""
    path = tmp_path / name
    path.write_text(text)
    return path


#: The zig-zag's tool axis: tilted 35 deg from the base z axis, towards -y.
ZIGZAG_AXIS = np.array([0.0, -np.sin(np.radians(35.0)), np.cos(np.radians(35.0))])


def zigzag(turns_deg, leg=0.05, points=40):
    """TCP rows (n, 3) of legs ``leg`` long joined by the given turns (deg), alternating
    left and right, in the plane z = 2 (a 180 deg turn goes straight back)."""
    rows, heading = [np.array([-0.15, -0.05, 2.0])], 0.0
    for k, turn in enumerate(list(turns_deg) + [0.0]):
        step = np.array([np.cos(heading), np.sin(heading), 0.0]) * leg / (points - 1)
        base = rows[-1]
        rows.extend(base + step * i for i in range(1, points))
        heading += np.radians(turn) * (1 if k % 2 == 0 else -1)
    return np.array(rows)


def write_zigzag(path: Path, turns_deg) -> Path:
    """The :func:`zigzag` of ``turns_deg`` as a five-axis CSV (x,y,z,i,j,k) at ``path``, the
    tool at :data:`ZIGZAG_AXIS` on every row; the path."""
    rows = zigzag(turns_deg)
    np.savetxt(path, np.column_stack([rows, np.tile(ZIGZAG_AXIS, (len(rows), 1))]), fmt="%.9f", delimiter=",",
               header="x,y,z,i,j,k", comments="")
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
    from pmcam.machine.dexterity import dexterity_indices
    from pmcam.log.writer import sample_poses
    poses, alphas = sample_poses(machine, timing.samples, resolution)
    return np.sign(dexterity_indices(machine.geometry, poses, alphas[:, None]).det_ja[:, 0])


# --- LinuxCNC's halrun, the exports' controller ---------------------------------------
HALRUN = shutil.which("halrun")
if HALRUN is None and os.environ.get("CI"):
    raise RuntimeError("halrun (Debian's linuxcnc-uspace) is not installed: .ci/run installs it")
needs_halrun = pytest.mark.skipif(HALRUN is None, reason="halrun (linuxcnc-uspace) is not installed")


def play(directory: Path, name: str) -> np.ndarray:
    """Run NAME-sim.hal in halrun, one at a time on the machine (HAL's shared memory is
    one per machine: a lock file serialises the test workers); the sampled (n, 21):
    limit3's output minus the stream (times DIFFERENCE_GAIN), ddt of the output, ddt of
    that, per joint. As root, halrun's rtapi_app needs an unprivileged ``RTAPI_UID`` and a
    ``RTAPI_FIFO_PATH`` it can bind (the path of its socket, not a directory)."""
    import fcntl
    import subprocess
    import tempfile
    sockets = Path(tempfile.mkdtemp(prefix="pmcam-rtapi-"))
    sockets.chmod(0o1777)
    env = {**os.environ, "RTAPI_FIFO_PATH": str(sockets / "rtapi.sock")}
    if os.geteuid() == 0:
        import pwd
        env["RTAPI_UID"] = str(pwd.getpwnam("nobody").pw_uid)
    with open(Path(tempfile.gettempdir()) / "pmcam-halrun.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        run = subprocess.run([HALRUN, "-f", f"{name}-sim.hal"], cwd=directory, env=env, capture_output=True,
                             text=True, timeout=300)
    shutil.rmtree(sockets, ignore_errors=True)
    sampled = directory / f"{name}-sampled.txt"
    assert run.returncode == 0 and sampled.exists(), run.stdout + run.stderr
    return np.loadtxt(sampled, ndmin=2)


def assert_played_unlimited(sampled: np.ndarray, machine, count: int):
    """limit3 passed every sample through to the last bit, and the controller's ddt of its
    output stays within each joint's velocity and acceleration limits."""
    assert sampled.shape == (count, 21)
    assert np.all(sampled[:, :7] == 0.0)
    v, a = np.abs(sampled[1:, 7:14]), np.abs(sampled[2:, 14:])   # (ddt starts from 0: its first samples)
    assert np.all(v <= machine.actuators.velocity_max * (1 + 1e-6))
    assert np.all(a <= machine.actuators.acceleration_max * (1 + 1e-6))
