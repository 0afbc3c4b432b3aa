"""Five-axis programs as their controls read them: rotary angles under TCP control turned into
tool axes by the kinematics of the machine they were posted for, and tilted working planes."""

import math

import numpy as np
import pytest

from pmcam.errors import InputError, ToolpathError
from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath
from pmcam.toolpath.gcode import GcodeOptions, load_source_kinematics

RNG = np.random.default_rng(7)


def xyzac_inverse(p, a_deg, c_deg, k, r=(10.0, -5.0, 3.0), dy=20.0, dz=-15.0):
    """LinuxCNC's xyzacKinematicsInverse (trtfuncs.c) transcribed term by term: joint X Y Z of
    the commanded point P, with rotation point r, y-offset dy and z-offset dz; k = +1 with
    conventional-directions, -1 by default."""
    a, c = math.radians(a_deg), math.radians(c_deg)
    px, py, pz = p[0] - r[0], p[1] - r[1], p[2] - r[2]
    jx = math.cos(c) * px + k * math.sin(c) * py + r[0]
    jy = (-k * math.sin(c) * math.cos(a) * px + math.cos(c) * math.cos(a) * py + k * math.sin(a) * pz
          - math.cos(a) * dy - k * math.sin(a) * dz + dy + r[1])
    jz = (math.sin(c) * math.sin(a) * px - k * math.cos(c) * math.sin(a) * py + math.cos(a) * pz
          + k * math.sin(a) * dy - math.cos(a) * dz + dz + r[2])
    return np.array([jx, jy, jz])


def tool_axis_of_trt(a_deg, c_deg, k) -> np.ndarray:
    """The tool axis in the work frame: the spindle is machine +z, and the joint position is
    R P + d, so the axis is R^T z, R measured from the transcribed inverse (affine in P)."""
    base = xyzac_inverse((0.0, 0.0, 0.0), a_deg, c_deg, k)
    rotation = np.column_stack([xyzac_inverse(e, a_deg, c_deg, k) - base for e in np.eye(3)])
    return rotation.T @ np.array([0.0, 0.0, 1.0])


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def read(path, kinematics=None, **kw):
    options = GcodeOptions(kinematics=load_source_kinematics(kinematics) if kinematics else None, **kw)
    return read_toolpath(path, load_machine("seed"), units="mm", gcode=options)


@pytest.mark.parametrize("preset, k", [("linuxcnc-xyzac-trt", -1), ("linuxcnc-xyzac-trt-conventional", 1)],
                         ids=["default", "conventional"])
def test_angles_under_m428_give_linuxcncs_tool_axes(tmp_path, preset, k):
    angles = np.c_[RNG.uniform(-90, 0, 40), RNG.uniform(-400, 400, 40)]
    points = RNG.uniform(-20, 20, (40, 3))
    lines = ["M428", "G21 G90 G94"] + [f"G1 X{x:.4f} Y{y:.4f} Z{z:.4f} A{a:.4f} C{c:.4f} F500"
                                       for (x, y, z), (a, c) in zip(points, angles)] + ["M429", "M30"]
    tp = read(write(tmp_path, "trt.ngc", "\n".join(lines) + "\n"), preset, angle_step_deg=1e6)
    expected = np.array([tool_axis_of_trt(a, c, k) for a, c in np.round(angles, 4)])
    np.testing.assert_allclose(tp.positions, np.round(points, 4), atol=1e-12)      # X Y Z are the tip
    np.testing.assert_allclose(tp.axes, expected, atol=1e-12)


def test_a_long_rotary_move_is_written_as_rows_along_the_angles(tmp_path):
    """Linear in the angles, as the control interpolates them: C turning 90 deg at A -60 sweeps a
    cone, which the great circle between its ends would cut through."""
    text = "M428\nG21 G90\nG0 X0 Y0 Z10 A-60 C0\nG1 X0 Y0 Z10 C90 F100\nM30\n"
    tp = read(write(tmp_path, "cone.ngc", text), "linuxcnc-xyzac-trt", angle_step_deg=0.05)
    tilts = np.degrees(np.arccos(tp.axes[:, 2]))
    assert len(tp) > 10
    np.testing.assert_allclose(tilts, 60.0, atol=1e-9)                 # every row on the cone
    sag = np.degrees(np.arccos(np.clip((tp.axes[1:] + tp.axes[:-1])[:, 2] / np.linalg.norm(tp.axes[1:] + tp.axes[:-1],
                                                                                          axis=1), -1, 1)))
    assert np.all(60.0 - sag <= 0.05 + 1e-9)              # the great circles stray at most 0.05 deg


@pytest.mark.parametrize("on, off", [("TRAORI", "TRAFOOF"), ("G43.4 H1", "G49"), ("M128", "M129")],
                         ids=["sinumerik", "fanuc", "heidenhain-m"])
def test_rotary_words_need_tcp_control_where_x_y_z_move(tmp_path, on, off):
    body = "G21 G90\nG0 B0 C0\nG0 X0 Y0 Z5\n{}\nG1 X1 Y0 Z5 B30 C90 F100\n{}\nG1 X2 B0 C0\nM30\n"
    tp = read(write(tmp_path, "p.nc", body.format(on, off).replace("\nG1 X2 B0 C0", "")), "head-table-bc")
    np.testing.assert_allclose(tp.axes[-1], [0.0, 0.5, math.sqrt(3) / 2], atol=1e-12)   # B30 C90, ISO
    with pytest.raises(ToolpathError, match=r"p2.nc:7:1: a move of X Y Z with rotary axes outside TCP control"):
        read(write(tmp_path, "p2.nc", body.format(on, off)), "head-table-bc")


def test_a_rotary_positioning_at_rest_sets_the_axis_and_then_x_y_z_need_a_plane_or_tcp(tmp_path):
    text = "G21 G90\nG0 B0 C0\nG0 X0 Y0 Z5\nG0 B45 C0\nG1 X1 F100\n"
    with pytest.raises(ToolpathError, match=r":5:1: X Y Z after a rotary positioning outside TCP control"):
        read(write(tmp_path, "rest.nc", text), "table-table-bc")


def test_rotary_words_without_source_kinematics_and_unknown_axes_are_refused(tmp_path):
    with pytest.raises(ToolpathError, match=r":2:13: A-30 is a rotary-axis angle: give --source-kinematics"):
        read(write(tmp_path, "a.ngc", "G43.4 H1\nG0 X0 Y0 Z0 A-30 C0\n"))
    with pytest.raises(ToolpathError, match=r"a.ngc:1:1: M428 is not understood by pmcam \(LinuxCNC's TCP switch, a "
                                            r"site's remap: give --source-kinematics, e.g. linuxcnc-xyzac-trt\)"):
        read(write(tmp_path, "a.ngc", "M428\nG0 X0 Y0 Z0 A-30 C0\n"))       # a site's remap: the kinematics names it
    with pytest.raises(ToolpathError, match=r":2:13: B30: the source kinematics linuxcnc-xyzac-trt has no B axis"):
        read(write(tmp_path, "b.ngc", "M428\nG0 X0 Y0 Z0 B30\n"), "linuxcnc-xyzac-trt")
    with pytest.raises(ToolpathError, match=r":2:13: C unknown: the program turns A before it sets C"):
        read(write(tmp_path, "c.ngc", "M428\nG0 X0 Y0 Z0 A-30\n"), "linuxcnc-xyzac-trt")


def test_a_source_kinematics_file_of_ones_own(tmp_path):
    (tmp_path / "mine.toml").write_text('name = "mine"\ntcp_on = ["M800"]\ntcp_off = ["M801"]\n'
                                        '[[axes]]\nletter = "C"\nsign = -1\n[[axes]]\nletter = "B"\n'
                                        'direction = [0.0, 1.0, 0.0]\nsign = 1\n')
    k = load_source_kinematics(str(tmp_path / "mine.toml"))
    np.testing.assert_allclose(k.tool_axes([[90.0, 30.0]])[0], [0.0, -0.5, math.sqrt(3) / 2], atol=1e-12)
    tp = read_toolpath(write(tmp_path, "m.nc", "M800\nG0 X0 Y0 Z1 C90 B30\n"), load_machine("seed"),
                       gcode=GcodeOptions(kinematics=k))
    np.testing.assert_allclose(tp.axes[0], [0.0, -0.5, math.sqrt(3) / 2], atol=1e-12)
    (tmp_path / "bad.toml").write_text('[[axes]]\nletter = "D"\n')
    with pytest.raises(InputError, match=r"bad.toml: axes\[1\].letter: expected A, B or C, once each, got 'D'"):
        load_source_kinematics(str(tmp_path / "bad.toml"))


def test_inverse_time_feeds_are_the_tip_paths_length_times_f(tmp_path):
    text = "M428\nG21 G90\nG0 X0 Y0 Z0 A0 C0\nG93 G1 X3 Y4 A-10 C5 F20\nG1 A-20 F30\nG94 G1 X0 F200\n"
    tp = read(write(tmp_path, "g93.ngc", text), "linuxcnc-xyzac-trt")
    assert tp.feed[tp.lines == 4].tolist() == [100.0] * int(np.sum(tp.lines == 4))      # 5 mm in 1/20 min
    assert np.all(tp.feed[tp.lines == 5] == 100.0)            # the rotary axes alone: the feed before
    assert tp.feed[-1] == 200.0
    assert any("1 G93 move(s) of the rotary axes alone keep the feed" in w for w in tp.warnings)


def test_g68_2_tilts_the_plane_and_the_tool(tmp_path):
    """Fanuc G68.2 X Y Z I J K (ZXZ Euler angles): J45 tilts the plane about X by 45 deg."""
    text = "G21 G90\nG0 X0 Y0 Z50\nG68.2 X10 Y0 Z0 I0 J45 K0\nG53.1\nG0 X0 Y0 Z10\nG1 X5 F100\nG69\nG0 Z50\n"
    tp = read(write(tmp_path, "g68.nc", text))
    s = math.sqrt(0.5)
    np.testing.assert_allclose(tp.positions[1:3], [[10.0, -10 * s, 10 * s], [15.0, -10 * s, 10 * s]], atol=1e-12)
    np.testing.assert_allclose(tp.axes[1], [0.0, -s, s], atol=1e-12)


@pytest.mark.parametrize("plane", ["PLANE SPATIAL SPA+45 SPB+0 SPC+0 TURN FMAX", "CYCL DEF 19.0 WORKING PLANE\n"
                                   "4 CYCL DEF 19.1 A+45 B+0 C+0"], ids=["plane-spatial", "cycl-def-19"])
def test_heidenhain_planes_and_datum_shifts(tmp_path, plane):
    text = ("0 BEGIN PGM T MM\n1 CYCL DEF 7.0 DATUM SHIFT\n2 CYCL DEF 7.1 X+10\n3 " + plane +
            "\n5 L X+0 Y+0 Z+10 FMAX\n6 L X+5 F100\n7 PLANE RESET STAY\n8 L Z+50 FMAX\n9 END PGM T MM\n")
    tp = read(write(tmp_path, "p.h", text))
    s = math.sqrt(0.5)
    np.testing.assert_allclose(tp.positions[:2], [[10.0, -10 * s, 10 * s], [15.0, -10 * s, 10 * s]], atol=1e-12)
    np.testing.assert_allclose(tp.axes[0], [0.0, -s, s], atol=1e-12)


@pytest.mark.parametrize("frame", ["CYCLE800(1,\"TABLE\",200000,57,10,0,0,45,0,0,0,0,0,-1,100,1)",
                                   "TRANS X10\nAROT X45", "TRANS X=10\nAROT X=45"],
                         ids=["cycle800", "trans-arot", "trans-arot-assign"])
def test_sinumerik_frames(tmp_path, frame):
    text = "G71 G90\nG0 X0 Y0 Z50\n" + frame + "\nG0 X0 Y0 Z10\nG1 X5 F100\nCYCLE800()\nM30\n"
    tp = read(write(tmp_path, "f.mpf", text.replace("CYCLE800()", "TRANS" if "TRANS" in frame else "CYCLE800()")))
    s = math.sqrt(0.5)
    np.testing.assert_allclose(tp.positions[1:3], [[10.0, -10 * s, 10 * s], [15.0, -10 * s, 10 * s]], atol=1e-12)
    np.testing.assert_allclose(tp.axes[1], [0.0, -s, s], atol=1e-12)


def test_absolute_arc_centres_by_g90_1_or_the_option_and_a_refusal_naming_it(tmp_path):
    text = "G21 G90\nG0 X10 Y0 Z0\nG3 X0 Y10 I0 J0 F100\n"
    with pytest.raises(ToolpathError, match=r":3:1: the arc's end is not on its circle with I, J, K as offsets from "
                                            r"its start, and it is with I, J, K as the centre's coordinates: give "
                                            r"--arc-centres absolute \(or G90.1 in the file\)"):
        read(write(tmp_path, "abs.nc", text))
    for tp in (read(write(tmp_path, "abs.nc", text), arc_centres="absolute"),
               read(write(tmp_path, "abs901.nc", "G90.1\n" + text))):
        np.testing.assert_allclose(np.hypot(tp.positions[1:, 0], tp.positions[1:, 1]), 10.0, atol=1e-12)
        np.testing.assert_allclose(tp.positions[-1], [0.0, 10.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("preset", ["linuxcnc-xyzac-trt", "linuxcnc-xyzbc-trt", "linuxcnc-5axiskins", "head-head-ba"])
def test_one_states_axis_is_the_batchs(preset):
    k = load_source_kinematics(preset)
    angles = RNG.uniform(-360, 360, (200, 2))
    np.testing.assert_allclose([k.tool_axis(a) for a in angles], k.tool_axes(angles), rtol=0, atol=1e-15)


def test_a_rotary_word_alone_on_its_line_is_no_heidenhain_circle(tmp_path):
    """LinuxCNC's boat turns C on a line of its own (C-6.898): a rotation on the spot under TCP
    control, not Heidenhain's circle block C X.. DR.. (which reading it as stopped the boat)."""
    text = "M428\nG21 G90\nG0 X0 Y0 Z5 A-30 C0\nC-6.898\nC 90\nM429\nM30\n"
    tp = read(write(tmp_path, "c.ngc", text), "linuxcnc-xyzac-trt")
    a, c = math.radians(-30), math.radians(90)
    np.testing.assert_allclose(tp.positions, [[0, 0, 5]] * len(tp))
    np.testing.assert_allclose(tp.axes[-1], [math.sin(a) * math.sin(c), math.sin(a) * math.cos(c), math.cos(a)],
                               atol=1e-12)
    assert tp.lines[-1] == 5
