"""The G-code reader: the same part in every dialect gives the poses of its CSV; arcs
within the tolerance; modal words, units and increments; refusals that name the word."""

import math

import numpy as np
import pytest

from pmcam.errors import ToolpathError
from pmcam.toolpath import detect_format, read_toolpath
from pmcam.toolpath.gcode.arcs import arc_points

from conftest import SAMPLES, write_file

DIALECT_SAMPLES = ["rapids_5axis.apt", "rapids_5axis_sinumerik.mpf", "rapids_5axis_heidenhain.h",
                   "rapids_5axis_fanuc.nc"]


@pytest.mark.parametrize("name", DIALECT_SAMPLES)
def test_the_same_part_in_every_format_gives_the_poses_of_its_csv(seed, name):
    ref = read_toolpath(SAMPLES / "rapids_5axis.csv", seed)
    tp = read_toolpath(SAMPLES / name, seed)
    assert len(tp) == len(ref) == 123 and tp.five_axis
    np.testing.assert_allclose(tp.positions, ref.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tp.axes, ref.axes, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(tp.rapid, ref.rapid)
    cut = ~np.asarray(ref.rapid)                  # (a rapid row has no feed of its own)
    np.testing.assert_allclose(np.asarray(tp.feed)[cut], np.asarray(ref.feed)[cut], rtol=0, atol=1e-9)


@pytest.mark.parametrize("name, fmt", [("rapids_5axis_sinumerik.mpf", "sinumerik"),
                                       ("rapids_5axis_heidenhain.h", "heidenhain"),
                                       ("rapids_5axis_fanuc.nc", "fanuc"), ("pocket_3axis.nc", "iso")])
def test_each_dialect_is_read_as_gcode_by_content_and_by_its_format(seed, name, fmt):
    with open(SAMPLES / name) as f:
        assert detect_format(next(line for line in f if line.strip())) == "gcode"
    auto, named = read_toolpath(SAMPLES / name, seed), read_toolpath(SAMPLES / name, seed, fmt=fmt)
    np.testing.assert_array_equal(auto.positions, named.positions)
    np.testing.assert_array_equal(auto.axes, named.axes)


def test_a_tool_vector_of_another_dialect_is_refused_under_a_named_format(seed):
    with pytest.raises(ToolpathError) as e:
        read_toolpath(SAMPLES / "rapids_5axis_sinumerik.mpf", seed, fmt="fanuc")
    assert str(e.value) == (f"{SAMPLES / 'rapids_5axis_sinumerik.mpf'}:5:5: TRAORI is a Sinumerik word; "
                            "the file is read as --format fanuc")


def test_skipped_words_are_counted_in_one_warning(seed):
    tp = read_toolpath(SAMPLES / "rapids_5axis_heidenhain.h", seed)
    assert tp.warnings == (f"{SAMPLES / 'rapids_5axis_heidenhain.h'}: skipped 4 word(s) that are no moves along "
                           "the toolpath (BLK FORM x2, M5, TOOL CALL)",)


def _on_circle(points, centre, radius):
    return np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1]) - radius


def test_the_pocket_arcs_lie_on_their_circles_with_chords_within_the_tolerance(seed):
    """pocket_3axis.nc: a helical ramp (one turn, z 2.02 to 2), the full circle, two
    quarters by R, a quarter by I J and three quarters clockwise by R < 0; every chord's
    sagitta within the tolerance, every point on its circle."""
    tol = 1e-4
    tp = read_toolpath(SAMPLES / "pocket_3axis.nc", seed, tolerance=tol)
    p, lines = np.asarray(tp.positions), np.asarray(tp.lines)
    np.testing.assert_allclose(tp.axes, np.tile([0.0, 0.0, 1.0], (len(tp), 1)))
    ramp, full = p[lines == 7], p[lines == 8]
    np.testing.assert_allclose(_on_circle(np.vstack([ramp, full]), (0.0, 0.0), 0.06), 0.0, atol=1e-12)
    angle = np.unwrap(np.arctan2(ramp[:, 1], ramp[:, 0]))
    assert angle[-1] == pytest.approx(2 * math.pi) and np.all(np.diff(angle) > 0)          # G3: counter-clockwise
    np.testing.assert_allclose(ramp[:, 2], 2.02 - 0.02 * angle / (2 * math.pi), atol=1e-12)   # z linear in the angle
    np.testing.assert_allclose(full[:, 2], 2.0)
    long_way = p[lines == 13]
    turned = np.unwrap(np.arctan2(long_way[:, 1], long_way[:, 0]))
    assert turned[-1] - (-math.pi / 2) == pytest.approx(-1.5 * math.pi)                   # G2: 270 deg clockwise
    np.testing.assert_allclose(_on_circle(p[(lines >= 10) & (lines <= 13)], (0.0, 0.0), 0.1), 0.0, atol=1e-12)
    for arc in (ramp, full, long_way):
        chord = np.linalg.norm(np.diff(arc[:, :2], axis=0), axis=1)
        radius = np.hypot(arc[0, 0], arc[0, 1])
        assert np.all(radius - np.sqrt(radius ** 2 - chord ** 2 / 4) <= tol)
    np.testing.assert_allclose(p[lines == 14], [[0.12, 0.0, 2.0]], atol=1e-12)               # G91 G1 X0.02
    assert np.asarray(tp.rapid)[[0, -1]].all() and not np.asarray(tp.rapid)[1:-1].any()


@pytest.mark.parametrize("plane, start, end, centre, clockwise, mid", [
    ("17", (1, 0, 0), (0, 1, 0), (0, 0, 0), False, (0.7071068, 0.7071068, 0)),
    ("17", (1, 0, 0), (0, 1, 0), (0, 0, 0), True, (-0.7071068, -0.7071068, 0)),
    ("18", (0, 0, 1), (1, 0, 0), (0, 0, 0), False, (0.7071068, 0, 0.7071068)),     # G18: Z then X
    ("19", (0, 1, 0), (0, 0, 1), (0, 0, 0), False, (0, 0.7071068, 0.7071068)),     # G19: Y then Z
])
def test_arcs_turn_the_way_their_plane_and_direction_say(plane, start, end, centre, clockwise, mid):
    pts = arc_points(np.array(start, float), np.array(end, float), np.array(centre, float), plane, clockwise,
                     1e-6, False)
    np.testing.assert_allclose(pts[-1], end, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 1.0, atol=1e-12)
    half = pts[np.argmin(np.linalg.norm(pts - np.array(mid), axis=1))]
    np.testing.assert_allclose(half, mid, atol=2e-3)


def test_modal_words_units_comments_and_a_rapid_before_the_position_is_known(tmp_path, seed):
    path = write_file(tmp_path, "%\nO0100 (a program)\nN5 G20 G90 ; inch\nG0 X1 Y2\nG0 Z3 (now known)\n"
                                "N10 G1 X1.5 F10\nY2.5\nG91 X-0.5 Z-1\nM30\nG1 X99\n", "part.nc")
    tp = read_toolpath(path, seed)
    np.testing.assert_allclose(tp.positions, 25.4 * np.array([[1, 2, 3], [1.5, 2, 3], [1.5, 2.5, 3], [1, 2.5, 2]]))
    np.testing.assert_array_equal(tp.rapid, [True, False, False, False])
    np.testing.assert_allclose(np.asarray(tp.feed)[1:], 254.0)                  # F10 inch per minute
    np.testing.assert_array_equal(tp.lines, [5, 6, 7, 8])
    assert tp.warnings == (f"{path}:4: 1 rapid move(s) before X, Y and Z were all known (lines 4..4): the plan's "
                           "positioning move replaces them",)


def test_a_return_to_reference_is_no_row_and_is_counted(tmp_path, seed):
    """G28 G91 Z0, the posts' preamble: its Z0 is no position (and G91 stays on until G90);
    the axes it sends home are unknown until the program sets them again."""
    path = write_file(tmp_path, "G21 G90\nG0 X0 Y0 Z2\nG28 G91 Z0\nG90 G0 Z2\nG1 X0.1 F20\nG53 G0 Z0\n", "ref.nc")
    tp = read_toolpath(path, seed)
    np.testing.assert_allclose(tp.positions, [[0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.1, 0.0, 2.0]])
    assert list(tp.rapid) == [True, True, False]
    assert tp.warnings == (f"{path}: skipped 2 word(s) that are no moves along the toolpath (G28, G53)",)


def test_after_a_return_to_reference_a_cut_before_z_is_set_again_is_refused(tmp_path, seed):
    path = write_file(tmp_path, "G21 G90\nG0 X0 Y0 Z2\nG28 G91 Z0\nG90 G1 X0.1 F20\n", "ref.nc")
    with pytest.raises(ToolpathError, match=":4:1: a cutting move before the Z position is known"):
        read_toolpath(path, seed)


def test_three_axis_code_takes_the_given_tool_axis(tmp_path, seed):
    path = write_file(tmp_path, "G0 X0 Y0 Z2\nG1 X0.1 F20\n", "line.nc")
    tp = read_toolpath(path, seed, tool_axis=(1.0, 0.0, 1.0))
    np.testing.assert_allclose(tp.axes, np.tile([math.sqrt(0.5), 0.0, math.sqrt(0.5)], (2, 1)))


@pytest.mark.parametrize("text, where, message", [
    ("G0 X0 Y0 Z0\nG84 X1 Y1 Z-1 R1\n", ":2:1: ", "G84 (a tapping cycle) is not understood by pmcam"),
    ("G0 X0 Y0 Z0\nG1 X#<depth>\n", ":2:5: ", "the parameter #<depth> is read before it is set"),
    ("G0 X0 Y0 Z0\nM98 P1000\n", ":2:1: ", "O1000 is called but not defined in this file (a call of another file "
     "is not understood by pmcam)"),
    ("G0 X0 Y0 Z0\nL10\n", ":2:1: ", "L10 (a subprogram call) is not understood by pmcam"),
    ("G0 X0 Y0 Z0\nFOO=5\n", ":2:1: ", "FOO=5 (a variable or an address pmcam does not know) is not understood by pmcam"),
    ("G0 X0 Y0 Z0\nG1 X1 A30\n", ":2:7: ", "A30 is a rotary-axis angle: give --source-kinematics (the five-axis "
     "machine the program was posted for) to turn it into a tool axis"),
    ("G0 X0 Y0 Z0\nG41 D1 G1 X1\n", ":2:1: ", "G41 (cutter radius compensation) is not understood by pmcam"),
    ("G0 X0 Y0 Z0 (open\n", ":1:13: ", "a comment '(' is not closed on its line"),
    ("G0 X0 Y0 Z0\nG1 X1 A3=1\n", ":2:7: ", "A3= (a tool vector) needs TRAORI on"),
    ("G0 X0 Y0 Z0\nG2 X1 Y0\n", ":2:1: ", "an arc needs its centre (I, J, K) or its radius (R)"),
    ("G0 X0 Y0 Z0\nG2 X1 Y0 I0.4 J0\n", ":2:1: ",
     "the arc's end is not on its circle (radius 0.4 at the start, 0.6 at the end)"),
    ("G0 X0 Y0 Z0\nG2 X1 Y0 R0.2\n", ":2:1: ", "R0.2 is shorter than half the chord (0.5)"),
    ("G0 X0 Y0 Z0\nG1 X1 I1\n", ":2:7: ", "I, J, K outside an arc (G2/G3) and without G43.5 are not understood"),
    ("G1 X1 Y1 F10\n", ":1:1: ", "a cutting move before the Z position is known (no earlier move set it)"),
    ("G0 X0 Y0 Z0\nG1 X1 F-5\n", ":2:7: ", "the feed must be positive, got F-5"),
    ("G0 X0 Y0 Z0\nG1 X1e308\n", ":2:6: ", "E308 is not understood by pmcam"),
    ("G0 X0 Y0 Z0\nG1 X2000000000\n", ":2:4: ", "X2000000000 is too large for a toolpath (magnitude over 1e+09)"),
    ("G21\nG0 X0 Y0 Z0\nG20\n", ":3:1: ", "the unit changes from mm to in after moves: one unit per file"),
    ("G0 X0 Y0 Z0\nG93 G1 X1\n", ":2:1: ", "under G93 (inverse time) every G1, G2 and G3 move needs its F"),
    ("G0 X0 Y0 Z0\nCYCLE61(1,2)\n", ":2:1: ", "CYCLE61 (a cycle) is not understood by pmcam"),
    ("0 BEGIN PGM P MM\n1 L X+0 Y+0 Z+0 FMAX\n2 CYCL DEF 251 RECTANGULAR POCKET\n", ":3:3: ",
     "CYCL DEF 251 (a cycle pmcam does not expand) is not understood by pmcam"),
    ("0 BEGIN PGM P MM\n1 L X+0 Y+0 Z+0 RL F100\n", ":2:17: ", "RL (cutter radius compensation) is not understood by pmcam"),
    ("0 BEGIN PGM P MM\n1 L X+0 Y+0 Z+0 TX+1\n", ":2:17: ", "TX (a tool vector) goes with LN, not L"),
    ("G0 X0 Y0 Z0\nG1 X1 @\n", ":2:7: ", "the character '@' is not understood by pmcam's G-code reader"),
    ("G0 X0 Y0 Z0\nG1 X1 Y0 Z0 I0 J0 K0 G43.5\n", ":2:13: ", "zero tool vector"),
    ("%\nM30\n", ": ", "empty toolpath: no moves in the G-code"),
], ids=["cycle", "macro-variable", "subprogram-m98", "subprogram-l", "r-parameter", "rotary-axis", "cutter-comp",
        "open-comment", "a3-without-traori", "arc-without-centre", "arc-off-circle", "radius-too-small",
        "ijk-outside-arc", "unknown-start", "negative-feed", "exponent", "huge", "unit-change", "inverse-time",
        "siemens-cycle", "heidenhain-cycle", "heidenhain-rl", "tx-on-l", "odd-character", "zero-vector", "no-moves"])
def test_gcode_errors_name_file_line_column_and_the_word(tmp_path, seed, text, where, message):
    path = write_file(tmp_path, text, "bad.nc")
    with pytest.raises(ToolpathError) as e:
        read_toolpath(path, seed, fmt="gcode")
    assert str(e.value) == f"{path}{where}{message}"
