import json

import numpy as np
import pytest
from click.testing import CliRunner

from pmcam.constraints import evaluate_constraints
from pmcam.dexterity import dexterity_indices
from pmcam.machine import Machine
from pmcam.workspace import PoseGrid, analyse, axis_values, dexterity_map
from pmcam_cli.main import cli


def small_grid():
    return PoseGrid(axis_values(-0.3, 0.3, 0.3), axis_values(-0.3, 0.3, 0.3), axis_values(1.95, 2.15, 0.2),
                    axis_values(0, 240, 120), axis_values(0, 60, 20), axis_values(-60, 60, 30), alpha_step_deg=20.0)


@pytest.fixture(scope="module")
def seed_result():
    from pmcam.rest import load_machine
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


def test_workspace_command_writes_report_csv_and_pictures(tmp_path):
    out = tmp_path / "ws"
    result = CliRunner().invoke(cli, ["workspace", "-o", str(out), "--x", "-0.2,0.2,0.2", "--y", "-0.2,0.2,0.2",
                                      "--z", "2.0,2.1,0.1", "--azimuth", "0,180,180", "--tilt", "0,40,20",
                                      "--torsion", "-40,40,40", "--alpha-step", "30", "--map-z", "2.0"])
    assert result.exit_code == 0, result.output
    assert "adaptive centre limb" in result.output and "workspace " not in result.output.split("\n")[0][:10]
    report = json.loads((out / "workspace.json").read_text())
    assert report["sampled_poses"] == 9 * 2 * (1 + 2 * 2) * 3
    assert (out / "workspace.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "dexterity.png").read_bytes()[:4] == b"\x89PNG"
    lines = (out / "dexterity_z2.csv").read_text().splitlines()
    assert lines[0] == "x,y,z,kappa_v_max,kappa_w_max" and len(lines) == 1 + 17 * 17
    points = (out / "workspace_points.csv").read_text().splitlines()
    assert points[0] == "x,y,z,feasible_orientations,share,fixed_alpha_feasible"


def test_bad_range_is_a_usage_error(tmp_path):
    result = CliRunner().invoke(cli, ["workspace", "-o", str(tmp_path), "--x", "1,0,0.1"])
    assert result.exit_code == 2
