import math
import tracemalloc

import numpy as np
import pytest

from pmcam.errors import ToolpathError
from pmcam.toolpath import read_toolpath

from conftest import write_file


def test_csv_columns_in_any_order_and_case_with_comments(tmp_path, seed):
    path = write_file(tmp_path, "# a comment\nK,j,I,Z,y,X,Feed,Motion\n"
                           "1,0,0,2.0,0.1,0.2,30,G0\n# inside\n\n0,1,1,2.1,0.0,0.1,,cut\n")
    tp = read_toolpath(path, seed)
    assert len(tp) == 2 and tp.five_axis
    np.testing.assert_allclose(tp.positions, [[0.2, 0.1, 2.0], [0.1, 0.0, 2.1]])
    np.testing.assert_allclose(tp.axes[1], [1 / math.sqrt(2), 1 / math.sqrt(2), 0.0])
    np.testing.assert_array_equal(tp.feed, [30.0, 30.0])           # applies from that row on
    np.testing.assert_array_equal(tp.rapid, [True, False])
    np.testing.assert_array_equal(tp.lines, [3, 6])


def test_csv_euler_input_is_six_axis_in_radians(tmp_path, seed):
    tp = read_toolpath(write_file(tmp_path, "x,y,z,phi,theta,psi\n0,0,2,10,20,30\n"), seed)
    assert not tp.five_axis
    np.testing.assert_allclose(tp.euler, np.radians([[10, 20, 30]]))


def test_units_convert_lengths_and_feed_to_the_machine_unit(tmp_path, seed):
    tp = read_toolpath(write_file(tmp_path, "x,y,z,i,j,k,feed\n1,2,3,0,0,1,600\n"), seed, units="cm")
    np.testing.assert_allclose(tp.positions, [[10.0, 20.0, 30.0]])
    assert tp.feed[0] == pytest.approx(6000.0)


def test_torsion_column_pins_the_torsion(tmp_path, seed):
    tp = read_toolpath(write_file(tmp_path, "x,y,z,i,j,k,torsion\n0,0,2,0,0,1,-40\n0,0,2,0,0,1,\n"), seed)
    assert tp.torsion[0] == pytest.approx(math.radians(-40)) and math.isnan(tp.torsion[1])


@pytest.mark.parametrize("text, where, message", [
    ("x,y,i,j,k\n1,2,0,0,1\n", ":1: ", "missing column 'z'"),
    ("x,y,z,i,j,k\n1,2,abc,0,0,1\n", ":2:5: ", "'abc' is not a number (column z)"),
    ("x,y,z,i,j,k\n1,nan,2,0,0,1\n", ":2:3: ", "nan is not a finite number (column y)"),
    ("x,y,z,i,j,k\n1,2,inf,0,0,1\n", ":2:5: ", "inf is not a finite number (column z)"),
    ("x,y,z,i,j,k\n1,2,3,0,0,0\n", ":2:7: ", "zero tool axis (i, j, k = 0, 0, 0)"),
    ("x,y,z,i,j,k,phi,theta,psi\n1,2,3,0,0,1,0,0,0\n", ":1:13: ",
     "both orientation forms given (i, j, k and phi, theta, psi): use one"),
    ("x,y,z\n1,2,3\n", ":1: ", "missing orientation columns: give i, j, k (tool axis) or phi, theta, psi"),
    ("x,y,z,i,j,k\n1,2,3,0,0\n", ":2:10: ", "expected 6 fields as in the header (line 1), got 5"),
    ("x,y,z,i,j,k,motion\n1,2,3,0,0,1,fly\n", ":2:13: ", "motion must be cut, rapid, G1 or G0, got 'fly'"),
    ("x,y,z,i,j,k,colour\n", ":1:13: ", "unknown column 'colour'"),
    ("x,y,z,i,j,k,feed\n1,2,3,0,0,1,-5\n", ":2:13: ", "feed must be positive, got -5"),
    ("x,y,z,i,j,k\n", ":1: ", "empty toolpath: a header but no data rows"),
    ("", ": ", "empty toolpath: no header row and no data"),
    ("# only a comment\n\n", ": ", "empty toolpath: no header row and no data"),
], ids=["missing-column", "not-a-number", "nan", "infinity", "zero-axis", "both-orientations",
        "no-orientation", "field-count", "bad-motion", "unknown-column", "negative-feed",
        "header-only", "empty-file", "comments-only"])
def test_csv_errors_name_file_line_and_column(tmp_path, seed, text, where, message):
    path = write_file(tmp_path, text)
    with pytest.raises(ToolpathError) as err:
        read_toolpath(path, seed)
    assert str(err.value).startswith(f"{path}{where}")
    assert message in str(err.value)


def test_missing_and_binary_files(tmp_path, seed):
    with pytest.raises(ToolpathError, match="cannot read toolpath"):
        read_toolpath(tmp_path / "nope.csv", seed)
    path = tmp_path / "bin.csv"
    path.write_bytes(b"x,y,z\n\xff\xfe\x00\n")
    with pytest.raises(ToolpathError) as e:
        read_toolpath(path, seed)
    assert str(e.value) == f"{path}:2:1: byte 0xff is not UTF-8 text (save the file as UTF-8)"


APT = """$$ a comment
PARTNO/TEST
UNITS/INCHES
MULTAX/ON
FEDRAT/10.0,IPM
RAPID
GOTO/1.0,2.0,3.0,0.0,0.0,1.0
GOTO/1.5,2.0,3.0,$
0.0,0.6,0.8
SPINDL/ON
GOTO/1.5,2.5,3.0
SPINDL/OFF
FINI
GOTO/9,9,9
"""


def test_apt_reads_motion_feed_units_and_continuations(tmp_path, seed):
    path = write_file(tmp_path, APT, "path.apt")
    tp = read_toolpath(path, seed)                                # UNITS/INCHES from the file
    assert len(tp) == 3 and tp.five_axis
    np.testing.assert_allclose(tp.positions[0], np.array([1.0, 2.0, 3.0]) * 25.4)
    np.testing.assert_allclose(tp.axes[1], [0.0, 0.6, 0.8])
    np.testing.assert_allclose(tp.axes[2], [0.0, 0.6, 0.8])      # three numbers keep the axis
    np.testing.assert_array_equal(tp.rapid, [True, False, False])
    np.testing.assert_allclose(tp.feed, 10.0 * 25.4)            # IPM to mm per minute
    np.testing.assert_array_equal(tp.lines, [7, 8, 11])          # FINI ends the file
    assert list(tp.warnings) == [f"{path}:2: skipped APT word PARTNO",
                                 f"{path}:10: skipped APT word SPINDL (and 1 more, lines 12..12)"]


def test_apt_units_option_overrides_the_file_with_a_warning(tmp_path, seed):
    path = write_file(tmp_path, APT, "path.apt")
    tp = read_toolpath(path, seed, units="mm")
    np.testing.assert_allclose(tp.positions[0], [1.0, 2.0, 3.0])
    assert tp.warnings[-1] == f"{path}: the file says UNITS in in, --units mm given: using mm"


@pytest.mark.parametrize("text, where, message", [
    ("GOTO/1,2\n", ":1:6: ", "GOTO takes 3 or 6 numbers (x, y, z[, i, j, k]), got 2"),
    ("GOTO/1,b,3\n", ":1:8: ", "'b' is not a number (GOTO)"),
    ("GOTO/1,2,3,0,0,0\n", ":1:6: ", "zero tool axis"),
    ("FEDRAT/fast\nGOTO/1,2,3\n", ":1:8: ", "'fast' is not a feed (FEDRAT)"),
    ("GOTO/1,2,$\n", ":1: ", "the file ends inside a continued statement"),
    ("$$ nothing\nFINI\n", ": ", "empty toolpath: no GOTO statements"),
], ids=["goto-count", "goto-number", "goto-zero-axis", "fedrat", "open-continuation", "no-goto"])
def test_apt_errors_name_file_line_and_column(tmp_path, seed, text, where, message):
    path = write_file(tmp_path, text, "bad.apt")
    with pytest.raises(ToolpathError) as err:
        read_toolpath(path, seed)
    assert str(err.value).startswith(f"{path}{where}")
    assert message in str(err.value)


def _traced_read(tmp_path, seed, n):
    rng = np.random.default_rng(0)
    data = np.column_stack([rng.normal(size=(n, 3)), np.tile([0.0, 0.0, 1.0], (n, 1))])
    path = tmp_path / f"big{n}.csv"
    with open(path, "w") as f:
        f.write("x,y,z,i,j,k\n")
        np.savetxt(f, data, fmt="%.6f", delimiter=",")
    tracemalloc.start()
    tp = read_toolpath(path, seed)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_allclose(tp.positions, data[:, :3], atol=5e-7)
    return peak


def test_reading_a_large_file_stays_small(tmp_path, seed):
    assert _traced_read(tmp_path, seed, 100_000) < 30 * 2 ** 20     # in memory: under 300 bytes a row


def test_a_file_read_to_disk_costs_the_same_memory_at_any_length(tmp_path, seed):
    """Past the in-memory limit the rows go to disk a chunk at a time: reading four
    times the rows allocates no more (about 0.5 MB here, for 25,000 or 100,000 rows)."""
    from pmcam.files import arrays as store
    with store.limits(memory_rows=1000):
        short, long = (_traced_read(tmp_path, seed, n) for n in (25_000, 100_000))
    assert long < 2 * 2 ** 20 and long < 1.2 * short


def test_csv_blocks_read_as_rows_do(tmp_path, monkeypatch):
    """The CSV reader parses whole blocks of lines at once where every value is usable;
    the toolpath equals the one read line by line, with comments, a motion column, mixed
    spacing and blocks that straddle the store's chunks, and a bad value in the middle of
    a block is still named by line and column."""
    from pmcam.files import arrays as store
    from pmcam.machine.rest import load_machine
    import pmcam.toolpath.csv_reader as csv_reader
    machine = load_machine("seed")
    lines = ["# a comment", "X, y ,Z,i,j,k,feed,motion"]
    for n in range(50):
        lines.append(f"{0.1 + n * 1e-3:.6f}, {n * 1e-4:.7g},2.0,0.1,{n * 0.01:.3f},1,{30 + n % 3},{'G0' if n % 7 == 0 else ' cut'}")
        if n % 9 == 0:
            lines.append("# between rows")
    path = tmp_path / "blocks.csv"
    path.write_text("\n".join(lines) + "\n")
    with store.limits(chunk_rows=7):
        fast = read_toolpath(path, machine)
        monkeypatch.setattr(csv_reader._RowParser, "_parsed", lambda self, block: None)
        slow = read_toolpath(path, machine)
    for name in ("positions", "axes", "feed", "rapid", "lines"):
        np.testing.assert_array_equal(np.asarray(getattr(fast, name)), np.asarray(getattr(slow, name)))
    assert np.asarray(fast.rapid).sum() == 8 and int(np.asarray(fast.lines)[-1]) == len(lines)
    monkeypatch.undo()
    lines[30] = lines[30].replace(",2.0,", ",2.0x,")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ToolpathError) as err:
        read_toolpath(path, machine)
    assert str(err.value).startswith(f"{path}:31:")
    assert "'2.0x' is not a number (column z)" in str(err.value)
