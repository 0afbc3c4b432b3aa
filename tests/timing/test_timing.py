import numpy as np
import pytest

from pmcam.machine.kinematics import inverse_kinematics
from pmcam.resolve import resolve
from pmcam.timing import TimingSettings, check_move, time_plan
from pmcam.toolpath import read_toolpath

from conftest import SAMPLES, output_modes


TIMED = ["helix_5axis.csv", "circle_6axis.csv", "crossing_5axis.csv", "raster_5axis.csv", "rapids_5axis.csv"]


@pytest.fixture(scope="module")
def plans():
    from pmcam.machine.rest import load_machine
    machine = load_machine("seed")
    out = {}
    for name in TIMED:
        tp = read_toolpath(SAMPLES / name, machine)
        res = resolve(machine, tp, compare=False)
        out[name] = (machine, tp, res, time_plan(machine, tp, res))
    return out


@pytest.mark.parametrize("name", TIMED)
def test_det_ja_keeps_the_rests_sign_on_every_output_sample(plans, name):
    """The plan stays in the rest configuration's working mode (det(J_a) > 0 on seed) at
    every output sample, cuts and positioning moves alike."""
    machine, _, res, timing = plans[name]
    modes = output_modes(machine, res, timing)
    assert len(modes) == len(timing.samples.t) and np.all(modes == 1)


@pytest.mark.parametrize("name", TIMED)
def test_limits_hold_on_the_sampled_output(plans, name):
    machine, _, _, timing = plans[name]
    s = timing.samples
    dt = np.diff(s.t)
    np.testing.assert_allclose(dt, 1e-3, atol=1e-9)
    act = machine.actuators
    v = np.diff(s.position, axis=0) / dt[:, None]
    a = np.diff(v, axis=0) / dt[1:, None]
    j = np.diff(a, axis=0) / dt[2:, None]
    assert np.all(np.abs(v) <= act.velocity_max * (1 + 1e-3))
    assert np.all(np.abs(a) <= act.acceleration_max * (1 + 1e-3))
    assert np.all(np.abs(j) <= act.jerk_max * (1 + 1e-3))
    assert np.all(s.position >= act.stroke_min) and np.all(s.position <= act.stroke_max)


@pytest.mark.parametrize("name", TIMED)
def test_start_and_end_at_rest(plans, name):
    machine, _, _, timing = plans[name]
    rest = inverse_kinematics(machine.geometry, machine.rest_pose[None, :], [machine.rest_alpha]).actuators[0, 0]
    s = timing.samples
    np.testing.assert_allclose(s.position[0], rest, atol=1e-9)
    np.testing.assert_allclose(s.position[-1], rest, atol=1e-9)
    np.testing.assert_allclose(s.velocity[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(s.acceleration[[0, -1]], 0.0, atol=1e-6)


@pytest.mark.parametrize("name", TIMED)
def test_tcp_stays_on_the_path(plans, name):
    _, _, _, timing = plans[name]
    assert timing.max_tcp_deviation <= TimingSettings().tolerance


@pytest.mark.parametrize("name", TIMED)
def test_cycle_time_is_never_below_length_over_feed(plans, name):
    machine, tp, _, timing = plans[name]
    feed = np.where(np.isnan(tp.feed), machine.feed_default, tp.feed) / 60.0
    steps = np.linalg.norm(np.diff(tp.positions, axis=0), axis=1)
    assert timing.cutting_time >= np.sum(steps / feed[1:]) - 1e-9
    assert timing.cycle_time >= timing.cutting_time
    assert 0.0 <= timing.feed_share <= 1.0
    assert timing.cutting_time >= timing.cutting_optimum - 1e-9


@pytest.mark.parametrize("name", TIMED)
def test_positioning_moves_stay_in_the_workspace(plans, name):
    machine, _, res, timing = plans[name]
    s = timing.samples
    moving = np.isnan(s.row)
    # split the positioning samples into moves and check each by forward kinematics
    edges = np.flatnonzero(np.diff(moving.astype(int)) != 0) + 1
    for part in np.split(np.arange(len(s.t)), edges):
        if not moving[part[0]] or len(part) < 2:
            continue
        from pmcam.timing import Samples
        move = Samples(s.t[part], s.position[part], s.velocity[part], s.acceleration[part], s.row[part])
        # from rest or the row cut before it, to the row cut after it or rest
        before, after = part[0] - 1, part[-1] + 1
        start = machine.rest_pose if before < 0 else res.poses[int(round(s.row[before]))]
        end = machine.rest_pose if after >= len(s.t) else res.poses[int(round(s.row[after]))]
        ok, at, why = check_move(machine, move, start, end, step=10)
        assert ok, (at, why)


def test_feed_reductions_name_a_limit(plans):
    _, _, _, timing = plans["helix_5axis.csv"]
    assert timing.reductions
    for r, after in zip(timing.reductions, timing.reductions[1:] + [None]):
        assert r["first_row"] <= r["last_row"]
        assert after is None or after["first_row"] > r["last_row"] + 1      # runs are merged
        for limit in r["limit"].split(", "):
            assert limit == "jerk" or limit.split()[0] in {"L1", "L2", "L3", "L4", "L5", "L6", "L7"}


def test_a_path_needing_the_other_mode_is_refused_before_any_move(seed):
    """The untwisted-rapid sample's first arc is feasible from row 26 on only in the other
    working mode (positive torsion), which no positioning move from rest can reach: the
    resolution refuses it naming the rows and the reason, and nothing is timed."""
    from pmcam.errors import RefusedError
    from pmcam.report.rows import plan_report, refusal_reason
    tp = read_toolpath(SAMPLES / "untwisted_rapid_5axis.csv", seed)
    res = resolve(seed, tp, compare=False)
    assert not res.ok
    assert "14 of them (rows 26-39) are feasible only in the other working mode" in refusal_reason(
        plan_report(seed, tp, res))
    with pytest.raises(RefusedError, match="the path was not resolved feasibly"):
        time_plan(seed, tp, res)


@pytest.mark.parametrize("distance", [0.05, 0.4, 2.0])
def test_a_straight_actuator_move_takes_the_jerk_limited_minimum_time(seed, distance):
    """One actuator moving along a straight line from rest to rest: the jerk-limited
    profile (linear program) takes no less than ruckig's time-optimal S-curve of the
    same move, and at most 5 % more (half a percent of it is the planning margin)."""
    from pmcam.timing import ruckig_move, time_path
    n = 101
    s = np.linspace(0.0, distance, n)
    q = np.tile([0.5, 0.5, 2.0, 0.5, 2.0, 0.0, 0.0], (n, 1))
    q[:, 0] += s
    timed = time_path(seed, s, q, np.zeros(n), np.full(n, np.inf), np.full(n, np.nan), TimingSettings())
    best = ruckig_move(seed, q[0], q[-1], 1000.0).t[-1]
    assert best - 1e-3 <= timed.duration <= 1.05 * best
    act = seed.actuators
    v = np.diff(timed.samples.position, axis=0) * 1000
    a = np.diff(v, axis=0) * 1000
    assert np.abs(v).max() <= act.velocity_max[0] and np.abs(a).max() <= act.acceleration_max[0] * (1 + 1e-6)
    assert np.abs(np.diff(a, axis=0) * 1000).max() <= act.jerk_max[0] * (1 + 1e-6)
    np.testing.assert_allclose(timed.samples.position[-1], q[-1], atol=1e-12)


@pytest.mark.parametrize("name, share", [("circle_6axis.csv", 1.04), ("helix_5axis.csv", 1.055)])
def test_jerk_limiting_costs_little_over_the_optimum_on_smooth_paths(plans, name, share):
    """On paths without corners the jerk-limited cut takes little longer than the
    velocity- and acceleration-limited optimum at the full limits: +2.5 % on the circle,
    +5.0 % on the helix (whose centre limb turns 400 deg)."""
    _, _, _, timing = plans[name]
    assert timing.cutting_optimum <= timing.cutting_time <= share * timing.cutting_optimum


def test_chunked_planning_equals_unchunked(plans):
    """The whole plan of the helix (104 knots) with its state grids evaluated seven knots
    at a time: the same executed trajectory, sample for sample."""
    from pmcam.resolve import ResolutionSettings
    machine, tp, _, timing = plans["helix_5axis.csv"]
    chunked = time_plan(machine, tp, resolve(machine, tp, ResolutionSettings(chunk_knots=7), compare=False))
    assert chunked.cycle_time == timing.cycle_time
    np.testing.assert_array_equal(chunked.samples.position, timing.samples.position)


def test_the_jerk_program_in_short_windows_equals_one_window(plans, monkeypatch):
    """The helix's cut (258 gridpoints) solved 150 gridpoints at a time (each window
    stopping at its end, the last fifth discarded: 30 gridpoints, more than the cut's
    stopping distance) takes the same time as in one window. (Its positioning moves, at
    full speed, need more than 30 gridpoints to stop: windowed this short they are slower,
    0.40 s against 0.38 s for the first; the default window, 2000, holds them whole.)"""
    import pmcam.timing.jerk as jerk_module
    machine, tp, res, timing = plans["helix_5axis.csv"]
    sizes = []
    solve = jerk_module.jerk_profile

    def spy(cspl, s0, *args, **kwargs):
        sizes.append(len(s0))
        return solve(cspl, s0, *args, **kwargs)
    monkeypatch.setattr(jerk_module, "jerk_profile", spy)
    windowed = time_plan(machine, tp, res, TimingSettings(lp_window=150))
    assert max(sizes) > 150                                  # some programs did run in windows
    assert windowed.cutting_time == pytest.approx(timing.cutting_time, abs=2e-3)


def test_the_raster_stops_at_its_corners_with_blend_max_deg_45_and_loses_little_more(plans):
    """The raster's stepovers turn the actuator path sharply: twelve corners (two at
    each of its six stepovers) and none inside the rows; the smooth paths have none.
    With --blend-max-deg 45 the machine stops exactly there, and each jerk-limited stop
    and start costs about a / j = 0.05 s more than the velocity- and acceleration-limited
    optimum's."""
    from pmcam.timing import corners
    machine, tp, res, _ = plans["raster_5axis.csv"]
    timing = time_plan(machine, tp, res, TimingSettings(blend_max_deg=45.0))
    assert (timing.blends, timing.stops) == (0, 12)
    found = corners(res.actuators)
    np.testing.assert_array_equal(found, [r + d for r in (60, 121, 182, 243, 304, 365) for d in (0, 1)])
    for name in ("helix_5axis.csv", "circle_6axis.csv", "crossing_5axis.csv"):
        assert corners(plans[name][2].actuators).size == 0
    act = machine.actuators
    per_corner = float(np.max(act.acceleration_max / act.jerk_max))
    assert timing.cutting_optimum <= timing.cutting_time <= timing.cutting_optimum + 1.2 * len(found) * per_corner


def test_the_feed_of_an_interval_between_spline_points_is_the_slowest_on_the_rows_it_crosses():
    """Spline points sit on rows or between them; the interval ending at a point takes the
    slowest feed of the moves it runs along (a row's feed is that of the move into it)."""
    from pmcam.timing.cutting import interval_feed
    rng = np.random.default_rng(3)
    feed = rng.uniform(10, 100, 300)
    frac = np.unique(np.concatenate([rng.uniform(0, 299, 60), rng.integers(0, 300, 20), [0.0, 299.0]]))
    got = interval_feed(feed, frac)
    for k in range(1, len(frac)):
        crossed = np.arange(int(np.floor(frac[k - 1])) + 1, int(np.ceil(frac[k])) + 1)
        assert got[k] == feed[crossed].min(), k
    assert got[0] == feed[0]


def test_a_profile_far_slower_than_its_optimum_is_refused_before_it_is_sampled():
    """A jerk program that degenerates (here a gridpoint where s_dot falls to zero inside
    the path) would take hours and ask for billions of samples: it raises before any
    sample is made, and time_path turns that into a refusal naming the rows."""
    from pmcam.timing.profile_samples import Degenerate as _Degenerate, profile_samples as _profile_samples
    s0 = np.linspace(0.0, 1.0, 11)
    x = np.ones(11)
    x[[0, -1]] = 0.0
    t = _profile_samples(s0, x, np.zeros(11), 1000.0, longest=100.0)[0]
    assert 1.0 < t[-1] < 100.0
    x[5] = 0.0                                       # a stop in the middle of the path
    with pytest.raises(_Degenerate) as info:
        _profile_samples(s0, x, np.zeros(11), 1000.0, longest=100.0)
    assert info.value.duration > 100.0


def test_a_very_slow_feed_runs_at_the_feed_within_every_limit(seed):
    """At 0.05 mm/min (s_dot^2 about 7e-7, what 100 mm/min is on a machine in metres) the
    jerk program's slopes could swing x below zero between gridpoints and the plan took
    10,000 times its optimum; now the cut runs at the feed, 0.3 % over the optimum."""
    tp = read_toolpath(SAMPLES / "crossing_5axis.csv", seed)
    timing = time_plan(seed, tp, resolve(seed, tp, compare=False), TimingSettings(feed=0.05))
    assert timing.cutting_optimum <= timing.cutting_time <= 1.01 * timing.cutting_optimum
    assert timing.feed_share > 0.95
    s, act = timing.samples, seed.actuators
    v = np.diff(s.position, axis=0) / 1e-3
    a = np.diff(v, axis=0) / 1e-3
    assert np.all(np.abs(v) <= act.velocity_max * (1 + 1e-3))
    assert np.all(np.abs(a) <= act.acceleration_max * (1 + 1e-3))
    assert np.all(np.abs(np.diff(a, axis=0)) / 1e-3 <= act.jerk_max * (1 + 1e-3))


def test_an_ompl_move_goes_around_what_the_straight_move_crosses(seed):
    """From tilt 40 at azimuth 0 to azimuth 180 (torsion -45 both): the straight joint-space
    move passes a passive-joint limit; OMPL's move goes around, and every output sample,
    by forward kinematics, keeps every constraint and the working mode."""
    from pmcam.machine.constraints import evaluate_constraints
    from pmcam.timing.positioning import ompl_move

    def pose(azimuth):
        a = np.radians(azimuth)
        return np.array([0.0, 0.0, 2.0, a, np.radians(40.0), np.radians(-45.0) - a])

    def best_alpha(p):
        alphas = np.radians(np.arange(-180.0, 180.0, 5.0))
        r = evaluate_constraints(seed, p[None], alphas)
        return float(alphas[np.argmax(np.where(r.feasible[0], r.dexterity.kappa_v[0], -1.0))])
    a, b = pose(0.0), pose(180.0)
    alpha_a, alpha_b = best_alpha(a), best_alpha(b)
    qa, qb = (inverse_kinematics(seed.geometry, p[None], [al]).actuators[0, 0] for p, al in ((a, alpha_a), (b, alpha_b)))
    from pmcam.timing import ruckig_move
    ok, _, constraint = check_move(seed, ruckig_move(seed, qa, qb, 1000.0), a, b, 5)
    assert not ok and constraint.startswith("passive_")
    timed = ompl_move(seed, a, alpha_a, b, alpha_b, TimingSettings())
    assert timed is not None
    np.testing.assert_allclose(timed.samples.position[[0, -1]], [qa, qb], atol=1e-9)
    assert check_move(seed, timed.samples, a, b, 1) == (True, None, None)


def test_ompl_searches_where_the_straight_configuration_edge_fails(seed):
    """At tilt 40 (azimuth 0, torsion -45) the centre limb is feasible on an arc of about
    214 deg. Between two angles near its ends the straight edge in configuration space
    turns alpha the short way, across the infeasible gap: RRT-Connect then searches, and
    its path turns alpha the long way round, every state on it (MOTION_STEP_R apart) valid.
    (The limbs as lines: seed's bodies cut a 3 deg notch into the arc at alpha 135, where
    the centre link meets the L3 strut; the arc here is the model's.)"""
    import dataclasses
    from pmcam.machine.constraints import evaluate_constraints
    from pmcam.timing.ompl_moves import _Space, configuration, plan_configurations, poses_of
    seed = dataclasses.replace(seed, bodies=None)
    pose = np.array([0.0, 0.0, 2.0, 0.0, np.radians(40.0), np.radians(-45.0)])
    alphas = np.radians(np.arange(-180.0, 180.0, 1.0))
    feasible = evaluate_constraints(seed, pose[None], alphas).feasible[0]
    arc = np.flatnonzero(feasible)
    assert np.all(np.diff(arc) == 1) and 200 <= arc.size <= 230          # one arc, gap < 180 deg
    start, goal = configuration(pose, alphas[arc[0] + 5]), configuration(pose, alphas[arc[-1] - 5])
    space = _Space(seed, start, goal)
    assert not space.valid_edge(start, goal)
    space.close()
    configs = plan_configurations(seed, start, goal)
    assert configs is not None
    np.testing.assert_allclose(configs[[0, -1]], [start, goal], atol=1e-12)
    turned = np.sum(np.diff(np.unwrap(configs[:, 6])))
    assert abs(turned) > np.pi                                          # the long way round
    dense = np.concatenate([space.dense(a, b) for a, b in zip(configs[:-1], configs[1:])])
    poses, al = poses_of(dense)
    assert evaluate_constraints(seed, poses, al[:, None]).feasible.all()


def test_a_positioning_move_into_the_other_working_mode_is_refused_naming_what_was_tried(seed, monkeypatch):
    """The rest pose turned to torsion +45 deg (the rest's -45 mirrored) is feasible at alpha
    70 deg in the other working mode only: no move from rest reaches it without a
    singularity, and the refusal says what was tried, OMPL's search first."""
    import importlib
    from pmcam.errors import RefusedError
    from pmcam.resolve import ResolutionSettings
    from pmcam.machine.rest import rest_actuators
    monkeypatch.setattr(importlib.import_module("pmcam.timing.ompl_moves"), "PLAN_CHECKS", 100)
    positioning = importlib.import_module("pmcam.timing.positioning").positioning
    target = np.array(seed.rest_pose, dtype=float)
    target[5] = np.radians(45.0 - 84.0)
    alpha = np.radians(70.0)
    q = inverse_kinematics(seed.geometry, target[None], np.array([[alpha]])).actuators[0, 0]
    with pytest.raises(RefusedError) as refused:
        positioning(seed, rest_actuators(seed), seed.rest_pose, seed.rest_alpha, q, target, alpha,
                    TimingSettings(), ResolutionSettings(), "the positioning move from rest to row 1")
    assert str(refused.value) == (
        "the positioning move from rest to row 1 leaves the workspace in joint space, and no path through "
        "feasible states joins its ends: OMPL's search of the configuration space found none in 100 edge checks, nor does "
        "a path straight in position, tilt and torsion, directly or by one via pose, with the centre limb turned "
        "where the legs meet")
