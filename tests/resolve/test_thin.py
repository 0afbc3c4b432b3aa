"""Thin passages: where the feasible band in (torsion, alpha) is thinner than the grid,
the segment is solved again on finer grids, locally, down to the finest step."""

import numpy as np
import pytest

from pmcam.resolve import ResolutionSettings, resolve
from pmcam.resolve.dp import RunProblem, dp, solve_run
from pmcam.resolve.passage import fine_arc, upsampled
from pmcam.toolpath import Toolpath

from conftest import SAMPLES


def spiral(peak_deg: float, n: int = 800) -> Toolpath:
    """The tool axis over the centre leaning from tilt 46 to ``peak_deg`` and back (the
    passage of samples/thin_passage_5axis.csv, without its lead-in): at tilt 52.5 the
    feasible band is about 1.5 deg wide in torsion, at 52.7 it is gone in the rest's mode."""
    u = np.linspace(0.0, 1.0, n)
    tilt = np.radians(46.0 + (peak_deg - 46.0) * np.sin(np.pi * u) ** 2)
    axes = np.column_stack([np.sin(tilt), np.zeros(n), np.cos(tilt)])
    positions = np.column_stack([np.zeros(n), np.zeros(n), np.full(n, 2.0)])
    return Toolpath("spiral", positions, axes, None, None, np.full(n, 30.0), np.zeros(n, bool), np.arange(n) + 2)


def test_the_band_is_thinner_than_the_coarse_grid_and_the_finer_grid_plans_it(seed):
    """On the 5 deg grid alone the passage is refused; refined down to 1.25 deg (the
    default) it plans, and the timed plan passes every constraint at every output sample
    (forward kinematics of the executed actuator values)."""
    from pmcam.log.writer import sample_poses
    from pmcam.machine.constraints import evaluate_constraints
    from pmcam.timing import time_plan
    tp = spiral(52.55)
    coarse = resolve(seed, tp, ResolutionSettings(finest_step_deg=5.0), compare=False)
    assert not coarse.ok and coarse.finest_step_deg is None
    fine = resolve(seed, tp, compare=False)
    assert fine.ok and fine.finest_step_deg == 1.25
    assert len(fine.segments[0].alphas) == 288                 # the segment's own, finer grid
    timing = time_plan(seed, tp, fine)
    poses, alphas = sample_poses(seed, timing.samples, fine)
    worst = evaluate_constraints(seed, poses, alphas[:, None]).worst[:, 0]
    assert len(worst) == len(timing.samples.t) and worst.min() >= -1e-9


def test_a_closed_passage_is_refused_naming_the_rows_and_the_finest_step(seed):
    """At tilt 52.7 the band of the rest's working mode closes: refused on the finest grid,
    naming the rows that only the other mode holds, in seconds."""
    import time
    from pmcam.report.rows import plan_report, refusal_reason
    tp = spiral(52.7)
    start = time.perf_counter()
    r = resolve(seed, tp)
    assert not r.ok and time.perf_counter() - start < 60      # (seconds here; minutes before)
    reason = refusal_reason(plan_report(seed, tp, r))
    assert reason.startswith("76 of 800 poses cannot be made feasible on grids refined down to 1.25 deg; "
                             "76 of them (rows 363-438) are feasible only in the other working mode")


def test_the_dp_says_where_its_reachable_set_dies():
    """Two runs of feasible cells that no transition joins: no path, and the knot where the
    forward reachable set empties."""
    score = np.full((6, 1, 36), -np.inf)
    score[:3, 0, 0:4] = 1.0
    score[3:, 0, 18:22] = 1.0
    run = RunProblem(np.linspace(0, 1, 6), lambda u, v: (score[u:v], np.isfinite(score[u:v])), 1e-3, 1.0,
                     36, 1, 4, 0.0, False, 4)
    choice = solve_run(run)
    assert not choice.found and choice.died_at == 3


def test_upsampled_states_sit_on_every_second_cell_and_pass_between_feasible_neighbours():
    scores = np.full((1, 3, 4), -np.inf, dtype=np.float32)
    scores[0, 0, 1] = scores[0, 0, 2] = 0.5
    scores[0, 1, 2] = 0.25
    padded, padded_through = upsampled(scores, np.isfinite(scores), circular_tau=False)
    assert padded.shape == (1, 7, 8)                          # a fine cell beyond each end of the arc
    assert np.isneginf(padded[:, [0, -1]]).all() and not padded_through[:, [0, -1]].any()
    fine, through = padded[:, 1:-1], padded_through[:, 1:-1]
    np.testing.assert_array_equal(fine[:, ::2, ::2], scores)
    assert np.isneginf(fine[:, 1::2]).all() and np.isneginf(fine[:, :, 1::2]).all()
    assert through[0, 0, 3] and not through[0, 0, 1]          # between (0,1)-(0,2); not (0,0)-(0,1)
    assert through[0, 1, 4] and not through[0, 1, 2]          # between (0,2)-(1,2) along torsion
    assert not through[0, 1, 3]                               # the corner needs all four
    cells, circular, _ = fine_arc((np.array([35, 0, 1]), False, True), 72)
    np.testing.assert_array_equal(cells, [69, 70, 71, 0, 1, 2, 3])   # the arc's fine cells, one beyond each end
    assert not circular and len(cells) == padded.shape[1]


@pytest.mark.parametrize("shift", [1, 2])
def test_a_band_moving_on_the_coarse_grid_is_followed_on_the_finer_lattice(shift):
    """A feasible band moving ``shift`` coarse cells a knot: the DP finds it on the coarse
    grid, and on its upsampled finer lattice with widths twice as many cells."""
    k, m = 8, 36
    score = np.full((k, 1, m), -np.inf)
    for i in range(k):
        score[i, 0, (shift * i + np.arange(3)) % m] = 1.0
    w = np.full(k - 1, 4, dtype=np.int64)
    _, _, found = dp(score, np.isfinite(score), np.ones(k), np.zeros(k - 1), np.zeros(k - 1), w, w, False)
    fine, through = upsampled(score.astype(np.float32), np.isfinite(score), circular_tau=False)
    ia, _, found_fine = dp(fine.astype(np.float64), through, np.ones(k), np.zeros(k - 1), np.zeros(k - 1),
                           2 * w, 2 * w, False)
    assert found and found_fine and np.all(ia % 2 == 0)


@pytest.mark.parametrize("peak, infeasible", [(52.55, 0), (52.7, 76)])
def test_the_sparse_screen_of_check_changes_no_rows_answer(seed, peak, infeasible):
    """pmcam check proves most rows feasible on grids 8, 4 and 2 times sparser (their
    states are states of the full grid) and searches only the rest in full: the same
    infeasible rows as the full search of every row, the thin band's rows (feasible on
    the 1.25 deg grid alone) among those searched."""
    from pmcam.resolve import PathPoses, StateSpace, search_rows
    from pmcam.resolve.diagnostics import feasible_rows
    tp = spiral(peak)
    settings = ResolutionSettings()
    path = PathPoses(seed, tp)
    space, finest = StateSpace(seed, path, settings), StateSpace(seed, path, settings.finest(seed.geometry.r))
    rows = np.arange(len(tp))
    full = [r.row for r in search_rows(space, rows, finest) if not r.feasible]
    proved = feasible_rows(space, settings, rows)
    screened = [r.row for r in search_rows(space, rows[~proved], finest) if not r.feasible]
    assert screened == full and len(full) == infeasible
    assert proved.sum() > 0.8 * len(tp) and not proved[400]          # the peak needs the fine grid


@pytest.mark.parametrize("dip, cell", [(0.92, 0), (0.93, 4)])
def test_the_dp_keeps_a_floor_above_the_kept_one_for_the_smoothing(dip, cell):
    """Two disconnected bands of alpha: cell 0 at dexterity 1 everywhere (the best
    minimum, so the kept floor is 0.9), cell 4 at 2 except one knot at ``dip``. The DP
    keeps its own floor a quarter of the way from the kept floor to the best (0.925),
    so a dip to 0.92 rules cell 4 out and one to 0.93 does not; it reports the kept
    floor, the one the smoothing after it holds."""
    score = np.full((5, 1, 8), -np.inf)
    score[:, 0, 0] = 1.0
    score[:, 0, 4] = 2.0
    score[2, 0, 4] = dip
    run = RunProblem(np.linspace(0, 1, 5), lambda u, v: (score[u:v], np.isfinite(score[u:v])), 1e-3, 1.0,
                     8, 1, 2, 0.9, False, 8)
    choice = solve_run(run)
    assert choice.found and choice.floor == pytest.approx(0.9)
    np.testing.assert_array_equal(choice.alpha_index, np.full(5, cell))


def test_knots_smoothed_again_where_the_smoothed_curve_failed_between_knots(seed, monkeypatch):
    """With the DP's floor at the kept one (no room for the smoothing), the thin-passage
    sample's smoothed knots fail at 38 samples between knots where the DP's own knots
    hold. Rather than take the DP's knots (whose actuator path turns sharply at rows
    3656-3660, where the machine would stop), the knots are smoothed again, checked at
    those samples too: every sample feasible, and the actuator path turns only where
    the toolpath does (row 4003, where its motion changes from the spiral to the lean,
    and row 6002, where the lean reverses)."""
    from pmcam.resolve import dp as dp_module
    from pmcam.timing.blend import corner_rows
    from pmcam.toolpath import read_toolpath
    from conftest import SAMPLES
    monkeypatch.setattr(dp_module, "FLOOR_HEADROOM", 0.0)
    tp = read_toolpath(SAMPLES / "thin_passage_5axis.csv", seed)
    r = resolve(seed, tp, compare=False)
    assert r.ok and r.worst.min() >= 0
    np.testing.assert_array_equal(corner_rows(r.actuators, 0, len(tp))[0], [4003, 6002])


EDGE_ROWS = """x,y,z,i,j,k,motion
-0.36758,0.00072,-0.0262,-0.415803023002,0.588325883003,0.693527578003,rapid
-0.36764,0.00067,-0.02619,-0.415823558883,0.588311368835,0.693527577806,cut
-0.38313,-0.01252,-0.02442,-0.420668361093,0.58460339913,0.693741303154,cut
-0.38318,-0.01256,-0.02441,-0.420678564916,0.584596056884,0.693741302862,cut
-0.40311,-0.0298,-0.02208,-0.424643532994,0.581542414992,0.693892130991,cut
"""


@pytest.mark.parametrize("pad", [1, 0])
def test_a_band_of_the_torsion_limit_beyond_the_coarse_arc_is_found_on_the_finer_grid(tmp_path, monkeypatch, pad):
    """Five rows of the LinuxCNC boat as `pmcam setup` placed it (setup 2 on the tilted
    tool): the tilt and torsion limits leave these rows a torsion band near 52.5 deg, between
    the 5 deg grid's 50 (outside the limits for every row) and 55 (inside for a
    neighbour: the coarse arc's end). The finer grids reach it only through the cells they
    add beyond the coarse arc's ends; without them (pad 0) the path is refused, and the
    refusal names every row as feasible alone but reached by no continuous choice."""
    from pmcam.jobs.check import CheckOptions, run_check
    from pmcam.jobs.inputs import InputOptions
    import pmcam.resolve.passage as passage
    monkeypatch.setattr(passage, "PAD", pad)
    (tmp_path / "edge.csv").write_text(EDGE_ROWS)
    (tmp_path / "setup.toml").write_text(
        f'inherits = "{SAMPLES / "seed-dm-tilted-tool.toml"}"\nname = "boat-setup-2"\n[workpiece]\n'
        "origin = [-0.539370583, 0.274605503, 1.93092859]\nzyz_deg = [48.5245418, 10.0735686, 122.070517]\n")
    out = run_check(tmp_path / "edge.csv", CheckOptions(InputOptions(machine=str(tmp_path / "setup.toml")), path=True))
    assert out.infeasible == 0                                      # every row feasible on its own
    if pad:
        assert out.report["path"] == {"followed": True, "reconfigurations": 0, "reason": None}
    else:
        assert out.report["path"]["reason"] == (
            "5 of 5 poses cannot be made feasible on grids refined down to 1.25 deg (5 of them are feasible "
            "alone, but no continuous choice reaches them); nothing was planned")
