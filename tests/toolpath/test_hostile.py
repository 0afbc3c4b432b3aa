"""A corpus of hostile toolpath files, each through ``pmcam check`` (and the worst through
``plan``): the exact exit status and one line that names file, line and column. No input
gives exit 3 (an internal error)."""

import pytest
from click.testing import CliRunner

from pmcam_cli.main import cli

GOOD = "0.1,0,2.0,0.5,0,0.8\n0.11,0,2.0,0.5,0,0.8\n"

#: (id, file name, bytes, exit status, message after "FILE" in the one error line)
CORPUS = [
    ("empty", "a.csv", b"", 2, ": empty toolpath: no header row and no data"),
    ("header-only", "a.csv", b"x,y,z,i,j,k\n", 2, ":1: empty toolpath: a header but no data rows"),
    ("binary", "a.csv", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", 2,
     ":1:1: byte 0x89 is not UTF-8 text (save the file as UTF-8)"),
    ("latin-1", "a.csv", "# d\u00e9j\u00e0 vu\nx,y,z,i,j,k\n".encode("latin-1") + GOOD.encode(), 2,
     ":1:4: byte 0xe9 is not UTF-8 text (save the file as UTF-8)"),
    ("truncated-line", "a.csv", b"x,y,z,i,j,k\n0.1,0,2.0,0.5,0,0.8\n0.11,0,", 2,
     ":3:8: expected 6 fields as in the header (line 1), got 3"),
    ("nan", "a.csv", b"x,y,z,i,j,k\n0.1,NaN,2.0,0.5,0,0.8\n", 2, ":2:5: NaN is not a finite number (column y)"),
    ("inf", "a.csv", b"x,y,z,i,j,k\n0.1,0,-inf,0.5,0,0.8\n", 2, ":2:7: -inf is not a finite number (column z)"),
    ("huge", "a.csv", b"x,y,z,i,j,k\n1e308,0,2.0,0.5,0,0.8\n", 2,
     ":2:1: 1e308 is too large for a toolpath (magnitude over 1e+09) (column x)"),
    ("far-away", "a.csv", b"x,y,z,i,j,k\n0.1,0,2.0,0.5,0,0.8\n1e8,0,2.0,0.5,0,0.8\n", 1,
     ":3: 1 row(s) beyond the machine's reach, the first row 2 at (1e+08, 0, 2), more than 95 mm from the "
     "workspace origin: nothing was planned".replace("workspace", "workpiece")),
    ("semicolons", "a.csv", b"x;y;z;i;j;k\n0.1;0;2.0;0.5;0;0.8\n", 2,
     ":1:2: the header's fields are not separated by commas (the line has ';': pmcam reads comma-separated values)"),
    ("mixed-separators", "a.csv", b"x,y,z,i,j,k\n0.1,0,2.0,0.5,0,0.8\n0.1;0;2.0,0.5,0,0.8\n", 2,
     ":3:20: expected 6 fields as in the header (line 1), got 4 (the line has ';': pmcam reads comma-separated "
     "values)"),
    ("tabs", "a.csv", b"x\ty\tz\ti\tj\tk\n", 2,
     ":1:2: the header's fields are not separated by commas (the line has tabs: pmcam reads comma-separated values)"),
    ("duplicate-column", "a.csv", b"x,y,z,i,j,k,X\n", 2, ":1:13: column 'x' appears twice"),
    ("one-huge-line", "a.csv", b"x" * 2_000_000, 2,
     ":1:1: unknown column 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx'... (2000000 characters) (known: x, y, z, i, j, "
     "k, phi, theta, psi, feed, motion, torsion, line)"),
    ("nul-bytes", "a.csv", b"x,y,z,i,j,k\n0.1,0,2.0\x00,0.5,0,0.8\n", 2,
     ":2:7: '2.0\\x00' is not a number (column z)"),
    ("tiny-feed", "a.csv", b"x,y,z,i,j,k,feed\n0.1,0,2.0,0.5,0,0.8,1e-300\n", 2,
     ":2:21: 1e-300 is not a feed (the feed must be at least 1e-06 per minute)"),
    ("apt-short-goto", "a.apt", b"UNITS/MM\nGOTO/1,2\n", 2, ":2:6: GOTO takes 3 or 6 numbers (x, y, z[, i, j, k]), got 2"),
    ("apt-word", "a.apt", b"UNITS/MM\nGOTO/1,2,x\n", 2, ":2:10: 'x' is not a number (GOTO)"),
    ("apt-feed", "a.apt", b"UNITS/MM\nFEDRAT/-3\nGOTO/1,2,3\n", 2, ":2:8: FEDRAT needs a positive feed"),
    ("apt-continued-at-end", "a.apt", b"UNITS/MM\nGOTO/1,2,$\n", 2, ":2: the file ends inside a continued statement"),
    ("apt-units", "a.apt", b"UNITS/FEET\nGOTO/1,2,3\n", 2, ":1:7: unsupported unit UNITS/FEET"),
    ("apt-huge", "a.apt", b"UNITS/MM\nGOTO/1,2,1e300\n", 2,
     ":2:10: 1e300 is too large for a toolpath (magnitude over 1e+09) (GOTO)"),
    ("gcode-cycle", "a.nc", b"G21\nG0 X0 Y0 Z2\nG84 X0 Y0 Z-5 R1 F50\n", 2,
     ":3:1: G84 (a tapping cycle) is not understood by pmcam"),
    ("gcode-letters", "a.nc", b"G21\nG0 X0 Y0 Z2\nG1 X0.1 Y0.x\n", 2, ":3:12: X is not understood by pmcam"),
    ("gcode-lone-number", "a.nc", b"G21\nG0 X0 Y0 Z2\nG1 X0.1 5\n", 2,
     ":3:9: the character '5' is not understood by pmcam's G-code reader"),
    ("gcode-inch-after-mm", "a.nc", b"G21\nG0 X0 Y0 Z2\nG20\nG1 X1\n", 2,
     ":3:1: the unit changes from mm to in after moves: one unit per file"),
    ("gcode-variable", "a.mpf", b"N10 TRAORI\nN20 G1 X=_UNSET*2 F100\n", 2,
     ":2:10: _UNSET is not a variable the program has set or declared"),
    ("heidenhain-q", "a.h", b"0 BEGIN PGM P MM\n1 FN 9: IF +Q1 EQU +5 GOTO LBL 2\n", 2,
     ":2:3: FN 9 is not understood by pmcam (it reads FN 0 to FN 5, the arithmetic)"),
    ("gcode-endless", "a.ngc", b"G21\nG0 X0 Y0 Z2\no1 while [1]\no1 endwhile\n", 2,
     ":4:1: the program jumps back more than 200,000 times (an endless loop?)"),
    ("gcode-huge-code", "a.nc", b"G21\nG0 X0 Y0 Z2\nG1" + b"9" * 900 + b" X1\n", 2,
     ":3:1: G1" + "9" * 900 + " is not understood by pmcam"),
]


@pytest.mark.parametrize("name, data, status, message", [c[1:] for c in CORPUS], ids=[c[0] for c in CORPUS])
def test_a_hostile_file_gets_its_exit_status_and_one_line_naming_where(tmp_path, name, data, status, message):
    path = tmp_path / name
    path.write_bytes(data)
    result = CliRunner().invoke(cli, ["check", str(path)])
    assert result.exit_code == status, result.output
    kind = "refused" if status == 1 else "error"
    assert result.output.splitlines()[-1] == f"pmcam: {kind}: {path}{message}"


@pytest.mark.parametrize("case", ["binary", "huge", "far-away", "one-huge-line", "gcode-cycle"])
def test_plan_refuses_the_same_files_the_same_way(tmp_path, case):
    name, data, status, message = next(c[1:] for c in CORPUS if c[0] == case)
    path = tmp_path / name
    path.write_bytes(data)
    result = CliRunner().invoke(cli, ["plan", str(path), "-o", str(tmp_path / "out.mcap")])
    assert result.exit_code == status and result.output.splitlines()[-1].endswith(f"{path}{message}")
    assert not (tmp_path / "out.mcap").exists()


def test_a_spreadsheet_csv_with_a_byte_order_mark_and_crlf_is_read(tmp_path):
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbfx,y,z,i,j,k\r\n" + GOOD.replace("\n", "\r\n").encode())
    result = CliRunner().invoke(cli, ["check", str(path)])
    assert result.exit_code == 0, result.output
    assert f"{path}: 2 poses (five-axis) on machine seed: 2 feasible, 0 infeasible" in result.output
