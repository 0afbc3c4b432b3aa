import json

import numpy as np
import pytest
from click.testing import CliRunner

from pmcam.machine.constraints import evaluate_constraints
from pmcam.machine.dexterity import dexterity_indices
from pmcam.machine.model import Machine
from pmcam.workspace import PoseGrid, analyse, axis_values, dexterity_map
from pmcam_cli.main import cli


def small_grid():
    return PoseGrid(axis_values(-0.3, 0.3, 0.3), axis_values(-0.3, 0.3, 0.3), axis_values(1.95, 2.15, 0.2),
                    axis_values(0, 240, 120), axis_values(0, 60, 20), axis_values(-60, 60, 30), alpha_step_deg=20.0)


@pytest.fixture(scope="module")
def seed_result():
    from pmcam.machine.rest import load_machine
    return analyse(load_machine("seed"), small_grid())


def test_adaptive_workspace_contains_the_fixed_alpha_one(seed_result):
    assert np.all(seed_result.adaptive[seed_result.fixed])
    assert seed_result.adaptive.sum() > seed_result.fixed.sum() > 0
    # the best fixed alpha really is the best: its count is the largest per-alpha count
    assert seed_result.fixed.sum() == seed_result.per_alpha_counts.max()


def test_peripheral_limbs_only_is_the_widest(seed_result):
    assert np.all(seed_result.peripheral[seed_result.adaptive])


def test_adaptive_flags_equal_a_direct_evaluation(seed, seed_result):
    grid = seed_result.grid
    rng = np.random.default_rng(0)
    for c, o in zip(rng.integers(0, seed_result.positions.shape[0], 20),
                    rng.integers(0, seed_result.orientations.shape[0], 20)):
        pose = np.concatenate([seed_result.positions[c], seed_result.orientations[o]])[None, :]
        # the paper's workspace holds the states of either working mode
        direct = evaluate_constraints(seed, pose, grid.alphas).worst_either_mode[0] >= 0
        assert direct.any() == seed_result.adaptive[c, o]


@pytest.mark.parametrize("section, key, value", [
    ("singularity", "kappa_w_min", 0.05), ("singularity", "sigma_min_ja_min", 0.05),
    ("singularity", "det_jtheta5_min", 0.01), ("passive_joints", "max_angle_deg", 120.0),
    ("orientation", "torsion_max_deg", 90.0),
], ids=lambda v: str(v))
def test_relaxing_a_threshold_never_shrinks_the_workspace(seed_result, section, key, value):
    relaxed = Machine.from_toml_text(f"[{section}]\n{key} = {value}\n")
    again = analyse(relaxed, seed_result.grid)
    assert np.all(again.adaptive[seed_result.adaptive])
    assert np.all(again.peripheral[seed_result.peripheral])


def test_dexterity_map_equals_direct_evaluation(seed):
    grid = small_grid()
    dmap = dexterity_map(seed, grid, 2.0, x=[-0.2, 0.1], y=[0.0, 0.3])
    orientations = grid.orientations()
    for iy, y in enumerate(dmap.y):
        for ix, x in enumerate(dmap.x):
            poses = np.column_stack([np.tile([x, y, 2.0], (len(orientations), 1)), orientations])
            dex = dexterity_indices(seed.geometry, poses, grid.alphas)
            assert dmap.kappa_v[iy, ix] == pytest.approx(dex.kappa_v.max())
            assert dmap.kappa_w[iy, ix] == pytest.approx(dex.kappa_w.max())


def test_summary_counts(seed_result):
    s = seed_result.summary()
    assert s["sampled_poses"] == seed_result.adaptive.size
    assert s["adaptive"]["poses"] == seed_result.adaptive.sum()
    assert s["adaptive"]["volume"] == pytest.approx(s["adaptive"]["fraction"] * s["box_volume"])


def test_workspace_command_writes_report_meshes_and_pictures(tmp_path):
    out = tmp_path / "ws"
    result = CliRunner().invoke(cli, ["workspace", "-o", str(out), "--step", "0.4", "--levels", "1",
                                      "--orientation-step", "60", "--alpha-step", "30", "--map-z", "2.0",
                                      "--map-step", "0.1", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert "grown until no feasible position lay on its faces" in result.output
    report = json.loads((out / "workspace.json").read_text())
    assert report["box_grown"] and report["runs_past_box"] == [] and report["resolution"] == pytest.approx(0.2)
    maximal = report["kinds"]["maximal"]
    assert maximal["adaptive"]["volume"] > maximal["fixed_alpha"]["volume"] > 0
    assert maximal["adaptive_over_fixed"] == pytest.approx(maximal["adaptive"]["volume"] / maximal["fixed_alpha"]["volume"])
    for name in ("workspace.png", "dexterity.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert "mesh/" not in report["meshes"][0] and (out / "mesh" / "maximal_adaptive.ply").read_text().startswith("ply\n")
    lines = (out / "dexterity_z2.csv").read_text().splitlines()
    assert lines[0] == "x,y,z,kappa_v_max,kappa_w_max" and len(lines) == 1 + 9 * 9
    points = (out / "workspace_points.csv").read_text().splitlines()
    assert points[0].startswith("x,y,z,evaluated,maximal_adaptive,maximal_adaptive_rest_mode")


def test_a_fixed_box_is_not_grown_and_the_report_says_where_the_workspace_runs_past_it(tmp_path):
    out = tmp_path / "ws"
    result = CliRunner().invoke(cli, ["workspace", "-o", str(out), "--x", "-0.4,0.4,0.1", "--y", "-0.4,0.4,0.1",
                                      "--z", "1.9,2.3,0.1", "--step", "0.4", "--levels", "0", "--orientation-step", "60",
                                      "--alpha-step", "30", "--map-z", "2.0", "--map-step", "0.2", "--jobs", "1"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "workspace.json").read_text())
    assert not report["box_grown"] and report["box"] == [[-0.4, -0.4, 1.9], [0.4, 0.4, 2.3]]
    assert set(report["runs_past_box"]) == {"x-", "x+", "y-", "y+", "z-", "z+"}
    assert "the workspace runs past the box at x-, x+, y-, y+, z-, z+" in result.output


def test_bad_range_is_a_usage_error(tmp_path):
    result = CliRunner().invoke(cli, ["workspace", "-o", str(tmp_path), "--x", "1,0,0.1", "--y", "0,1,1", "--z", "0,1,1"])
    assert result.exit_code == 2
    result = CliRunner().invoke(cli, ["workspace", "-o", str(tmp_path), "--x", "0,1,0.1"])
    assert result.exit_code == 2 and "--x, --y and --z give a box together" in result.output
