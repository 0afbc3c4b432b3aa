"""Reconfiguration within a cut: where the feasible set of the machine's working mode
splits along the path (samples/reconfigure_6axis.csv: the branch of centre-limb angles
near 10 deg ends near row 45, the one near 170 deg begins near row 26), the cut stops at
the last row its branch reaches, backs off along the tool axis, changes branch and comes
back to that row."""

import math

import numpy as np
import pytest

from pmcam.machine.constraints import evaluate_constraints
from pmcam.machine.dexterity import dexterity_indices
from pmcam.machine.frames import poses_to_transforms, wrap_angle
from pmcam.log.writer import sample_poses
from pmcam.report.rows import plan_report, refusal_reason, timing_report
from pmcam.resolve import ResolutionSettings, resolve
from pmcam.timing import TimingSettings, time_plan
from pmcam.toolpath import read_toolpath

from conftest import SAMPLES, assert_played_unlimited, needs_halrun, play

RETRACT = 0.03          # not the machine file's 0.05 (--retract overrides it)
SWITCH_ROW = 43         # 0-based: row 44


@pytest.fixture(scope="module")
def switched(seed):
    machine = seed.with_retract(RETRACT)
    tp = read_toolpath(SAMPLES / "reconfigure_6axis.csv", machine)
    res = resolve(machine, tp, compare=False)
    timing = time_plan(machine, tp, res)
    poses, alphas = sample_poses(machine, timing.samples, res)
    return tp, res, timing, poses, alphas


def _move_samples(timing, kind):
    """Indices of the output samples of the first move of ``kind``."""
    start = 0.0
    for mv in timing.moves:
        if mv.kind == kind:
            a = int(round(start * 1000))
            return np.arange(a, a + int(round(mv.duration * 1000)) + 1)
        start += mv.duration
    raise AssertionError(kind)


def test_one_switch_passes_where_no_continuous_choice_does(seed, switched):
    tp, res, _, _, _ = switched
    assert res.ok and res.reconfigurations == [SWITCH_ROW]
    head, tail = res.segments
    assert (head.lo, head.hi, tail.lo, tail.hi) == (0, SWITCH_ROW + 1, SWITCH_ROW, 60)
    assert head.entry is None and tail.entry is not None
    # another branch: the centre limb goes more than a quarter turn round
    assert abs(math.degrees(wrap_angle(tail.entry.alpha - res.alpha[SWITCH_ROW]))) > 90
    # the entry is the tail's own state at the switch row, and feasible there
    assert evaluate_constraints(seed, tail.entry.pose[None], np.array([[tail.entry.alpha]])).worst[0, 0] >= 0
    off = resolve(seed, tp, ResolutionSettings(reconfigure=False), compare=False)
    assert not off.ok and not off.reconfigurations
    assert ("passes rows 44-46 (lines 46-48), where the reachable set dies, though every row there is feasible "
            "on its own (--no-reconfigure: the cut may not stop there to change branch)") in refusal_reason(
        plan_report(seed, tp, off))


def test_every_output_sample_is_feasible_in_the_rests_mode(seed, switched):
    _, _, timing, poses, alphas = switched
    worst = evaluate_constraints(seed, poses, alphas[:, None]).worst[:, 0]
    assert len(worst) == len(timing.samples.t) and worst.min() >= -1e-9
    assert np.all(np.sign(dexterity_indices(seed.geometry, poses, alphas[:, None]).det_ja[:, 0]) == 1)


def test_the_tool_backs_off_along_its_axis_and_comes_back_to_the_row(seed, switched):
    _, res, timing, poses, _ = switched
    assert [mv.kind for mv in timing.moves] == ["positioning", "cut", "reconfiguration", "cut", "positioning"]
    idx = _move_samples(timing, "reconfiguration")
    row_tool = poses_to_transforms(res.poses[SWITCH_ROW][None])[0] @ seed.tool_in_platform
    tcp_row, axis = row_tool[:3, 3], row_tool[:3, 2]
    tcp = (poses_to_transforms(poses[idx]) @ seed.tool_in_platform)[:, :3, 3]
    along = (tcp - tcp_row) @ axis
    lateral = np.linalg.norm(tcp - tcp_row - along[:, None] * axis, axis=1)
    assert np.isnan(timing.samples.row[idx[1:-1]]).all()           # no row is cut meanwhile
    np.testing.assert_allclose(tcp[[0, -1]], [tcp_row, tcp_row], atol=1e-7)
    assert along.min() >= -1e-7                                    # never into the part
    assert along.max() >= RETRACT * (1 - 1e-6)
    # short of the retract plane the tool is on its axis line (backing off or coming back)
    # within the plan's tolerance; beyond it the change of branch may go further from the
    # part, never nearer
    assert lateral[along < RETRACT * (1 - 1e-4)].max() < TimingSettings().tolerance
    # and it changes branch: the actuators it ends with are the tail's entry
    np.testing.assert_allclose(timing.samples.position[idx[0]], res.actuators[SWITCH_ROW], atol=1e-9)
    np.testing.assert_allclose(timing.samples.position[idx[-1]], res.segments[1].entry.actuators, atol=1e-9)


def test_the_report_and_the_log_tell_of_the_reconfiguration(seed, switched, tmp_path):
    from mcap.reader import make_reader
    import json
    from pmcam.log import write_plan_log
    tp, res, timing, _, _ = switched
    assert plan_report(seed, tp, res)["reconfigurations"] == [{"row": 44, "line": 46}]
    move = next(mv for mv in timing.moves if mv.kind == "reconfiguration")
    report = timing_report(timing)
    assert report["reconfiguration_time"] == pytest.approx(move.duration, abs=1e-6)
    start = timing.moves[0].duration + timing.moves[1].duration
    [(at, text)] = [(at, text) for at, text in timing.notices if text.startswith("the reconfiguration")]
    assert at == pytest.approx(start, abs=1e-9)
    assert text.startswith(f"the reconfiguration at row 44: the cut stops, the tool backs off {RETRACT:g} mm along "
                           "its axis, the centre limb goes from ")
    path = tmp_path / "plan.mcap"
    write_plan_log(path, seed, tp, res, timing, command="test", settings={}, toolpath_file=SAMPLES /
                   "reconfigure_6axis.csv", warnings=[])
    with open(path, "rb") as f:
        logs = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(f).iter_messages(topics=["/log"])]
    first = min(m.log_time for _, _, m in make_reader(open(path, "rb")).iter_messages(topics=["/joints"]))
    [(ns, message)] = [(ns, m) for ns, m in logs if m["message"] == text]
    assert message["level"] == 2 and ns - first == int(round(start * 1e9))


@needs_halrun
def test_linuxcnc_plays_the_swing_with_its_reconfiguration_unlimited(switched, seed, tmp_path):
    """The exported swing (its reconfiguration and OMPL moves) through LinuxCNC's
    streamer -> limit3 -> sampler at 1 ms: no joint limited, ddt within the limits."""
    from pmcam.jobs.export import export_plan
    _, _, timing, _, _ = switched
    assert "reconfiguration" in [m.kind for m in timing.moves]
    machine = seed.with_retract(RETRACT)
    outcome = export_plan(machine, timing.samples, tmp_path, "swing", forms=("linuxcnc",))
    assert [p.name for p in outcome.files] == ["swing.stream", "swing-load.stream", "swing.hal", "swing-sim.hal"]
    assert_played_unlimited(play(tmp_path, "swing"), machine, outcome.samples)
