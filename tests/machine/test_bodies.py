"""The limbs as bodies: the closed-form segment distance against a minimisation, the
machine's clearance batch against a loop over poses, angles and every pair, which pairs are
checked, and the pair named where two bodies meet."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import minimize

from pmcam.machine import evaluate_constraints
from pmcam.machine.bodies import (BODY_NAMES, CENTRE, FREE_PAIRS, PAIR_NAMES, _segment_distance, body_radii,
                                  body_segments, clearances)
from pmcam.machine.constraints import ALPHA_DEPENDENT, CLEARANCE
from pmcam.machine.kinematics import inverse_kinematics

from conftest import random_poses


def reference_distance(p, q, r, s) -> float:
    """min |P(u) - R(v)| over the unit square, by L-BFGS-B from a few starts."""
    f = lambda x: float(np.sum((p + x[0] * (q - p) - r - x[1] * (s - r)) ** 2))
    best = min(minimize(f, x0, bounds=[(0, 1), (0, 1)], method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-12}).fun
               for x0 in ([0, 0], [1, 1], [0.5, 0.5], [0, 1], [1, 0]))
    return float(np.sqrt(max(best, 0.0)))


def distance(p, q, r, s):
    return _segment_distance(*p, *q, *r, *s)


def test_the_segment_distance_is_the_least_distance_of_the_two_segments():
    rng = np.random.default_rng(3)
    for _ in range(80):
        p, q, r, s = rng.normal(size=(4, 3))
        assert distance(p, q, r, s) == pytest.approx(reference_distance(p, q, r, s), abs=1e-7)


@pytest.mark.parametrize("case, expected", [
    (([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]), 1.0),                  # parallel, overlapping
    (([0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]), np.sqrt(2.0)),         # parallel, apart along
    (([0, 0, 0], [1, 0, 0], [0.5, -1, 0], [0.5, 1, 0]), 0.0),             # crossing
    (([0, 0, 0], [0, 0, 0], [1, 1, 1], [1, 1, 1]), np.sqrt(3.0)),         # two points
    (([0, 0, 0], [2, 0, 0], [1, 3, 0], [1, 3, 0]), 3.0),                  # a point over a segment
    (([0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1]), 1.0),                  # parallel above
])
def test_the_segment_distance_of_special_cases(case, expected):
    assert distance(*map(np.array, case)) == pytest.approx(expected, abs=1e-12)


def test_which_pairs_are_checked():
    """Every pair but a PUS link with its own rail and the rails with each other, and the
    centre link with every other body."""
    names = {(BODY_NAMES[i], BODY_NAMES[j]) for i, j in FREE_PAIRS}
    assert ("L1 link", "L1 rail") not in names and ("L1 rail", "L2 rail") not in names
    assert ("L1 link", "L2 rail") in names and ("L3 strut", "L5 strut") in names and ("L1 link", "spindle") in names
    assert len(FREE_PAIRS) == 36 - 3 - 3 and len(PAIR_NAMES) == 30 + 9
    assert PAIR_NAMES[-1] == "centre link / spindle"


def test_the_clearance_batch_is_the_least_over_every_pair_at_every_angle(seed):
    poses = random_poses(12, seed=5)
    alphas = np.radians(np.arange(-180.0, 180.0, 45.0))
    solution = inverse_kinematics(seed.geometry, poses, alphas)
    got, pair = clearances(seed, solution.platform, solution.L6, solution.L7)
    starts, ends = body_segments(seed, solution.platform)
    radii = body_radii(seed)
    for i in range(len(poses)):
        if not solution.platform.real[i]:
            assert np.isnan(got[i]).all() and (pair[i] == -1).all()
            continue
        for j in range(len(alphas)):
            centre = (np.array([solution.L6[i, j], solution.L7[i, j], 0.0]), solution.platform.joints[i, 5])
            values = [distance(starts[i, a], ends[i, a], starts[i, b], ends[i, b]) - radii[a] - radii[b]
                      for a, b in FREE_PAIRS]
            values += [distance(*centre, starts[i, b], ends[i, b]) - radii[CENTRE] - radii[b] for b in range(9)]
            assert got[i, j] == pytest.approx(min(values), abs=1e-12)
            assert values[pair[i, j]] == pytest.approx(got[i, j], abs=1e-12)


def test_the_centre_link_ends_at_its_sliders_and_under_the_platform(seed):
    poses = random_poses(4, seed=2)
    solution = inverse_kinematics(seed.geometry, poses, [0.3])
    starts, ends = body_segments(seed, solution.platform)
    links = np.linalg.norm(ends[:, :5] - starts[:, :5], axis=-1)
    real = solution.platform.real
    np.testing.assert_allclose(links[real][:, [0, 1, 3]], seed.geometry.a, atol=1e-12)    # PUS links are a long
    np.testing.assert_allclose(links[real][:, [2, 4]], solution.platform.fixed_actuators[real][:, [2, 4]], atol=1e-12)
    spindle = np.linalg.norm(ends[:, 8] - starts[:, 8], axis=-1)
    np.testing.assert_allclose(spindle, seed.bodies.spindle_to - seed.bodies.spindle_from, atol=1e-12)


def test_a_thick_centre_link_binds_and_is_named(seed):
    """With a centre link as thick as the platform's radius, some states the line model
    allows meet a strut or a rail; the clearance is the binding constraint there, named
    with its pair, and the thin-limbed machine's clearance is larger everywhere, by at most
    what the link grew."""
    thick = dataclasses.replace(seed, bodies=dataclasses.replace(seed.bodies, centre=0.5))
    poses = random_poses(400, seed=9)
    alphas = np.radians(np.arange(-180.0, 180.0, 10.0))
    thin, fat = evaluate_constraints(seed, poses, alphas), evaluate_constraints(thick, poses, alphas)
    j = ALPHA_DEPENDENT.index(CLEARANCE)
    both = np.isfinite(thin.dependent[j])
    grown = 0.5 - seed.bodies.centre
    gap = thin.dependent[j][both] - fat.dependent[j][both]          # all of it where the centre link binds
    assert gap.min() >= -1e-12 and gap.max() == pytest.approx(grown, abs=1e-12)
    met = np.argwhere(both & (fat.dependent[j] < thick.bodies.clearance))
    assert len(met)
    i, a = met[0]
    named = [v for v in fat.violations(i, a) if v["constraint"] == "clearance"]
    assert named and named[0]["pair"].startswith("centre link / ")
    assert named[0]["value"] == pytest.approx(fat.dependent[j][i, a])
