"""Exported plans played by controllers: LinuxCNC's ``halrun`` (streamer -> limit3 ->
sampler at the servo period), ROS 2's message types read back by an independent reader
(rosbags, with its own ROS 2 Humble type definitions), and the plain CSV against the log.

(The plan with a reconfiguration is played in tests/timing/test_reconfigure.py, beside the
plan it already makes; conftest's ``play`` runs one halrun at a time, under a lock.)"""

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import SAMPLES, assert_played_unlimited, needs_halrun, play
from pmcam.errors import RefusedError
from pmcam.export import ServoStream, limiter_passes, write_linuxcnc
from pmcam.export.linuxcnc import DIFFERENCE_GAIN
from pmcam.export.ros2 import GOAL_TOPIC, TRAJECTORY_TOPIC
from pmcam.jobs.export import _check_reproduced
from pmcam.log import iter_messages, read_log
from pmcam.machine import ACTUATOR_NAMES, LENGTH_UNITS_M, load_machine
from pmcam.timing import Samples
from pmcam_cli.main import cli

def logged_joints(log) -> tuple[np.ndarray, np.ndarray]:
    """The log's /joints: stamps (ns) and (k, 3, 7) position, velocity, acceleration in mm."""
    scale = LENGTH_UNITS_M["mm"]
    stamps, values = zip(*((ns, [[j[f] / scale for j in m["joints"]] for f in ("position", "velocity", "acceleration")])
                           for ns, m in iter_messages(log, "/joints")))
    return np.array(stamps), np.array(values)


def read_columns(path) -> np.ndarray:
    with open(path) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", *ACTUATOR_NAMES]
    return np.array(rows[1:], dtype=float)


@pytest.fixture(scope="module")
def helix(tmp_path_factory):
    """helix_5axis.csv planned (positioning moves from rest and back) and exported by the CLI."""
    d = tmp_path_factory.mktemp("helix")
    log = d / "helix.mcap"
    planned = CliRunner().invoke(cli, ["plan", str(SAMPLES / "helix_5axis.csv"), "-o", str(log), "--start-time", "0"])
    assert planned.exit_code == 0, planned.output
    exported = CliRunner().invoke(cli, ["export", str(log), "-o", str(d / "out")])
    assert exported.exit_code == 0, exported.output
    return log, d / "out", exported.output


def test_the_csv_is_the_logged_plan_at_the_servo_period(helix):
    log, out, output = helix
    table = read_columns(out / "helix.csv")
    assert np.diff(table[:, 0]) == pytest.approx(np.full(len(table) - 1, 1e-3), abs=1e-9)
    meta = read_log(log).metadata["pmcam"]
    base = int(meta["time_base_ns"])
    stamps, logged = logged_joints(log)
    at = np.round((stamps - base) / 1e6).astype(int)           # the logged samples' indices at 1 ms
    np.testing.assert_allclose(table[at, 1:], logged[:, 0], rtol=0, atol=1e-12)
    assert table[-1, 0] == pytest.approx(float(meta["cycle_time"]), abs=1e-6)
    assert f"{len(table)} samples at 1 ms" in output and "no joint's limiter changes the stream" in output


def test_the_ros2_file_reads_back_with_ros2s_own_types(helix):
    """rosbags decodes the CDR bytes with its own Humble definition of the type, not the file's."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    log, out, _ = helix
    table = read_columns(out / "helix.csv")
    humble = get_typestore(Stores.ROS2_HUMBLE)
    start = int(read_log(log).metadata["pmcam"]["time_base_ns"])
    times, positions, velocities = [], [], []
    with AnyReader([out / "helix-ros2.mcap"]) as reader:
        trajectory = [c for c in reader.connections if c.topic == TRAJECTORY_TOPIC]
        assert [c.msgtype for c in trajectory] == ["trajectory_msgs/msg/JointTrajectory"]
        for connection, ns, raw in reader.messages(connections=trajectory):
            msg = humble.deserialize_cdr(raw, "trajectory_msgs/msg/JointTrajectory")
            stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            assert ns == stamp and list(msg.joint_names) == list(ACTUATOR_NAMES)
            for p in msg.points:
                times.append(stamp - start + p.time_from_start.sec * 10 ** 9 + p.time_from_start.nanosec)
                positions.append(p.positions)
                velocities.append(p.velocities)
        goals = [c for c in reader.connections if c.topic == GOAL_TOPIC]
        (_, _, raw), = reader.messages(connections=goals)
        goal = reader.deserialize(raw, goals[0].msgtype)
    assert np.array_equal(np.array(times), np.arange(len(table)) * 10 ** 6)
    assert np.array_equal(np.array(positions), table[:, 1:])
    stamps, logged = logged_joints(log)                      # the plan's own velocities at the logged samples
    at = np.round((stamps - start) / 1e6).astype(int)
    np.testing.assert_allclose(np.array(velocities)[at[:-1]], logged[:-1, 1], rtol=0, atol=1e-12)
    assert len(goal.trajectory.points) == len(table)
    assert np.array_equal(goal.trajectory.points[-1].positions, table[-1, 1:])


def test_a_plan_that_is_not_the_logged_one_is_refused(helix):
    log, out, _ = helix
    table = read_columns(out / "helix.csv")
    moved = table[:, 1:].copy()
    moved[len(moved) // 2:, 3] += 2e-6
    samples = Samples(table[:, 0], moved, moved * 0, moved * 0, table[:, 0] * np.nan)
    meta = read_log(log).metadata["pmcam"]
    with pytest.raises(RefusedError, match=r"not the logged one \(joint positions differ by up to 2e-06; pmcam "):
        _check_reproduced(log, meta, samples, LENGTH_UNITS_M["mm"])


def test_an_mcap_pmcam_did_not_write_is_refused_as_input(helix):
    _, out, _ = helix
    result = CliRunner().invoke(cli, ["export", str(out / "helix-ros2.mcap"), "-o", str(out / "again")])
    assert result.exit_code == 2
    assert result.output.strip().endswith("helix-ros2.mcap: no pmcam metadata record: not a log pmcam plan wrote")


@pytest.mark.parametrize("period, problem", [("1", "a period with its unit"), ("5us", "between 10us and 100ms"),
                                             ("12.3456789us", "whole number of nanoseconds")])
def test_bad_periods_are_usage_errors(helix, period, problem):
    log, out, _ = helix
    result = CliRunner().invoke(cli, ["export", str(log), "-o", str(out / "x"), "--period", period])
    assert result.exit_code == 2 and problem in result.output


@needs_halrun
def test_linuxcnc_plays_the_five_axis_plan_unlimited(helix):
    _, out, _ = helix
    assert_played_unlimited(play(out, "helix"), load_machine("seed"), len(read_columns(out / "helix.csv")))


@needs_halrun
def test_linuxcnc_clips_a_stream_too_fast_where_pmcam_says_it_would(helix, tmp_path):
    """The helix at twice its speed: limit3 changes it, first at the sample limiter_passes names."""
    _, out, _ = helix
    machine = load_machine("seed")
    fast = read_columns(out / "helix.csv")[::2, 1:]
    stream = ServoStream(1e-3, fast, ACTUATOR_NAMES, "mm", 0)
    vmax, amax = machine.actuators.velocity_max, machine.actuators.acceleration_max
    write_linuxcnc(tmp_path, stream, vmax, amax, "fast", "helix at twice its speed")
    sampled = play(tmp_path, "fast")
    passes = limiter_passes(fast, 1e-3, vmax, amax)
    assert not passes.all()
    for j in range(7):
        changed = np.flatnonzero(sampled[:, j] != 0.0)
        expected = np.flatnonzero(~passes[:, j])
        assert (changed[:1] == expected[:1]).all(), (j, changed[:3], expected[:3])
    assert np.abs(sampled[:, :7]).max() / DIFFERENCE_GAIN > 1e-4       # clipped by more than rounding
