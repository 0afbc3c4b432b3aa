"""Corner blends: the geometry of the measure, the corners found, and cuts that round
gentle corners within the tolerances without stopping and stop at sharp ones."""

import numpy as np
import pytest

from pmcam.machine.frames import poses_to_transforms
from pmcam.machine.kinematics import forward_kinematics
from pmcam.resolve import resolve
from pmcam.timing import TimingSettings, time_plan
from pmcam.timing.blend import CORNER_DEG, corner_rows, polyline_deviation
from pmcam.toolpath import read_toolpath

from conftest import write_zigzag, zigzag


def planned(tmp_path, seed, turns, settings=TimingSettings()):
    tp = read_toolpath(write_zigzag(tmp_path / "zigzag.csv", turns), seed)
    res = resolve(seed, tp, compare=False)
    return tp, res, time_plan(seed, tp, res, settings)


def test_polyline_deviation_is_the_distance_to_the_nearest_segment_and_the_axis_angle_there():
    """Where the length tolerance is the tight one, the point measured is the TCP's
    nearest and the axis angle is the one there."""
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])
    axes = np.array([[0.0, 0, 1], [0, 0, 1], [np.sin(0.2), 0, np.cos(0.2)]])
    tcp = np.array([[0.5, 0.1, 0.0], [1.2, 0.5, 0.0], [1.1, -0.1, 0.0]])
    axis = np.array([[0.0, 0, 1], [0, 0, 1], [0, 0, 1]])
    dev, ang = polyline_deviation(positions, axes, 0, 3, np.array([0.5, 1.5, 1.0]), tcp, axis, (1e-3, 1e3))
    np.testing.assert_allclose(dev, [0.1, 0.2, np.hypot(0.1, 0.1)], atol=1e-12)
    # the second point is nearest (1, 0.5), halfway along the second segment
    half = np.array([np.sin(0.2), 0, 1 + np.cos(0.2)]) / 2
    np.testing.assert_allclose(ang, [0.0, np.degrees(np.arccos(half[2] / np.linalg.norm(half))), 0.0], atol=1e-9)


def test_where_the_tcp_stands_still_the_axis_is_measured_against_the_nearest_programmed_axis():
    """A pure rotation (every row at one point, the axis turning 1 deg a row): a tool axis
    between two rows' axes deviates from the programmed sweep by 0, whatever the row
    it is reported near; one beyond the sweep by its angle to the sweep's end."""
    n = 10
    tilt = np.radians(np.arange(n, dtype=float))
    axes = np.column_stack([np.sin(tilt), np.zeros(n), np.cos(tilt)])
    positions = np.zeros((n, 3))
    query = np.radians([3.5, 3.5, 12.0])
    axis = np.column_stack([np.sin(query), np.zeros(3), np.cos(query)])
    dev, ang = polyline_deviation(positions, axes, 0, n, np.array([3.0, 8.0, 8.5]), np.zeros((3, 3)), axis,
                                  (1e-3, 0.1))
    np.testing.assert_allclose(dev, 0.0, atol=1e-15)
    np.testing.assert_allclose(ang, [0.0, 0.0, 3.0], atol=1e-6)


def test_an_axis_on_a_wide_turn_between_two_rows_is_on_the_programmed_sweep():
    """The TCP standing still while the axis turns 36 deg in one row: every axis of the
    sweep between the two rows' axes (the geodesic the interpolation follows) deviates by
    0, wherever along it; one lifted 0.2 deg off the sweep's plane by 0.2 deg. (The
    chord's foot of the perpendicular measured 0.34 deg a quarter of the way along.)"""
    positions = np.zeros((2, 3))
    axes = np.array([[0.0, 0.0, 1.0], [np.sin(np.radians(36.0)), 0.0, np.cos(np.radians(36.0))]])
    along = np.radians([0.0, 9.0, 18.0, 27.0, 36.0, 9.0])
    lift = np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 0.2])
    axis = np.column_stack([np.sin(along) * np.cos(lift), np.sin(lift), np.cos(along) * np.cos(lift)])
    dev, ang = polyline_deviation(positions, axes, 0, 2, np.linspace(0.0, 1.0, 6), np.zeros((6, 3)), axis,
                                  (1e-3, 0.1))
    np.testing.assert_allclose(dev, 0.0, atol=1e-15)
    np.testing.assert_allclose(ang, [0.0, 0.0, 0.0, 0.0, 0.0, 0.2], atol=1e-5)   # arccos near 1


def test_a_wide_turn_on_the_spot_plans_within_the_angle_tolerance(tmp_path, seed):
    """A line, then the tool axis turning 30 deg in one row with the TCP still, then a line
    on: planned (it was refused, "the tool axis by 0.198 deg"), and on every cutting output
    sample the axis within --angle-tolerance of the programmed sweep."""
    def axis(tx, ty):
        v = np.array([np.sin(np.radians(ty)), -np.sin(np.radians(tx)), 1.0])
        return v / np.linalg.norm(v)
    rows = [(x, 0.0, 2.0, *axis(0.0, 30.0)) for x in np.linspace(-0.1, 0.0, 21)]
    rows += [(0.0, y, 2.0, *axis(40.0, 30.0)) for y in np.linspace(0.0, 0.1, 21)]
    path = tmp_path / "turn.csv"
    np.savetxt(path, np.array(rows), fmt="%.9f", delimiter=",", header="x,y,z,i,j,k", comments="")
    tp = read_toolpath(path, seed)
    res = resolve(seed, tp, compare=False)
    timing = time_plan(seed, tp, res)
    (dev, ang), _ = _output_deviation(seed, tp, res, timing)
    assert dev.max() <= TimingSettings().tolerance and ang.max() <= TimingSettings().angle_tolerance
    assert timing.max_axis_deviation <= TimingSettings().angle_tolerance


def test_corner_rows_are_the_rows_where_the_chords_turn():
    rows = zigzag([30.0, 90.0, 5.0])
    q = np.column_stack([rows, np.zeros((len(rows), 4))])
    q = np.insert(q, 60, q[60], axis=0)                      # a repeated row does not hide the turn
    found, turns = corner_rows(q, 0, len(q))
    np.testing.assert_array_equal(found, [39, 79])
    np.testing.assert_allclose(turns, [30.0, 90.0], atol=1e-6)
    assert CORNER_DEG > 5.0


def _output_deviation(machine, tp, res, timing):
    """TCP and tool-axis deviations (from the programmed polyline) of every cutting
    output sample, by forward kinematics, at the programmed point where they are jointly
    smallest against the default tolerances, every plan's here (unit weights chose the
    point nearest in axis where the axis turns at a corner, and reported the TCP far
    from it)."""
    s = timing.samples
    cut = np.flatnonzero(np.isfinite(s.row))
    row = np.asarray(s.row)[cut]
    fk = forward_kinematics(machine.geometry, np.asarray(s.position)[cut], np.asarray(res.poses)[np.floor(row).astype(int)])
    assert fk.converged.all()
    tool = machine.platform_to_tool_poses(poses_to_transforms(fk.poses))
    return polyline_deviation(tp.positions, np.asarray(tp.axes), 0, len(tp), row, tool[:, :3, 3], tool[:, :3, 2],
                              (TimingSettings().tolerance, TimingSettings().angle_tolerance)), cut


def _speed_at_rows(timing, rows):
    s = timing.samples
    row = np.asarray(s.row)
    speed = np.linalg.norm(np.asarray(s.velocity), axis=1)
    return np.array([speed[np.nanargmin(np.abs(row - r))] for r in rows])


def test_gentle_corners_are_blended_within_the_tolerances_without_stopping(tmp_path, seed):
    """Seven 30 deg corners: each rounded, none a stop; on every cutting output sample
    the TCP stays within --tolerance of the programmed polyline and the tool axis
    within --angle-tolerance; the limits hold."""
    tp, res, timing = planned(tmp_path, seed, [30.0] * 7)
    settings = TimingSettings()
    assert (timing.blends, timing.stops) == (7, 0)
    (dev, ang), _ = _output_deviation(seed, tp, res, timing)
    assert dev.max() <= settings.tolerance and ang.max() <= settings.angle_tolerance
    assert dev.max() > 0.1 * settings.tolerance                # the corners are cut, not followed
    assert timing.max_tcp_deviation >= dev.max() * 0.9
    cruise = _speed_at_rows(timing, [39 * k + 20 for k in range(1, 7)]).min()          # mid-leg
    assert _speed_at_rows(timing, [39 * k for k in range(1, 8)]).min() > 0.3 * cruise
    v = np.diff(timing.samples.position, axis=0) * settings.rate
    assert np.all(np.abs(v) <= seed.actuators.velocity_max * (1 + 1e-3))


@pytest.mark.parametrize("turn", [90.0, 135.0, 180.0])
def test_with_blend_max_deg_45_sharp_corners_and_reversals_are_stops(tmp_path, seed, turn):
    """--blend-max-deg 45: at 90 and 135 deg turns and at a reversal the cut stops at the
    corner row, where the programmed path is followed exactly."""
    tp, res, timing = planned(tmp_path, seed, [turn, turn], TimingSettings(blend_max_deg=45.0))
    assert (timing.blends, timing.stops) == (0, 2)
    np.testing.assert_allclose(_speed_at_rows(timing, [39, 78]), 0.0, atol=1e-9)
    (dev, ang), _ = _output_deviation(seed, tp, res, timing)
    assert dev.max() <= TimingSettings().tolerance and ang.max() <= TimingSettings().angle_tolerance


@pytest.mark.parametrize("turn", [60.0, 90.0, 135.0, 180.0])
def test_sharp_corners_are_blended_within_the_tolerances_and_reversals_stop(tmp_path, seed, turn):
    """By default the 60, 90 and 135 deg corners are rounded without stopping, every
    cutting output sample within both tolerances and every limit held; a reversal stops,
    on the programmed path."""
    settings = TimingSettings()
    tp, res, timing = planned(tmp_path, seed, [turn, turn])
    reversal = turn == 180.0
    assert (timing.blends, timing.stops) == ((0, 2) if reversal else (2, 0))
    speed = _speed_at_rows(timing, [39, 78])
    if reversal:
        np.testing.assert_allclose(speed, 0.0, atol=1e-9)
    else:
        assert speed.min() > 0.0
    (dev, ang), _ = _output_deviation(seed, tp, res, timing)
    assert dev.max() <= settings.tolerance and ang.max() <= settings.angle_tolerance
    assert (dev.max() > 0.1 * settings.tolerance) != reversal      # the corner is cut, not followed
    s = timing.samples
    v = np.diff(s.position, axis=0) * settings.rate
    assert np.all(np.abs(v) <= seed.actuators.velocity_max * (1 + 1e-3))


@pytest.fixture
def blind_checks(monkeypatch):
    """The spline's check points report no deviation, so that only the timed output
    samples are measured (on a cut where the check points miss a straying window)."""
    from pmcam.timing import cutting
    measure = cutting._Cut.measure

    def blind(self, *args):
        s_chk, interval, tcp, devs = measure(self, *args)
        return s_chk, interval, tcp, np.zeros_like(devs)
    monkeypatch.setattr(cutting._Cut, "measure", blind)
    return monkeypatch


def test_a_blend_whose_timed_samples_stray_is_halved_and_timed_again(tmp_path, seed, blind_checks):
    """Three 45 deg corners with the first windows kept whole: their timed samples leave
    the polyline by 0.00107 near the third corner (the interval ending at row 119), beyond the
    tolerance. With no round to halve them the cut is refused there; with them, every
    output sample ends within the tolerance, the corners still blended."""
    from pmcam.errors import RefusedError
    from pmcam.timing import cutting
    blind_checks.setattr(cutting, "SAMPLE_ROUNDS", 0)
    with pytest.raises(RefusedError, match=r"^near row 119 the timed path leaves the programmed one by 0\.00107, "
                                           r"the tool axis by .* even after halving its blends 0 times$"):
        planned(tmp_path, seed, [45.0] * 3)
    blind_checks.setattr(cutting, "SAMPLE_ROUNDS", 3)
    tp, res, timing = planned(tmp_path, seed, [45.0] * 3)
    (dev, ang), _ = _output_deviation(seed, tp, res, timing)
    assert (timing.blends, timing.stops) == (3, 0)
    assert dev.max() <= TimingSettings().tolerance and ang.max() <= TimingSettings().angle_tolerance
    assert timing.max_tcp_deviation == pytest.approx(dev.max(), rel=1e-9)


def test_blends_walked_in_chunks_are_the_blends_walked_whole(tmp_path, seed):
    """Corner rows, blend windows and every output sample are the same with every array
    on disk and walked seven rows at a time."""
    from pmcam.files import arrays as store
    whole = planned(tmp_path, seed, [30.0, 180.0, 30.0])[2]
    with store.limits(memory_rows=0, chunk_rows=7):
        chunked = planned(tmp_path, seed, [30.0, 180.0, 30.0])[2]
    assert (whole.blends, whole.stops) == (chunked.blends, chunked.stops) == (2, 1)
    for name in ("t", "position", "velocity", "acceleration", "row"):
        np.testing.assert_array_equal(np.asarray(getattr(chunked.samples, name)), np.asarray(getattr(whole.samples, name)))
    assert (chunked.max_tcp_deviation, chunked.max_axis_deviation) == (whole.max_tcp_deviation, whole.max_axis_deviation)
