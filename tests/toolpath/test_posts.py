"""Programs in the style of real CAM posts read completely, as their controls would run them
(tests/toolpath/posts/README.md)."""

import math
from pathlib import Path

import numpy as np
import pytest

from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath
from pmcam.toolpath.gcode import GcodeOptions, load_source_kinematics

POSTS = Path(__file__).parent / "posts"
S30, C30 = 0.5, math.sqrt(3) / 2


def read(path, kinematics):
    return read_toolpath(path, load_machine("seed"), units="mm",
                         gcode=GcodeOptions(kinematics=load_source_kinematics(kinematics)))


def rows_of(tp, line):
    return np.flatnonzero(tp.lines == line)


def test_an_nx_sinumerik_program():
    tp = read(POSTS / "nx_sinumerik_840d.mpf", "head-table-ac")
    assert tp.format == "sinumerik"
    tilted = rows_of(tp, 20)                                     # after CYCLE800(..57..,0,20,0..)
    np.testing.assert_allclose(tp.axes[tilted], [[math.sin(math.radians(20)), 0, math.cos(math.radians(20))]],
                               atol=1e-12)
    np.testing.assert_allclose(tp.positions[rows_of(tp, 28)[-1]], [10, 0, 5], atol=1e-12)   # TRAORI: the tip
    a, c = math.radians(12.5), math.radians(20)
    np.testing.assert_allclose(tp.axes[rows_of(tp, 30)[-1]], [math.sin(a) * math.sin(c), -math.sin(a) * math.cos(c),
                                                              math.cos(a)], atol=1e-12)
    holes = tp.positions[np.isin(tp.lines, [36, 37]) & (tp.positions[:, 2] < -4.99)]
    np.testing.assert_allclose(holes, [[20, 20, -5], [30, 20, -5]], atol=1e-12)    # MCALL CYCLE81 at each position
    assert "CYCLE832" in tp.warnings[0] and "MSG" in tp.warnings[0]


def test_a_fusion_fanuc_program_and_the_same_without_spaces_and_in_inches(tmp_path):
    tp = read(POSTS / "fusion_fanuc.nc", "table-table-ac")
    assert tp.format == "fanuc"
    plane = rows_of(tp, 16)                                      # G68.2 I90 J30 K-90: a 30 deg plane
    np.testing.assert_allclose(tp.axes[plane], [[S30, 0.0, C30]], atol=1e-12)
    feed = tp.feed[rows_of(tp, 27)[-1]]
    assert feed == pytest.approx(math.sqrt(1 + 0.25 + 0.01) * 400, rel=1e-12)    # G93: length x F
    bottoms = tp.positions[np.isin(tp.lines, [37, 38]) & (tp.positions[:, 2] < -7.99)]
    np.testing.assert_allclose(bottoms, [[20, 20, -8], [30, 20, -8]], atol=1e-12)
    packed = tmp_path / "packed.nc"
    packed.write_text("".join(line if line.startswith("(") else line.replace(" ", "") + "\n"
                              for line in (POSTS / "fusion_fanuc.nc").read_text().splitlines(keepends=False)))
    np.testing.assert_array_equal(read(packed, "table-table-ac").positions, tp.positions)
    inch = tmp_path / "inch.nc"
    inch.write_text((POSTS / "fusion_fanuc.nc").read_text().replace("N15 G21", "N15 G20"))
    big = read_toolpath(inch, load_machine("seed"), gcode=GcodeOptions(kinematics=load_source_kinematics("table-table-ac")))
    ends = lambda path: path.positions[np.r_[np.flatnonzero(np.diff(path.lines)), len(path) - 1]]  # noqa: E731
    np.testing.assert_allclose(ends(big), ends(tp) * 25.4, rtol=1e-12, atol=1e-9)    # (its arc in more chords)


def test_an_nx_heidenhain_program():
    tp = read(POSTS / "nx_heidenhain.h", "head-table-bc")
    assert tp.format == "heidenhain"
    np.testing.assert_allclose(tp.axes[rows_of(tp, 13)], [[S30, 0.0, C30]], atol=1e-12)   # PLANE SPATIAL SPB+30
    b, c = math.radians(10), math.radians(20)
    np.testing.assert_allclose(tp.axes[rows_of(tp, 23)[-1]], [math.sin(b) * math.cos(c), math.sin(b) * math.sin(c),
                                                              math.cos(b)], atol=1e-12)      # M128, B/C
    np.testing.assert_allclose(tp.positions[rows_of(tp, 26)], [[20, 20, 10]])                 # X+Q1
    depths = tp.positions[np.isin(tp.lines, [36, 37]) & ~tp.rapid, 2]
    np.testing.assert_allclose(depths, [-4, -8, -4, -8])         # CYCL DEF 200: pecks of 4 to -8, at two holes
    np.testing.assert_allclose(tp.positions[rows_of(tp, 39)], [[30, 20, 50]])                 # CALL LBL 1


@pytest.mark.parametrize("name, text, kinematics, axis", [
    ("traori.mpf", "N10 TRAORI(1)\nN20 G0 X0 Y0 Z5 A3=0 B3=0 C3=1\nN30 G1 X1 A3=1 B3=0 C3=1 F100\nN40 TRAFOOF\nM30\n",
     "head-table-ac", [math.sqrt(0.5), 0, math.sqrt(0.5)]),
    ("haas.nc", "%\nO1\nG5.1 Q1\nG05 P10000\nG187 P2 E0.01\nG103 P1\nG0 A0 C0\nG0 X0 Y0 Z5\nG234 H1\n"
     "G1 X1 A30 C90 F100\nG49\nM30\n",
     "table-table-ac", [0.5, 0, C30]),
    ("tcpm.h", "0 BEGIN PGM X MM\n1 L B+0 C+0 FMAX\n2 L X+0 Y+0 Z+5 FMAX\n3 FUNCTION TCPM F TCP AXIS POS PATHCTRL AXIS "
     "REFPNT TIP-TIP\n4 L X+1 B+30 C+0 F100 M120 LA5\n5 FUNCTION TCPM RESET\n6 END PGM X MM\n", "head-table-bc",
     [S30, 0, C30])], ids=["traori-1", "haas-g234-g5.1", "tcpm-refpnt-m120"])
def test_what_posts_write_around_tcp_control(tmp_path, name, text, kinematics, axis):
    """TRAORI(1); Fanuc's G5.1 Q1 and G05 P10000 (path-following modes), Haas's G187 P2 E0.01 and
    G103 P1 (smoothing, look-ahead) and G234 (its G43.4); FUNCTION TCPM .. REFPNT TIP-TIP, M120
    LA5 (look-ahead) and FUNCTION TCPM RESET."""
    path = tmp_path / name
    path.write_text(text)
    tp = read(path, kinematics)
    np.testing.assert_allclose(tp.axes[-1], axis, atol=1e-12)
    np.testing.assert_allclose(tp.positions[-1], [1, 0, 5], atol=1e-12)


def test_heidenhain_circles_are_the_iso_arcs(tmp_path):
    """CC with C .. DR+, CR .. R+ DR-, and CC alone (the position as centre): the same chords
    as G3 and G2 with the same centres."""
    heidenhain = tmp_path / "c.h"
    heidenhain.write_text("0 BEGIN PGM C MM\n1 L X+10 Y+0 Z+0 FMAX\n2 CC X+0 Y+0\n3 C X+0 Y+10 DR+ F100\n"
                          "4 CR X+10 Y+20 R+10 DR- F100\n5 CC\n6 L X+5 Y+20 F100\n7 C IX+10 DR+\n8 END PGM C MM\n")
    iso = tmp_path / "c.nc"
    iso.write_text("G21 G90\nG0 X10 Y0 Z0\nG3 X0 Y10 I-10 J0 F100\nG2 X10 Y20 R10\nG1 X5 Y20\nG3 X15 Y20 I5 J0\n")
    h, g = read(heidenhain, "head-table-bc"), read(iso, "head-table-bc")
    np.testing.assert_allclose(h.positions, g.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*h.positions[h.lines == 4][:, :2].T), 10.0, atol=1e-12)
