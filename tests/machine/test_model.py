import math

import numpy as np
import pytest

from pmcam.errors import MachineFileError
from pmcam.machine.frames import poses_to_transforms
from pmcam.machine.model import Machine
from pmcam.machine.rest import load_machine

from conftest import write_file


def test_seed_carries_the_papers_design(seed):
    g = seed.geometry
    assert (g.R, g.r, g.a, g.b, g.c) == (1.5, 0.5, 2.0, 0.5, 2.0)
    assert seed.singularity.kappa_v_min == 0.1 and seed.singularity.det_jtheta5_min == 0.1
    assert math.degrees(seed.tilt_max) == pytest.approx(60.0)
    assert seed.length_unit == "mm"


def test_seed_dm_is_seed_in_decimetres(seed):
    dm = load_machine("seed-dm")
    assert dm.length_unit == "dm" and dm.name == "seed-dm"
    assert dm.geometry == seed.geometry
    np.testing.assert_array_equal(dm.actuators.stroke_max, seed.actuators.stroke_max)


def test_user_file_inherits_what_it_leaves_out(tmp_path, seed):
    m = Machine.from_toml(write_file(tmp_path, 'name = "mine"\n[tool]\nfeed_default = 120.0\n'))
    assert m.name == "mine" and m.feed_default == 120.0 and m.retract == seed.retract == 0.05
    assert m.geometry == seed.geometry
    np.testing.assert_array_equal(m.rest_pose, seed.rest_pose)


def test_machine_file_round_trips_through_to_toml(tmp_path, seed):
    again = Machine.from_toml(write_file(tmp_path, seed.to_toml()))
    assert again.geometry == seed.geometry
    assert again.settings == seed.settings


@pytest.mark.parametrize("text, key, words", [
    ('colour = "red"\n', "colour", "unknown key"),
    ('[geometry]\nd = 1.0\n', "geometry.d", "unknown key"),
    ('[geometry]\nR = "big"\n', "geometry.R", "expected a number"),
    ('[geometry]\nb = -0.5\n', "geometry.b", "must be positive"),
    ('[geometry]\na = 0.9\n', "geometry.a", "link too short to reach"),
    ('[geometry]\nc = 0.4\n', "geometry.c", "link too short to reach"),
    ('[actuators]\nstroke_min = [3.0, -0.5, 1.5, -0.5, 1.5, -2.0, -2.0]\n', "actuators.stroke_min[0]", "min above max"),
    ('[actuators]\nvelocity_max = [5.0, 5.0]\n', "actuators.velocity_max", "list of 7"),
    ('[actuators]\njerk_max = [1, 1, 1, 1, 1, 1, 0]\n', "actuators.jerk_max[6]", "must be positive"),
    ('[orientation]\ntilt_max_deg = 0.0\n', "orientation.tilt_max_deg", "must be in"),
    ('[singularity]\nkappa_v_min = 1.5\n', "singularity.kappa_v_min", "at most 1"),
    ('[tool]\nretract = 0\n', "tool.retract", "must be positive"),
    ('length_unit = "furlong"\n', "length_unit", "expected one of"),
    ('geometry = 3\n', "geometry", "expected a table"),
    ('[rest]\npose = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]\n', "rest.pose", "rest configuration is outside"),
], ids=["unknown-top", "unknown-nested", "wrong-type", "negative-length", "pus-too-short",
        "centre-too-short", "min-above-max", "wrong-length", "zero-jerk", "zero-tilt",
        "kappa-above-one", "zero-retract", "bad-unit", "table-expected", "infeasible-rest"])
def test_machine_file_errors_name_the_key_and_file(tmp_path, text, key, words):
    path = write_file(tmp_path, text)
    with pytest.raises(MachineFileError) as err:
        load_machine(path)
    assert err.value.key == key
    assert str(err.value).startswith(f"{path}: {key}: ")
    assert words in str(err.value)


def test_home_rest_pose_is_refused_because_it_is_singular(tmp_path):
    with pytest.raises(MachineFileError, match="sigma_min_ja = 0 "):
        load_machine(write_file(tmp_path, '[rest]\npose = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]\n'))


def test_parsing_is_pure_and_the_rest_is_checked_where_a_machine_is_loaded(tmp_path):
    """Machine.from_toml only parses (a singular rest parses); load_machine, which every
    command uses, refuses it naming rest.pose."""
    path = write_file(tmp_path, '[rest]\npose = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]\n')
    assert Machine.from_toml(path).rest_pose[2] == 2.0
    with pytest.raises(MachineFileError) as err:
        load_machine(path)
    assert err.value.key == "rest.pose"


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(MachineFileError, match="not valid TOML"):
        Machine.from_toml(write_file(tmp_path, "name = \n"))
    with pytest.raises(MachineFileError, match="no such machine file"):
        load_machine(tmp_path / "absent.toml")


def test_tool_and_workpiece_frames_round_trip(tmp_path):
    m = Machine.from_toml(write_file(tmp_path, """
[tool]
tcp_offset = [0.0, 0.05, -0.3]
zyz_deg = [30.0, 40.0, -20.0]
[workpiece]
origin = [0.1, -0.2, 1.5]
zyz_deg = [15.0, 0.0, 0.0]
"""))
    rng = np.random.default_rng(5)
    tools = poses_to_transforms(np.column_stack([rng.normal(0, 0.1, (20, 3)),
                                                 rng.uniform(-1, 1, (20, 3))]))
    platform = m.tool_poses_to_platform(tools)
    np.testing.assert_allclose(m.platform_to_tool_poses(platform), tools, atol=1e-13)
    # The TCP sits at tcp_offset in the platform frame.
    tcp = platform[:, :3, :3] @ np.array([0.0, 0.05, -0.3]) + platform[:, :3, 3]
    expected = (m.workpiece_in_base @ tools)[:, :3, 3]
    np.testing.assert_allclose(tcp, expected, atol=1e-13)


def test_work_offset_overrides_the_origin(seed):
    moved = seed.with_work_offset([0.0, 0.0, 2.1])
    np.testing.assert_array_equal(moved.workpiece_in_base[:3, 3], [0.0, 0.0, 2.1])
    assert moved.settings["workpiece"]["origin"] == [0.0, 0.0, 2.1]
    assert seed.settings["workpiece"]["origin"] == [0.0, 0.0, 0.0]
