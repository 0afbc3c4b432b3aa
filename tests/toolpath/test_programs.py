"""RS274/NGC programs read as LinuxCNC's own interpreter reads them: ``rs274`` (Debian's
linuxcnc-uspace, the reference interpreter of the dialect) prints the canonical moves of a
program, and pmcam's rows must be those moves, in order, with their feeds. The programs use
what posts use: parameters and expressions, subprograms with arguments, loops and
conditions, drilling cycles, inverse-time feed."""

import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from pmcam.machine import load_machine
from pmcam.toolpath import read_toolpath

RS274 = shutil.which("rs274")
if RS274 is None and os.environ.get("CI"):
    raise RuntimeError("rs274 (Debian's linuxcnc-uspace) is not installed: .ci/run installs it")
needs_rs274 = pytest.mark.skipif(RS274 is None, reason="rs274 (linuxcnc-uspace) is not installed")

_MOVE = re.compile(r"(STRAIGHT_TRAVERSE|STRAIGHT_FEED)\(([^)]*)\)")
_FEED = re.compile(r"SET_FEED_RATE\(([^)]*)\)")


def canonical_moves(path):
    """(positions (n, 3), rapid (n,), feed (n,)) of the program as rs274 interprets it."""
    run = subprocess.run([RS274, "-g", str(path)], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "LANG": "C"})
    positions, rapid, feeds, feed = [], [], [], np.nan
    for line in run.stdout.splitlines():
        if m := _FEED.search(line):
            feed = float(m.group(1))
        elif m := _MOVE.search(line):
            positions.append([float(v) for v in m.group(2).split(",")[:3]])
            rapid.append(m.group(1) == "STRAIGHT_TRAVERSE")
            feeds.append(feed)
    assert "error" not in run.stdout.lower() + run.stderr.lower(), run.stdout + run.stderr
    return np.array(positions), np.array(rapid), np.array(feeds)


PROGRAMS = {
    "expressions": """G21 G90 G17
#1 = 2
#<_depth> = -1.5
#2 = [#1 * 3 - 1]
G0 X0 Y0 Z5
G1 X[#1 * 2] Y[SIN[30] * 4] Z#<_depth> F100
G1 X[ABS[-3] + #2 / 5] Y[#1 ** 2 - FIX[2.7]] Z[-#1 / 4]
G1 X[ATAN[1]/[1] / 15] Y[SQRT[16] + ROUND[0.6]] Z[#1 MOD 3 - 3]
G1 X#2 Y-#1 Z[[1 + 2] * [3 - 1] / 12]
M2
""",
    "subprograms": """G21 G90
o100 sub
  #<local> = [#1 + 1]
  G1 X#<local> Y#2 Z-1 F200
  G1 X[#<local> + 0.5] Y[#2 + 0.5]
o100 endsub
G0 X0 Y0 Z5
o100 call [1] [2]
o100 call [3] [4]
#<_n> = 0
o200 while [#<_n> LT 3]
  G1 X[#<_n>] Y0 Z-2
  #<_n> = [#<_n> + 1]
o200 endwhile
o300 repeat [2]
  G1 X7 Y7
  G1 X8 Y8
o300 endrepeat
o400 if [#<_n> EQ 2]
  G1 X100
o400 elseif [#<_n> EQ 3]
  G1 X9 Y9 Z-3
o400 else
  G1 X200
o400 endif
M2
""",
    "cycles": """G21 G90 G17
G0 X0 Y0 Z5
G83 R2 Z-3 Q1.2 X5 Y5 F50
G73 R2 Z-2.5 Q1 X8 Y5
G98 G81 R1 Z-1 X1 Y1
X2
G99 G82 R1 Z-0.5 P0.2 X3 Y3
G80
G0 Z10
M2
""",
    "inverse-time": """G21 G90
G0 X0 Y0 Z1
G93 G1 X3 Y4 F10
G1 X3 Y4 Z0 F2
G94 G1 X0 F120
M2
""",
    "incremental": """G20 G90
G0 X0 Y0 Z0
G0 X1 Y1 Z0.5
G91 G1 X0.5 F10
Y-0.25 Z-0.1
G90 X0 Y0
M2
""",
}


@needs_rs274
@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_the_rows_are_the_reference_interpreters_moves(tmp_path, name):
    path = tmp_path / f"{name}.ngc"
    path.write_text(PROGRAMS[name])
    positions, rapid, feeds = canonical_moves(path)
    unit = "in" if "G20" in PROGRAMS[name] else "mm"
    tp = read_toolpath(path, load_machine("seed"), units=unit)
    scale = 25.4 if unit == "in" else 1.0
    np.testing.assert_allclose(tp.positions, positions * scale, atol=1e-4 * scale)   # rs274: 4 decimals
    np.testing.assert_array_equal(tp.rapid, rapid)
    cut = ~rapid
    np.testing.assert_allclose(tp.feed[cut], feeds[cut] * scale, rtol=1e-4)


def test_named_parameters_are_local_to_their_call(tmp_path):
    """As rs274: #<depth> set in the main program is not seen in a subprogram."""
    from pmcam.errors import ToolpathError
    path = tmp_path / "local.ngc"
    path.write_text("#<depth> = -1\no1 sub\nG1 X1 Y1 Z#<depth> F10\no1 endsub\nG0 X0 Y0 Z1\no1 call\nM2\n")
    with pytest.raises(ToolpathError, match=r"local.ngc:3:11: the parameter #<depth> is read before it is set"):
        read_toolpath(path, load_machine("seed"))


def test_a_cycles_fixed_retract_is_in_the_files_unit(tmp_path):
    """G73's chip-breaking retract is LinuxCNC's 0.010 inch (0.254 mm) whatever the file's unit:
    0.00254 in a program in dm (the machine's unit, the program saying none), not 0.254 dm."""
    path = tmp_path / "dm.ngc"
    path.write_text("G90 G17\nG0 X0 Y0 Z5\nG73 R2 Z-2.5 Q1 X8 Y5 F50\nG80\nM2\n")
    tp = read_toolpath(path, load_machine("seed-dm"))
    z, rapid = tp.positions[:, 2], tp.rapid
    breaks = [(z[i - 1], z[i]) for i in range(1, len(tp)) if rapid[i] and not rapid[i - 1] and z[i] < 2]
    assert breaks and all(abs(up - (depth + 0.00254)) < 1e-12 for depth, up in breaks)
