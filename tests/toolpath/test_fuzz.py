"""Every reader is total: any bytes give a toolpath (or a machine) or one located refusal, never
an internal error. Mutants of real programs of every dialect, APT, CSV and the bundled machine
file (bytes flipped, tokens inserted, lines cut and repeated), drawn by Hypothesis with a fixed
seed so that CI runs the same cases."""

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from pmcam.errors import PmcamError
from pmcam.machine import load_machine
from pmcam.machine.model import Machine
from pmcam.toolpath import read_toolpath
from pmcam.toolpath.gcode import GcodeOptions, load_source_kinematics

from conftest import SAMPLES

PROGRAMS = {
    "ngc": "%\nM428 ;TCP\nG21 G90 G17\n#1 = 2\n#<_z> = [#1 * -1]\no100 sub\nG1 X[#1 + 1] Y#2 Z#<_z> A-10 C20 F100\n"
           "o100 endsub\nG0 X0 Y0 Z5 A0 C0\no100 call [1] [2]\no2 repeat [2]\nG93 G1 X1 Y1 A-20 C40 F50\no2 endrepeat\n"
           "G94 G83 R2 Z-3 Q1 X5 Y5 F50\nG80\nG28 G91 Z0\nG90\nM429\nM30\n%\n",
    "sinumerik": "; NX post\nN10 DEF REAL _camtolerance, _Z_HOME=100\nN20 _camtolerance=0.01\nN30 G71 G90 G64\n"
                 "N40 CYCLE832(_camtolerance,0,1)\nN50 SUPA G0 Z=_Z_HOME\nN60 TRAORI\nN70 G0 X0 Y0 Z5 A3=0 B3=0 C3=1\n"
                 "N80 R1=2.5\nN90 G1 X=R1*2 Y=IC(1) Z=-1 A3=0.1 B3=0 C3=1 F200\nN100 MCALL CYCLE81(10,0,2,-5)\n"
                 "N110 X10 Y10\nN120 MCALL\nN130 CYCLE800(1,\"T\",200000,57,0,0,0,30,0,0,0,0,0,-1,100,1)\n"
                 "N140 G1 X1 Y1 Z1\nN150 TRAFOOF\nN160 M30\n",
    "heidenhain": "0 BEGIN PGM P MM\n1 BLK FORM 0.1 Z X-50 Y-50 Z-20\n2 TOOL CALL 1 Z S5000\n3 Q1 = 10\n"
                  "4 FN 1: Q2 = +Q1 + +5\n5 L X+0 Y+0 Z+Q1 FMAX\n6 LBL 1\n7 L X+Q2 Y+1 Z-1 F200\n8 CALL LBL 1 REP 2\n"
                  "9 CYCL DEF 200 DRILLING ~\nQ200=2 ;SET-UP CLEARANCE ~\nQ201=-5 ;DEPTH ~\nQ206=150 ;FEED ~\n"
                  "Q202=2 ;PLUNGING DEPTH ~\nQ203=+0 ;SURFACE COORDINATE ~\nQ204=50 ;2ND SET-UP CLEARANCE\n"
                  "10 L X+10 Y+10 FMAX M99\n11 PLANE SPATIAL SPA+0 SPB+30 SPC+0 TURN FMAX\n12 L X+1 Z+5 FMAX\n"
                  "13 PLANE RESET STAY\n14 M128\n15 L X+1 Y+1 Z+5 B+10 C+20 F100\n16 M129\n17 END PGM P MM\n",
}
FILES = {name: (SAMPLES / name).read_bytes() for name in
         ["helix_5axis.csv", "rapids_5axis.apt", "pocket_3axis.nc", "rapids_5axis_fanuc.nc"]}
FILES |= {f"program.{name}": text.encode() for name, text in PROGRAMS.items()}
TOKENS = [b"G1", b"G93", b"G94", b"#1", b"#<a>", b"[", b"]", b"(", b")", b";", b"X", b"1e308", b"9" * 60, b"o100 call",
          b"o1 while [1]", b"o1 endwhile", b"M98 P100", b"M99", b"CALL LBL 1", b"LBL 0", b"Q1", b"=", b"R1=", b"DEF REAL ",
          b"CYCLE81(", b"~", b"\xff", b"\x00", b"TRAORI", b"M128", b"A30", b"C-400", b"G68.2 I0 J90 K0", b"G2", b"I0",
          b"inf", b"nan", b"-", b".", b",", b"\n", b"G81 R1 Z-1", b"PLANE SPATIAL SPB+90", b"FN 4: Q1 = +1 DIV +0"]

mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 10**6), st.integers(0, 255)),
    st.tuples(st.just("insert"), st.integers(0, 10**6), st.sampled_from(TOKENS)),
    st.tuples(st.just("cut"), st.integers(0, 10**6), st.integers(1, 5)),
    st.tuples(st.just("repeat"), st.integers(0, 10**6), st.integers(1, 50)))


def mutated(data: bytes, edits) -> bytes:
    for kind, where, what in edits:
        at = where % (len(data) + 1)
        if kind == "flip" and data:
            at %= len(data)
            data = data[:at] + bytes([what]) + data[at + 1:]
        elif kind == "insert":
            data = data[:at] + what + data[at:]
        else:
            lines = data.split(b"\n")
            i = at % len(lines)
            lines[i:i + 1] = [] if kind == "cut" else [lines[i]] * what
            data = b"\n".join(lines)
    return data


FUZZ = settings(max_examples=120, derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
AC, BC = (GcodeOptions(kinematics=load_source_kinematics(k)) for k in ("linuxcnc-xyzac-trt", "head-table-bc"))


def kinematics(name: str) -> GcodeOptions:
    return BC if "heidenhain" in name else AC


@pytest.mark.parametrize("name", sorted(FILES))
def test_a_mutated_toolpath_reads_or_is_refused_by_place(tmp_path, monkeypatch, name):
    """(An endless loop a mutant makes is refused after 500 jumps back, not 200,000: the same
    refusal, sooner.)"""
    monkeypatch.setattr("pmcam.toolpath.gcode.program.MOST_JUMPS", 500)
    machine = load_machine("seed")
    suffix = Path(name).suffix

    @FUZZ
    @given(st.lists(mutation, min_size=1, max_size=6))
    def check(edits):
        path = tmp_path / f"m{suffix}"
        path.write_bytes(mutated(FILES[name], edits))
        for gcode in (None, kinematics(name)):
            try:
                read_toolpath(path, machine, gcode=gcode)
            except PmcamError as exc:
                assert str(exc).strip() and "\n" not in str(exc)
    check()


@pytest.mark.parametrize("name", sorted(FILES))
def test_the_unmutated_files_read(tmp_path, name):
    """(So that the mutants start from files that read: a refusal of a mutant is its own.)"""
    path = tmp_path / f"m{Path(name).suffix}"
    path.write_bytes(FILES[name])
    assert len(read_toolpath(path, load_machine("seed"), gcode=kinematics(name))) > 0


def test_a_mutated_machine_file_loads_or_is_refused_by_name(tmp_path):
    seed = (Path(load_machine.__code__.co_filename).parent / "bundled" / "seed.toml").read_bytes()

    @FUZZ
    @given(st.lists(mutation, min_size=1, max_size=6))
    def check(edits):
        path = tmp_path / "m.toml"
        path.write_bytes(mutated(seed, edits))
        try:
            Machine.from_toml(path)
        except PmcamError as exc:
            assert str(exc).startswith(str(path))
    check()
