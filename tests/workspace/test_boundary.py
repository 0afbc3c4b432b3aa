"""The workspace's boundary search (pmcam.workspace.boundary, .kinds, .survey, .mesh):
growth to the boundary, convergence with the resolution, closed meshes, kinds that nest,
and flags equal to a direct evaluation."""

import numpy as np
import pytest

from pmcam.machine.constraints import evaluate_constraints, machine_mode
from pmcam.workspace.boundary import search
from pmcam.workspace.kinds import Kind, kind_flags, orientation_angles, orientation_set
from pmcam.workspace.mesh import boundary_mesh, enclosed_volume, is_closed
from pmcam.workspace.survey import SurveySettings, paper_box, survey


def balls(points, need):
    """Two groups: a ball of radius 0.45 and one of 0.27 inside it; a ball of 0.35 apart,
    0.3 beyond the first (found only by a box that touches it)."""
    d1 = np.linalg.norm(points - [0.3, 0.1, 2.0], axis=1)
    d2 = np.linalg.norm(points - [-0.9, 0.0, 2.1], axis=1)
    return np.column_stack([d1 <= 0.45, d1 <= 0.27, d2 <= 0.35, d2 < 0.0])


VOLUMES = [4 / 3 * np.pi * r ** 3 for r in (0.45, 0.27, 0.35)]


@pytest.mark.parametrize("levels", [1, 2, 3])
def test_the_volume_converges_within_its_stated_error(levels):
    lat = search(balls, [[0.2, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=levels)
    for flag, exact in zip((0, 1), VOLUMES):
        assert abs(lat.volume(flag) - exact) <= lat.volume_error(flag)
    coarser = search(balls, [[0.2, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=levels - 1)
    for flag in (0, 1):
        assert abs(lat.volume(flag) - coarser.volume(flag)) <= lat.volume_error(flag) + coarser.volume_error(flag)
        assert lat.volume_error(flag) < 0.6 * coarser.volume_error(flag)


def test_a_box_inside_is_grown_past_the_region_and_a_second_region_is_found_only_if_touched():
    lat = search(balls, [[0.2, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=0)
    lo, hi = lat.bounds
    assert np.all(lo <= np.array([0.3, 0.1, 2.0]) - 0.45) and np.all(hi >= np.array([0.3, 0.1, 2.0]) + 0.45)
    assert lat.runs_past == [] and {"x-", "x+", "y-", "y+", "z-", "z+"} <= set(lat.grown)
    assert lat.volume(2) == 0                                 # the ball apart is never touched
    both = search(balls, [[-0.9, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=2)
    assert abs(both.volume(2) - VOLUMES[2]) <= both.volume_error(2) and both.volume(2) > 0
    fixed = search(balls, [[0.2, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=0, grow=False)
    assert set(fixed.runs_past) == {"x-", "x+", "y-", "y+", "z-", "z+"} and fixed.shape == (3, 3, 3)


def test_refinement_evaluates_only_near_the_boundary_and_infers_the_rest_exactly():
    calls = []

    def counted(points, need):
        calls.append(len(points))
        return balls(points, need)
    lat = search(counted, [[0.2, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=2)
    assert sum(calls) < 0.5 * np.prod(lat.shape)
    direct = balls(lat.points(), None).reshape(lat.flags.shape)
    np.testing.assert_array_equal(lat.flags[lat.evaluated], direct[lat.evaluated])
    assert np.mean(lat.flags == direct) > 0.999            # inferred points: uniform cells


def test_boundary_meshes_are_closed_and_enclose_the_volume():
    lat = search(balls, [[-0.9, 0.0, 1.9], [0.4, 0.2, 2.1]], 0.1, 4, groups=2, levels=2)
    for flag, exact in zip((0, 1, 2), VOLUMES):
        vertices, faces = boundary_mesh(lat, flag)
        assert len(faces) > 100 and is_closed(faces)
        assert enclosed_volume(vertices, faces) == pytest.approx(exact, rel=0.05)
    assert boundary_mesh(lat, 3)[1].shape == (0, 3) and is_closed(np.zeros((0, 3), dtype=int))
    assert not is_closed(boundary_mesh(lat, 0)[1][:-1])     # a hole is seen


# the machine: small orientation sets and a coarse alpha grid keep these fast
ALPHAS = np.radians(np.arange(-180.0, 180.0, 30.0))


def test_kind_flags_equal_a_direct_evaluation_of_every_orientation_and_alpha(seed):
    orientations = orientation_set([20.0, 40.0], [0.0, 120.0, 240.0], [-45.0, 0.0, 45.0])
    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(-0.9, 1.1, 60), rng.uniform(-0.9, 1.1, 60), rng.uniform(1.0, 2.5, 60)])
    mode = machine_mode(seed)
    from pmcam.machine.constraints import alpha_free_values, normalised_free
    from pmcam.workspace import PERIPHERAL
    for every in (False, True):
        flags = kind_flags(seed, Kind("k", "k", orientations, every), points, ALPHAS, 4)
        for p, row in zip(points, flags):
            poses = np.column_stack([np.tile(p, (len(orientations), 1)), orientation_angles(orientations)])
            values = evaluate_constraints(seed, poses, ALPHAS)
            either = values.worst_either_mode >= 0
            rest, other = either & (values.mode == mode), either & (values.mode == -mode)
            peripheral = np.all(normalised_free(seed, alpha_free_values(seed, poses))[:, list(PERIPHERAL)] >= 0, axis=1)
            per_orientation = np.column_stack([either.any(1), rest.any(1), other.any(1), either[:, 4], rest[:, 4],
                                               other[:, 4], peripheral])
            expected = per_orientation.all(axis=0) if every else per_orientation.any(axis=0)
            np.testing.assert_array_equal(row, expected)


@pytest.fixture(scope="module")
def small_survey(seed):
    total = orientation_set([40.0], [0.0, 90.0, 180.0, 270.0], [-50.0, -40.0])
    settings = SurveySettings(step=0.4, levels=1, alpha_step_deg=30.0, orientation_step_deg=60.0,
                              constant=[(40.0, 90.0, -40.0), (40.0, 0.0, 40.0)], total=total, jobs=1)
    return survey(seed, settings)


def test_the_survey_grows_from_the_papers_box_to_where_nothing_is_feasible(seed, small_survey):
    lat = small_survey.lattice
    box = paper_box(seed)
    lo, hi = lat.bounds
    assert np.all(lo < box[0]) and np.all(hi > box[1]) and lat.runs_past == []
    # one step beyond the final box, nothing of any kind is feasible
    rng = np.random.default_rng(2)
    outside = []
    for axis in range(3):
        for side, value in ((0, lo[axis] - lat.h), (1, hi[axis] + lat.h)):
            p = rng.uniform(lo, hi, size=(15, 3))
            p[:, axis] = value
            outside.append(p)
    outside = np.vstack(outside)
    for kind, fixed in zip(small_survey.kinds, small_survey.fixed):
        assert not kind_flags(seed, kind, outside, small_survey.alphas, fixed).any()
    extent = small_survey.summary()["kinds"]["maximal"]["extent"]
    assert extent[0][0] < -0.6 and extent[1][0] > 0.8 and extent[0][2] < 1.3 and extent[1][2] > 2.29   # the box: 1.9-2.3


def test_the_kinds_nest_and_the_variants_are_ordered(small_survey):
    lat = small_survey.lattice
    f = lambda kind, name: lat.flags[..., small_survey.flag(kind, name)]   # noqa: E731
    maximal, first, second, total = 0, 1, 2, 3
    assert small_survey.kinds[total].every and f(total, "adaptive").any()
    # the total set holds the first constant orientation
    assert np.all(f(total, "adaptive") <= f(first, "adaptive"))
    for kind in (first, second, total):              # (each kind has its own best fixed alpha)
        for name in ("adaptive", "adaptive_rest_mode", "adaptive_other_mode", "peripheral_only"):
            assert np.all(f(kind, name) <= f(maximal, name))
    for kind in range(4):
        assert np.all(f(kind, "fixed_alpha") <= f(kind, "adaptive"))
        assert np.all(f(kind, "adaptive") <= f(kind, "peripheral_only"))
        for mode in ("rest_mode", "other_mode"):
            assert np.all(f(kind, f"adaptive_{mode}") <= f(kind, "adaptive"))
            assert np.all(f(kind, f"fixed_alpha_{mode}") <= f(kind, f"adaptive_{mode}"))
    for kind in (maximal, first, second):
        np.testing.assert_array_equal(f(kind, "adaptive"), f(kind, "adaptive_rest_mode") | f(kind, "adaptive_other_mode"))
    s = small_survey.summary()["kinds"]
    assert s["maximal"]["adaptive"]["volume"] >= s["constant_1"]["adaptive"]["volume"] >= s["total"]["adaptive"]["volume"] > 0


def test_the_survey_equals_itself_in_parallel(seed, small_survey):
    again = survey(seed, SurveySettings(**{**small_survey.settings.__dict__, "jobs": 2}))
    np.testing.assert_array_equal(again.lattice.flags, small_survey.lattice.flags)


def test_the_survey_equals_itself_on_a_dask_cluster(seed, small_survey):
    import distributed
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        again = survey(seed, SurveySettings(**{**small_survey.settings.__dict__, "scheduler": cluster.scheduler_address}))
    np.testing.assert_array_equal(again.lattice.flags, small_survey.lattice.flags)
