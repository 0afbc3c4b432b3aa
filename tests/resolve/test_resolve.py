import itertools
from dataclasses import replace

import numpy as np
import pytest

from pmcam.machine.frames import wrap_angle
from pmcam.resolve import ResolutionSettings, resolve
from pmcam.resolve.dp import dp as _dp
from pmcam.toolpath import Toolpath, read_toolpath

from conftest import SAMPLES


PLANNED = ["helix_5axis.csv", "raster_5axis.csv", "circle_6axis.csv", "rapids_5axis.csv",
           "crossing_5axis.csv", "helix_5axis.apt"]


@pytest.fixture(scope="module")
def resolutions():
    from pmcam.machine.rest import load_machine
    machine = load_machine("seed")
    return {name: resolve(machine, read_toolpath(SAMPLES / name, machine)) for name in PLANNED}


def brute_force(score, weights, ca, cb):
    kn, p, m = score.shape

    def d(a, b, n):
        x = abs(a - b) % n
        return min(x, n - x)

    best, arg = -np.inf, None
    for states in itertools.product(range(p * m), repeat=kn):
        js, iz = [s // m for s in states], [s % m for s in states]
        v = sum(weights[k] * score[k, js[k], iz[k]] for k in range(kn))
        v -= sum(ca[k] * d(iz[k], iz[k + 1], m) ** 2 + cb[k] * d(js[k], js[k + 1], p) ** 2
                 for k in range(kn - 1))
        if v > best:
            best, arg = v, (iz, js)
    return best, arg


@pytest.mark.parametrize("seed", range(4))
def test_dp_finds_the_global_optimum_of_the_grid(seed):
    rng = np.random.default_rng(seed)
    score = rng.uniform(0, 1, (4, 2, 5))
    weights, ca, cb = rng.uniform(0.5, 1, 4), rng.uniform(0, 0.3, 3), rng.uniform(0, 0.3, 3)
    wide = np.full(3, 10, dtype=np.int64)
    ia, it, found = _dp(score, np.ones_like(score, dtype=bool), weights, ca, cb, wide, wide)
    best, (bi, bj) = brute_force(score, weights, ca, cb)
    assert found
    got = sum(weights[k] * score[k, it[k], ia[k]] for k in range(4)) - sum(
        ca[k] * min(abs(ia[k] - ia[k + 1]) % 5, 5 - abs(ia[k] - ia[k + 1]) % 5) ** 2
        + cb[k] * (it[k] != it[k + 1]) for k in range(3))
    assert got == pytest.approx(best)


def test_dp_wraps_alpha_across_the_seam():
    m = 36
    score = np.full((10, 1, m), -np.inf)
    for k in range(10):                      # a feasible band drifting from cell 30 to cell 3
        for c in range(4):
            score[k, 0, (30 + k + c) % m] = 1.0
    ia, _, found = _dp(score, np.isfinite(score), np.ones(10), np.full(9, 0.1), np.zeros(9),
                       np.full(9, 2, dtype=np.int64), np.full(9, 2, dtype=np.int64))
    assert found
    steps = (np.diff(ia) + m // 2) % m - m // 2
    assert np.all(np.abs(steps) <= 2) and ia[0] >= 30 and ia[-1] <= 10


def test_dp_does_not_jump_between_disconnected_feasible_sets():
    score = np.full((3, 1, 36), -np.inf)
    score[0, 0, 0:4] = score[1, 0, 0:4] = 1.0
    score[2, 0, 18:22] = 1.0                  # the next knot is only feasible on the far side
    w = np.full(2, 30, dtype=np.int64)
    _, _, found = _dp(score, np.isfinite(score), np.ones(3), np.zeros(2), np.zeros(2), w, w)
    assert not found


@pytest.mark.parametrize("name", PLANNED)
def test_samples_plan_feasibly_at_every_sample(resolutions, name):
    r = resolutions[name]
    assert r.ok and r.infeasible == []
    assert np.all(r.worst >= 0)


@pytest.mark.parametrize("name", PLANNED)
def test_optimum_beats_both_baselines(resolutions, name):
    """The planner first keeps ``dexterity_floor`` of the best minimum dexterity a path
    can have (at most greedy's minimum), then maximises the objective: a feasible
    baseline that keeps that floor has no better objective, and one below it has a lower
    minimum dexterity than the choice (the crossing's best fixed alpha: 0.115 against
    0.131, the floor 0.9 x 0.139)."""
    c = resolutions[name].comparison
    assert c["chosen"]["objective"] is not None
    floor = ResolutionSettings().dexterity_floor * c["greedy"]["min_dexterity"]
    for baseline in ("greedy", "fixed_alpha"):
        other = c[baseline]
        if other["objective"] is None:
            continue
        if other["min_dexterity"] < floor:
            assert c["chosen"]["min_dexterity"] > other["min_dexterity"]
        else:
            assert c["chosen"]["objective"] >= other["objective"] - 1e-9



@pytest.mark.parametrize("name", ["helix_5axis.csv", "rapids_5axis.csv", "crossing_5axis.csv"])
def test_the_chosen_metrics_are_the_curves(resolutions, name):
    """The report measures the chosen alpha(s) itself at the knots, not the B-spline's
    control points: its largest |d alpha / ds| between knots is a chord's slope, so (mean
    value theorem) at most the curve's largest derivative, sampled densely here."""
    from scipy.interpolate import BSpline
    from pmcam.resolve.smooth import clamped_knot_vector
    r = resolutions[name]
    rate = 0.0
    for seg in r.segments:
        if len(seg.s) >= 4:
            s = np.linspace(seg.s[0], seg.s[-1], 200 * len(seg.s))
            rate = max(rate, float(np.abs(BSpline(clamped_knot_vector(seg.s), seg.alpha, 3).derivative()(s)).max()))
    reported = r.comparison["chosen"]["max_dalpha_ds_deg"]
    assert 0.9 * np.degrees(rate) <= reported <= np.degrees(rate) * (1 + 1e-6)

# The helix winds 400 deg: greedy's minimum there needs a branch jump that no continuous
# choice can make; the planner keeps 85 % of it with the C2 B-spline between knots.
# The rapids' first arc keeps the rest configuration's working mode (greedy too): 0.146
# against greedy's 0.191.
MIN_SHARE = {"helix_5axis.csv": 0.83, "rapids_5axis.csv": 0.75}
# The per-pose greedy baseline stays in the rest's working mode as every plan does (it
# used to pick states of the other mode too, and counted the slider travel of jumps
# between the modes, which no motion makes: a third of that travel was the bound then).
# Measured against the greedy of the mode, L6 + L7 travel: helix 0.50, APT helix 0.53,
# rapids 0.56, raster 0.66, circle 0.32, crossing 0.12 (0.06 while states at the torsion
# limit failed by round-off; its least dexterity rose from 0.125 to 0.131 with them).
TRAVEL_SHARE = {"raster_5axis.csv": 0.70, "circle_6axis.csv": 1 / 3, "crossing_5axis.csv": 0.15}


@pytest.mark.parametrize("name", PLANNED)
def test_smooth_choice_keeps_dexterity_with_less_travel(resolutions, name):
    c = resolutions[name].comparison
    chosen, greedy = c["chosen"], c["greedy"]
    assert chosen["min_dexterity"] >= MIN_SHARE.get(name, 0.90) * greedy["min_dexterity"]
    travel = chosen["travel_L6"] + chosen["travel_L7"]
    assert travel <= TRAVEL_SHARE.get(name, 0.6) * (greedy["travel_L6"] + greedy["travel_L7"])
    assert chosen["max_dalpha_ds_deg"] < greedy["max_dalpha_ds_deg"] / 10


def midpoints(tp: Toolpath) -> Toolpath:
    """The same path with a sample inserted halfway along every step (geodesic for axes)."""
    n = len(tp)
    pos = np.empty((2 * n - 1, 3))
    pos[0::2] = tp.positions
    pos[1::2] = (tp.positions[:-1] + tp.positions[1:]) / 2
    axes = np.empty((2 * n - 1, 3))
    axes[0::2] = tp.axes
    mid = tp.axes[:-1] + tp.axes[1:]
    axes[1::2] = mid / np.linalg.norm(mid, axis=1)[:, None]
    rapid = np.zeros(2 * n - 1, dtype=bool)
    rapid[0::2] = tp.rapid
    feed = np.repeat(tp.feed, 2)[:-1]
    return replace(tp, positions=pos, axes=axes, rapid=rapid, feed=feed, lines=np.arange(2 * n - 1))


@pytest.mark.parametrize("name", ["raster_5axis.csv", "helix_5axis.csv"])
def test_resampling_the_same_path_does_not_change_the_answer(seed, name):
    """The same knots, the same choice. The knot smoothing's linear system has a
    condition number of about (smoothing length / knot spacing)^6 ~ 1e11, so knot
    positions that differ in the last bit move the smoothed angles by up to ~1e-5 rad
    (0.001 deg); without the smoothing the choice agrees to 1e-9 rad."""
    tp = read_toolpath(SAMPLES / name, seed)
    for settings, tol in ((ResolutionSettings(), 1e-4), (ResolutionSettings(smoothing_length=0), 1e-9)):
        a = resolve(seed, tp, settings, compare=False)
        b = resolve(seed, midpoints(tp), settings, compare=False)
        np.testing.assert_allclose(b.s[0::2], a.s, atol=1e-12)
        for sa, sb in zip(a.segments, b.segments):
            np.testing.assert_allclose(sb.s, sa.s, atol=1e-12)
            np.testing.assert_allclose(sb.alpha, sa.alpha, atol=tol)
            np.testing.assert_allclose(sb.tau, sa.tau, atol=tol)
        np.testing.assert_allclose(wrap_angle(b.alpha[0::2] - a.alpha), 0.0, atol=tol)


@pytest.mark.parametrize("name", ["rapids_5axis.csv", "crossing_5axis.csv"])
def test_resampling_a_repaired_path_keeps_the_quality_of_the_answer(seed, name):
    """Where a finer sampling finds a failing spot between the coarse samples, the repair
    bisects that knot interval, which changes the discrete problem: the choice may move,
    but it stays feasible and as good (dexterity along the path within 5 %)."""
    tp = read_toolpath(SAMPLES / name, seed)
    a = resolve(seed, tp)
    b = resolve(seed, midpoints(tp))
    assert a.ok and b.ok
    for key in ("min_dexterity", "mean_dexterity"):
        assert b.comparison["chosen"][key] == pytest.approx(a.comparison["chosen"][key], rel=0.05)


def test_alpha_winds_continuously_along_the_helix(resolutions, seed):
    r = resolutions["helix_5axis.csv"]
    assert np.max(np.abs(np.diff(r.alpha))) < np.radians(10)
    assert np.ptp(r.alpha) > np.radians(90)


def test_rapids_start_new_segments(resolutions):
    r = resolutions["rapids_5axis.csv"]
    assert [(s.lo, s.hi) for s in r.segments] == [(0, 41), (41, 82), (82, 123)]


def test_untwisted_crossing_is_refused_with_rows(seed):
    """Refused, naming every row; the progress rises to the end through the search of the
    failing rows (the last 5 %, which can take the longest on a misplaced part)."""
    heard = []
    r = resolve(seed, read_toolpath(SAMPLES / "crossing_6axis.csv", seed), compare=False, progress=heard.append)
    assert not r.ok
    assert {x.row for x in r.infeasible} == set(range(201))
    assert all(not x.feasible and x.violations for x in r.infeasible)
    assert heard == sorted(heard) and heard[-1] == 1.0
    assert any(0.95 < f < 1.0 for f in heard)


def test_a_zero_dexterity_crossing_is_located(seed):
    """Six-axis: level, centred and untwisted in the middle; no choice avoids it."""
    t = np.linspace(-1, 1, 81)
    positions = np.column_stack([0.1 * t, np.zeros_like(t), np.full_like(t, 2.0)])
    euler = np.column_stack([np.zeros_like(t), np.radians(30 * np.abs(t)), np.zeros_like(t)])
    euler[t < 0, 0], euler[t < 0, 2] = np.pi, -np.pi       # azimuth flips, torsion stays 0
    n = len(t)
    tp = Toolpath("synthetic", positions, None, euler, None, np.full(n, np.nan), np.zeros(n, bool), np.arange(n))
    r = resolve(seed, tp, compare=False)
    assert not r.ok
    assert len(r.singular_crossings) == 1
    first, last = r.singular_crossings[0]
    assert first <= 40 <= last and last - first < 10


def test_settings_are_validated():
    with pytest.raises(ValueError, match="unknown objective 'speed'"):
        ResolutionSettings(objective="speed")
    with pytest.raises(ValueError, match="alpha_step_deg must divide 360"):
        ResolutionSettings(alpha_step_deg=7.0)


@pytest.mark.parametrize("objective", ["kappa_v", "kappa_w", "sigma_min_ja"])
def test_other_objectives_plan_the_raster(seed, objective):
    tp = read_toolpath(SAMPLES / "raster_5axis.csv", seed)
    r = resolve(seed, tp, ResolutionSettings(objective=objective), compare=False)
    assert r.ok
    measure = {"kappa_v": r.kappa_v, "kappa_w": r.kappa_w, "sigma_min_ja": r.sigma_min_ja}[objective]
    np.testing.assert_array_equal(r.dex, measure)


def test_a_torsion_sign_change_is_refused_in_the_band_and_beyond_it_for_the_mode(seed):
    """Six-axis: torsion from -45 to +45 deg at tilt 40; the rows around torsion 0 fail on
    a dexterity constraint (feasible in no mode), and the rows of positive torsion beyond
    the band are feasible only in the other working mode (det(J_a) < 0)."""
    from pmcam.report.rows import plan_report
    t = np.linspace(0, 1, 41)
    tau = np.radians(-45 + 90 * t)
    euler = np.column_stack([np.zeros_like(t), np.full_like(t, np.radians(40)), tau])
    positions = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.full_like(t, 2.0)])
    n = len(t)
    tp = Toolpath("band", positions, None, euler, None, np.full(n, np.nan), np.zeros(n, bool), np.arange(n) + 2)
    report = plan_report(seed, tp, resolve(seed, tp))
    assert report["feasible"] is False
    def torsion(row):
        return -45 + 90 * (row - 1) / 40
    band = [r for r in report["rows"] if r["violations"][0]["constraint"] != "working_mode"]
    other = [r for r in report["rows"] if r["violations"][0]["constraint"] == "working_mode"]
    assert {r["violations"][0]["constraint"] for r in band} <= {"kappa_v", "kappa_w", "sigma_min_ja"}
    assert band and all(abs(torsion(r["row"])) < 30 and r["modes"] == [] for r in band)
    assert 1 < min(r["row"] for r in band)
    assert other and all(torsion(r["row"]) > 0 and r["modes"] == [-1] for r in other)
    assert max(r["row"] for r in band) < min(r["row"] for r in other) and max(r["row"] for r in other) == 41


def test_a_row_feasible_alone_but_unreached_is_labelled():
    from pmcam.report.rows import DISCONNECTED, row_ranges
    entries = [{"row": 5, "line": 6, "feasible": True, "violations": []},
               {"row": 6, "line": 7, "feasible": True, "violations": []},
               {"row": 9, "line": 10, "feasible": False,
                "violations": [{"constraint": "kappa_v", "value": 0.05, "limit": 0.1}]}]
    groups = row_ranges(entries, include_feasible=True)
    assert [(g["first_row"], g["last_row"], g["constraint"]) for g in groups] == [
        (5, 6, DISCONNECTED), (9, 9, "kappa_v")]
    assert groups[1]["worst_by"] == pytest.approx(0.05)
    assert [g["first_row"] for g in row_ranges(entries)] == [9]


@pytest.mark.parametrize("used, arc, circular", [
    ([1, 1, 1, 1], [0, 1, 2, 3], True),
    ([0, 1, 1, 0, 0, 0], [1, 2], False),
    ([1, 0, 0, 0, 1, 1], [4, 5, 0], False),            # the arc may cross the seam
    ([1, 0, 1, 0, 0, 0], [0, 1, 2], False),            # gaps inside the arc stay in it
], ids=["all", "middle", "across-seam", "with-gap"])
def test_used_arc(used, arc, circular):
    from pmcam.resolve.grid import used_arc as _used_arc
    got, wraps = _used_arc(np.array(used, dtype=bool))
    assert got.tolist() == arc and wraps is circular


def test_dp_does_not_wrap_a_torsion_arc():
    """On an arc of torsions (not the whole circle) the two ends are not neighbours."""
    score = np.full((2, 5, 4), -np.inf)
    score[0, 0, :] = 1.0                      # start at one end of the arc
    score[1, 4, :] = 1.0                      # the other end: adjacent only if it wrapped
    w = np.full(1, 1, dtype=np.int64)
    passable = np.isfinite(score)
    assert _dp(score, passable, np.ones(2), np.zeros(1), np.zeros(1), w, w, True)[2]
    assert not _dp(score, passable, np.ones(2), np.zeros(1), np.zeros(1), w, w, False)[2]


@pytest.mark.parametrize("name", ["helix_5axis.csv", "circle_6axis.csv"])
def test_knot_smoothing_flattens_the_third_derivative_and_keeps_the_rest(seed, name):
    """The sliders' jerk along the path follows alpha'''. Smoothing the knots lowers its
    integral at least fivefold, keeps the end knots, every sample feasible and the
    worst dexterity within 1 %."""
    from scipy.interpolate import BSpline
    tp = read_toolpath(SAMPLES / name, seed)
    rough, smooth = (resolve(seed, tp, ResolutionSettings(smoothing_length=L), compare=False) for L in (0, 0.6))

    def third(seg):
        t = np.concatenate([np.full(4, seg.s[0]), seg.s[2:-2], np.full(4, seg.s[-1])])
        s = np.linspace(seg.s[0], seg.s[-1], 20001)
        return np.trapezoid(BSpline(t, seg.alpha, 3).derivative(3)(s) ** 2, s)
    assert rough.ok and smooth.ok
    for a, b in zip(rough.segments, smooth.segments):
        np.testing.assert_array_equal(b.s, a.s)
        assert third(b) <= third(a) / 5
        assert (b.alpha[0], b.alpha[-1]) == (a.alpha[0], a.alpha[-1])
    assert smooth.dex.min() >= 0.99 * rough.dex.min()


@pytest.mark.parametrize("name", ["helix_5axis.csv", "rapids_5axis.csv", "crossing_5axis.csv",
                                  "crossing_6axis.csv"])
def test_chunked_resolution_equals_unchunked(seed, name):
    """State grids evaluated seven knots at a time (scores on disk, the DP resumed from
    checkpoints) give exactly the choice of one pass over all knots: the same knots, the
    same alpha and torsion everywhere, the same baselines and the same refusals."""
    tp = read_toolpath(SAMPLES / name, seed)
    whole = resolve(seed, tp)
    chunked = resolve(seed, tp, ResolutionSettings(chunk_knots=7))
    assert max(len(s.s) for s in whole.segments) > 4 * 7           # it crosses chunk boundaries
    for a, b in zip(whole.segments, chunked.segments):
        np.testing.assert_array_equal(b.s, a.s)
        np.testing.assert_array_equal(b.alpha, a.alpha)
        np.testing.assert_array_equal(b.tau, a.tau)
        np.testing.assert_array_equal(b.best_over_tau, a.best_over_tau)
    np.testing.assert_array_equal(chunked.alpha, whole.alpha)
    np.testing.assert_array_equal(chunked.actuators, whole.actuators)
    assert chunked.comparison == whole.comparison
    assert [r.row for r in chunked.infeasible] == [r.row for r in whole.infeasible]
    assert chunked.singular_crossings == whole.singular_crossings


def test_a_check_that_takes_an_earlier_one_where_states_repeat_equals_a_fresh_one(resolutions, seed):
    """A repair changes the DP's own knots only around what it bisects; its check takes
    the earlier check's values where a sample's state is exactly the same, and evaluates
    the rest: the same failing rows and the same values, array for array, as a check of
    every sample."""
    from pmcam.resolve import StateSpace
    from pmcam.resolve.verify import MEASURES, failing_samples
    r = resolutions["helix_5axis.csv"]
    space = StateSpace(seed, r.path, r.settings)
    n = len(r.alpha)
    alpha, tau = np.array(r.alpha), np.array(r.tau)
    moved = alpha.copy()
    moved[n // 3: n // 2] += 2.5                 # a stretch where the earlier state differs, some of it infeasible
    earlier = failing_samples(space, 0, n, moved, tau)
    fresh_bad, fresh = failing_samples(space, 0, n, alpha, tau)
    bad, values = failing_samples(space, 0, n, alpha, tau, previous=(moved, tau, earlier[1]))
    np.testing.assert_array_equal(bad, fresh_bad)
    np.testing.assert_array_equal(values.poses, fresh.poses)
    for name in MEASURES:
        np.testing.assert_array_equal(values.measures[name], fresh.measures[name])
    assert earlier[0].size > 0 and not np.array_equal(earlier[1].measures["dex"], fresh.measures["dex"])


@pytest.mark.parametrize("name", ["helix_5axis.csv", "circle_6axis.csv"])
@pytest.mark.parametrize("tool_tilt", [0.0, 35.0])
def test_platform_poses_at_many_torsions_are_the_frame_chain_at_each(name, tool_tilt):
    """The batched poses (k, p, 6) against the definition, T_workpiece T_tool Rz(tau)
    T_tool_in_platform^-1, one torsion at a time, on a turned part and a tilted tool."""
    from pmcam.machine.frames import poses_to_transforms, transforms_to_poses
    from pmcam.machine.rest import load_machine
    from pmcam.resolve import PathPoses
    from pmcam.placement.frame import placement_transform
    machine = load_machine("seed").with_workpiece(placement_transform([0.1, -0.05, 0.2, 33.0, 10.0, -5.0],
                                                                      np.zeros(3), 30.0))
    mount = np.eye(4)
    mount[:3, :3] = poses_to_transforms(np.array([0, 0, 0, 0.0, np.radians(tool_tilt), 0.0]))[:3, :3]
    mount[:3, 3] = machine.tool_in_platform[:3, 3]
    machine = replace(machine, tool_in_platform=mount)
    path = PathPoses(machine, read_toolpath(SAMPLES / name, machine))
    k = 40
    taus = np.radians(np.arange(-180.0, 180.0, 15.0))
    got = path.platform_poses(path.positions[:k], path.rotations[:k], np.broadcast_to(taus, (k, len(taus))))
    assert got.shape == (k, len(taus), 6)
    for j, tau in enumerate(taus):
        tool = np.zeros((k, 4, 4))
        turn = poses_to_transforms(np.array([0, 0, 0, tau if path.five_axis else 0.0, 0.0, 0.0]))[:3, :3]
        tool[:, :3, :3], tool[:, :3, 3], tool[:, 3, 3] = path.rotations[:k] @ turn, path.positions[:k], 1.0
        want = transforms_to_poses(machine.tool_poses_to_platform(tool))
        assert np.abs(poses_to_transforms(got[:, j]) - poses_to_transforms(want)).max() < 1e-14
        assert np.array_equal(path.platform_poses(path.positions[:k], path.rotations[:k], np.full(k, tau)),
                              got[:, j])
