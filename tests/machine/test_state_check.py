"""The compiled one-state check against the vectorised kernel: the same verdict on random
states of several machines, and on both sides of every constraint's limit."""

import dataclasses
import math

import numpy as np
import pytest

from pmcam.machine import evaluate_constraints, load_machine
from pmcam.machine.constraints import CONSTRAINT_INDEX
from pmcam.machine.state_check import PARALLEL_FROM, StateChecker
from pmcam.resolve import resolve
from pmcam.toolpath import read_toolpath

from conftest import SAMPLES, random_poses


def machines(seed):
    thick = dataclasses.replace(seed, bodies=dataclasses.replace(seed.bodies, centre=0.2, strut=0.1))
    return {"seed": seed, "lines": dataclasses.replace(seed, bodies=None), "thick": thick,
            "tilted tool": load_machine(str(SAMPLES / "seed-dm-tilted-tool.toml"))}


@pytest.mark.parametrize("name", ["seed", "lines", "thick", "tilted tool"])
def test_the_verdict_is_the_kernels_on_random_states(seed, name):
    machine = machines(seed)[name]
    scale = 0.1 if name == "tilted tool" else 1.0                      # (seed-dm is in dm: the same proportions)
    poses = random_poses(6000, seed=21)
    poses[:, :3] *= scale
    alphas = np.random.default_rng(4).uniform(-np.pi, np.pi, len(poses))
    kernel = evaluate_constraints(machine, poses, alphas[:, None]).worst[:, 0] >= 0
    np.testing.assert_array_equal(StateChecker(machine).valid(poses, alphas), kernel)
    assert kernel.sum() > 50 or name == "tilted tool"


def test_one_state_at_a_time_is_the_batch(seed):
    poses = random_poses(PARALLEL_FROM + 40, seed=3)
    alphas = np.random.default_rng(5).uniform(-np.pi, np.pi, len(poses))
    checker = StateChecker(seed)
    batch = checker.valid(poses, alphas)
    assert [bool(checker.valid(p[None], [a])[0]) for p, a in zip(poses[:60], alphas[:60])] == batch[:60].tolist()
    np.testing.assert_array_equal(checker.valid(poses[:40], alphas[:40]), batch[:40])     # serial and threaded


@pytest.fixture(scope="module")
def path_states(seed):
    """Feasible states along the helix, as the resolution chose them."""
    tp = read_toolpath(SAMPLES / "helix_5axis.csv", seed)
    r = resolve(seed, tp, compare=False)
    return r.poses[::40], r.alpha[::40]


def limited(machine, constraint: str, value: float):
    """``machine`` with the limit of ``constraint`` set to ``value`` (its unit)."""
    act, sing = machine.actuators, machine.singularity
    if constraint.startswith("stroke_"):
        which, i = constraint.split("_")[1], int(constraint[-1]) - 1
        bounds = getattr(act, f"stroke_{which}").copy()
        bounds[i] = value
        return dataclasses.replace(machine, actuators=dataclasses.replace(act, **{f"stroke_{which}": bounds}))
    if constraint in ("tilt", "torsion"):
        return dataclasses.replace(machine, **{f"{constraint}_max": math.radians(value)})
    if constraint == "passive":
        return dataclasses.replace(machine, passive_max_angle=math.radians(value))
    if constraint == "clearance":
        return dataclasses.replace(machine, bodies=dataclasses.replace(machine.bodies, clearance=value))
    return dataclasses.replace(machine, singularity=dataclasses.replace(sing, **{f"{constraint}_min": value}))


BOUNDARIES = ["stroke_max_L1", "stroke_min_L3", "stroke_max_L6", "stroke_min_L7", "tilt", "torsion", "det_jtheta5",
              "sigma_min_jtheta", "sigma_min_ja", "kappa_v", "kappa_w", "clearance", "passive"]


@pytest.mark.parametrize("constraint", BOUNDARIES)
def test_both_sides_of_each_limit_get_the_kernels_verdict(seed, path_states, constraint):
    """Each state's own value of the constraint made the limit, a hair inside and a hair
    outside it: the compiled check and the kernel agree on every state and both sides."""
    poses, alphas = path_states
    all_values = evaluate_constraints(seed, poses, alphas[:, None]).values[:, 0, :]
    if constraint == "passive":          # (one limit for all twelve joints: the state's largest angle)
        values = all_values[:, [k for name, k in CONSTRAINT_INDEX.items() if name.startswith("passive_")]].max(axis=1)
    else:
        values = all_values[:, CONSTRAINT_INDEX[constraint]]
    sense = 1.0 if constraint.startswith(("stroke_max", "tilt", "torsion", "passive")) else -1.0   # "<=": limit above
    flips = 0
    for pose, alpha, value in zip(poses, alphas, values):
        for side in (1.0, -1.0):
            limit = value + side * sense * max(abs(value), 1.0) * 1e-7
            machine = limited(seed, constraint, limit)
            kernel = bool(evaluate_constraints(machine, pose[None], [[alpha]]).worst[0, 0] >= 0)
            assert bool(StateChecker(machine).valid(pose[None], [alpha])[0]) == kernel, (constraint, value, side)
            flips += kernel != (side > 0)
    assert flips == 0          # inside the limit the state holds, outside it fails
