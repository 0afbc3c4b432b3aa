"""pmcam convert: the poses as read, in pmcam's CSV form in the program's own unit, with each
row's source line; converting that CSV gives the same file."""

import io

import numpy as np
import pytest
from click.testing import CliRunner

from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath
from pmcam.toolpath.gcode import detect_dialect
from pmcam_cli.main import cli

from conftest import SAMPLES

PROGRAMS = ["rapids_5axis_fanuc.nc", "rapids_5axis_sinumerik.mpf", "rapids_5axis_heidenhain.h", "rapids_5axis.apt",
            "pocket_3axis.nc", "helix_5axis.csv", "circle_6axis.csv"]


@pytest.mark.parametrize("name", PROGRAMS)
def test_convert_writes_the_poses_read_and_converting_its_csv_gives_it_back(tmp_path, name):
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    run = CliRunner().invoke(cli, ["convert", str(SAMPLES / name), "-o", str(first)])
    assert run.exit_code == 0, run.output
    again = CliRunner().invoke(cli, ["convert", str(first), "-o", str(second)])
    assert again.exit_code == 0, again.output
    assert first.read_bytes() == second.read_bytes()
    seed = load_machine("seed")
    program, written = read_toolpath(SAMPLES / name, seed), read_toolpath(first, seed)
    np.testing.assert_array_equal(written.positions, program.positions)
    np.testing.assert_allclose(written.tool_axes(), program.tool_axes(), rtol=0, atol=1e-15)   # (renormalised)
    np.testing.assert_array_equal(written.lines, program.lines)          # each row's source line
    np.testing.assert_array_equal(written.rapid, program.rapid)


def test_convert_writes_the_programs_own_unit(tmp_path):
    program = tmp_path / "inch.nc"
    program.write_text("G20 G90\nG0 X0 Y0 Z1\nG1 X0.5 Y0.25 F10\n")
    run = CliRunner().invoke(cli, ["convert", str(program), "-o", str(tmp_path / "p.csv"), "-m", "seed-dm"])
    assert run.exit_code == 0 and "read as iso, in in" in run.output, run.output
    assert (tmp_path / "p.csv").read_text().splitlines()[1:] == [
        "0.0,0.0,1.0,0.0,0.0,1.0,,rapid,2", "0.5,0.25,1.0,0.0,0.0,1.0,10.0,cut,3"]


def test_a_bad_line_column_is_refused_with_its_place(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("x,y,z,i,j,k,line\n0,0,1,0,0,1,7\n0,0,1,0,0,1,seven\n")
    run = CliRunner().invoke(cli, ["check", str(path)])
    assert run.exit_code == 2
    assert f"{path}:3:13: line must be a line number (1, 2, ...), got 'seven'" in run.output


@pytest.mark.parametrize("text, dialect", [
    ("%\nO1000\nG90 G54\n", "fanuc"), ("G43.4 H1\nG1 X0 A0 C0\n", "fanuc"),
    ("0 BEGIN PGM P MM\n", "heidenhain"), ("; NX\nN10 TRAORI\n", "sinumerik"), ("N10 DEF REAL _A\n", "sinumerik"),
    ("N10 MCALL CYCLE81(10,0,2,-5)\n", "sinumerik"), ("o100 sub\n", "linuxcnc"), ("M428 ;TCP\n", "linuxcnc"),
    ("#<_depth> = 2\n", "linuxcnc"), ("G21 G90\nG0 X0 Y0\n(a comment = with an equals sign)\n", "iso"),
    ("(roughing out in soft material)\nG0 X0 Y0\n", "iso"), ("G90\n#1=5\n", "fanuc"),
    ("N10 G64 ;continuous path\n", "sinumerik")],
    ids=["fanuc-o", "fanuc-tcp", "heidenhain", "sinumerik-traori", "sinumerik-def", "sinumerik-mcall",
         "linuxcnc-sub", "linuxcnc-m428", "linuxcnc-named", "iso", "a-comments-words", "fanuc-parameter",
         "sinumerik-g64-comment"])
def test_the_dialect_comes_from_the_content(text, dialect):
    assert detect_dialect(io.StringIO(text)) == dialect
