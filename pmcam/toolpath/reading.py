"""Toolpaths: tool (TCP) poses in the workpiece frame, read from CSV, APT CLDATA or
G-code.

Formats are those of docs/formats.md, one reader module each
(:mod:`~pmcam.toolpath.csv_reader`, :mod:`~pmcam.toolpath.apt_reader`,
:mod:`~pmcam.toolpath.gcode.reader`). A
:class:`Toolpath` holds n rows:

- ``positions`` : (n, 3) TCP in the workpiece frame, machine length unit.
- ``axes`` : (n, 3) unit tool axes (five-axis input), or None.
- ``euler`` : (n, 3) ZYZ angles of the tool frame in the workpiece frame, rad (six-axis
  input), or None. Exactly one of ``axes`` and ``euler`` is set.
- ``torsion`` : (n,) pinned tool torsion, rad, NaN where free (five-axis only), or None.
- ``feed`` : (n,) commanded feed, length units per minute, NaN where none was given yet.
- ``rapid`` : (n,) True where the row is reached by a positioning move.
- ``lines`` : (n,) the file line of each row (1-based).

The tool frames these describe, with the torsion of five-axis input as the planner's
free parameter, are built in :class:`pmcam.resolve.PathPoses`.

Readers stream the file line by line into typed arrays, moved a chunk of rows at a
time into :mod:`pmcam.files.arrays` arrays (on disk for long files, so memory stays bounded),
and stop at the first unusable value with a :class:`ToolpathError` naming file, line
and column.
"""

from __future__ import annotations

import os
from dataclasses import replace
import re
from pathlib import Path

import numpy as np

from pmcam.files import arrays as store
from pmcam.errors import RefusedError, ToolpathError
from pmcam.machine.model import LENGTH_UNITS_M, Machine
from pmcam.toolpath.apt_reader import read_apt
from pmcam.toolpath.csv_reader import read_csv, write_csv
from pmcam.toolpath.gcode import DIALECTS, GcodeOptions, read_gcode
from pmcam.toolpath.model import Toolpath, unit_scale
from pmcam.toolpath.rows import Rows

__all__ = ["FORMATS", "Toolpath", "beyond_reach", "detect_format", "as_written", "read_toolpath", "unit_scale", "write_csv"]

#: Toolpath formats (``--format``): "auto" chooses by content.
FORMATS = ("auto", "csv", "apt", *DIALECTS)


_APT_START = re.compile(r"^\s*(\$\$|[A-Z][A-Z0-9]*\s*/|GOTO|RAPID|FINI|MULTAX|FEDRAT|PARTNO|UNITS)",
                        re.IGNORECASE)
# a G-code file's first line: %, a program number, a block, a word, a comment, a Heidenhain program
_GCODE_START = re.compile(r"^\s*(%|[O:]\d|N\d|[GMTSFXYZ]\s*[+-]?[\d.]|\(|;|TRAORI|(\d+\s+)?BEGIN\s+PGM|\d+\s+[A-Z])",
                          re.IGNORECASE)


def _first_content_line(handle):
    for line in handle:
        if line.strip() and not line.lstrip().startswith("#"):
            return line
    return None


#: A TCP farther than this many machine sizes (base radius plus links plus the longest
#: stroke) from the workpiece origin (itself placed in the base) is beyond every pose.
REACH_FACTOR = 10.0


def beyond_reach(machine: Machine, toolpath: Toolpath) -> RefusedError | None:
    """The refusal of a toolpath with rows that no pose of the machine reaches by far
    (REACH_FACTOR machine sizes; they would make the path's length, and what is sampled
    along it, absurd), naming the first such row and its line; else None. A chunk of rows
    at a time."""
    g, act = machine.geometry, machine.actuators
    size = g.R + g.a + g.b + g.c + float(np.max(np.abs(np.concatenate([act.stroke_min, act.stroke_max]))))
    reach = REACH_FACTOR * size + float(np.linalg.norm(machine.workpiece_in_base[:3, 3]))
    count, first = 0, None
    for a, b in store.chunks(0, len(toolpath)):
        far = np.flatnonzero(np.linalg.norm(np.asarray(toolpath.positions[a:b]), axis=1) > reach)
        count += len(far)
        if first is None and len(far):
            first = a + int(far[0])
    if first is None:
        return None
    p = np.asarray(toolpath.positions[first])
    return RefusedError(f"{toolpath.source}:{int(toolpath.lines[first])}: {count} row(s) beyond the machine's reach, "
                        f"the first row {first + 1} at ({p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g}), more than {reach:.6g} "
                        f"{machine.length_unit} from the workpiece origin: nothing was planned")


def detect_format(first: str | None) -> str:
    """The format of a file whose first content line is ``first``: "apt" (an APT word),
    "gcode" (a block, a word, %, a program number or comment) or "csv" (a header row)."""
    if first is not None and _APT_START.match(first):
        return "apt"
    if first is not None and _GCODE_START.match(first):
        return "gcode"
    return "csv"


def read_toolpath(path: str | os.PathLike, machine: Machine, units: str | None = None,
                  progress=None, fmt: str = "auto", tool_axis=(0.0, 0.0, 1.0), tolerance: float = 1e-3,
                  gcode: GcodeOptions | None = None) -> Toolpath:
    """Read a CSV, APT CLDATA or G-code toolpath (``fmt`` one of FORMATS; "auto" chooses
    by content, :func:`detect_format`) in ``units`` (default: the machine's unit).
    G-code only: ``tool_axis`` (3,) is the fixed axis of three-axis code and arcs become
    chords within ``tolerance`` (machine unit); ``gcode`` gives the rest of the G-code
    reader's options (the source kinematics, arc centres), overriding those two. ``progress(fraction)`` hears how much of
    the file has been read, a chunk of rows at a time."""
    path = Path(path)
    if units is not None and units not in LENGTH_UNITS_M:
        raise ToolpathError(path, None, None, f"unknown unit {units!r} (use one of {', '.join(LENGTH_UNITS_M)})")
    if fmt not in FORMATS:
        raise ToolpathError(path, None, None, f"unknown format {fmt!r} (use one of {', '.join(FORMATS)})")
    try:
        handle = open(path, "r", encoding="utf-8-sig", errors="strict", newline="")
    except OSError as exc:
        raise ToolpathError(path, None, None, f"cannot read toolpath: {exc.strerror}") from None
    with handle:
        try:
            if fmt == "auto":
                fmt = detect_format(_first_content_line(handle))
                handle.seek(0)
            rows = Rows(handle, progress)
            if fmt == "apt":
                return read_apt(handle, str(path), machine, units, rows)
            if fmt in DIALECTS:
                options = gcode or GcodeOptions(tuple(tool_axis), tolerance)
                return read_gcode(handle, str(path), machine, units, rows, fmt, options)
            return replace(read_csv(handle, str(path), unit_scale(units, machine), rows), unit=units or machine.length_unit, format="csv")
        except UnicodeDecodeError:
            raise _not_utf8(path) from None


def _not_utf8(path: Path) -> ToolpathError:
    """The error naming the line and column of a file's first byte that is not UTF-8."""
    with open(path, "rb") as f:
        for lineno, raw in enumerate(f, start=1):
            try:
                raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                col = len(raw[:exc.start].decode("utf-8")) + 1
                return ToolpathError(path, lineno, col, f"byte 0x{raw[exc.start]:02x} is not UTF-8 text "
                                                        "(save the file as UTF-8)")
    return ToolpathError(path, None, None, "not UTF-8 text")


def as_written(toolpath: Toolpath, machine: Machine) -> Toolpath:
    """``toolpath`` as ``pmcam plan`` reads it back from :func:`write_csv` (its numbers
    rounded as written, its axes made unit again): what is checked on it holds for the
    file (:mod:`pmcam.placement.continuity`, where a back-off may pass a limit by 1e-9)."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        write_csv(Path(tmp) / "rows.csv", toolpath)
        return read_toolpath(Path(tmp) / "rows.csv", machine)
