"""Toolpaths: tool (TCP) poses in the workpiece frame, read from CSV or APT CLDATA.

Formats are those of spec/interfaces.md, one reader module each
(:mod:`~pmcam.toolpath.csv_reader`, :mod:`~pmcam.toolpath.apt_reader`). A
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
time into :mod:`pmcam.store` arrays (on disk for long files, so memory stays bounded),
and stop at the first unusable value with a :class:`ToolpathError` naming file, line
and column.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from ..errors import ToolpathError
from ..machine import LENGTH_UNITS_M, Machine
from .apt_reader import read_apt
from .csv_reader import read_csv
from .model import Toolpath, unit_scale
from .rows import Rows

__all__ = ["Toolpath", "read_toolpath", "unit_scale"]


_APT_START = re.compile(r"^\s*(\$\$|[A-Z][A-Z0-9]*\s*/|GOTO|RAPID|FINI|MULTAX|FEDRAT|PARTNO|UNITS)",
                        re.IGNORECASE)


def _first_content_line(handle):
    for line in handle:
        if line.strip() and not line.lstrip().startswith("#"):
            return line
    return None


def read_toolpath(path: str | os.PathLike, machine: Machine, units: str | None = None,
                  progress=None) -> Toolpath:
    """Read a CSV or APT CLDATA toolpath (chosen by content: APT files start with an APT
    word, CSV files with a header row) in ``units`` (default: the machine's unit).
    ``progress(fraction)`` hears how much of the file has been read, a chunk of rows at
    a time."""
    path = Path(path)
    if units is not None and units not in LENGTH_UNITS_M:
        raise ToolpathError(path, None, None, f"unknown unit {units!r} (use one of {', '.join(LENGTH_UNITS_M)})")
    try:
        handle = open(path, "r", encoding="utf-8", errors="strict", newline="")
    except OSError as exc:
        raise ToolpathError(path, None, None, f"cannot read toolpath: {exc.strerror}") from None
    with handle:
        try:
            first = _first_content_line(handle)
            handle.seek(0)
            rows = Rows(handle, progress)
            if first is not None and _APT_START.match(first):
                return read_apt(handle, str(path), machine, units, rows)
            return read_csv(handle, str(path), unit_scale(units, machine), rows)
        except UnicodeDecodeError as exc:
            raise ToolpathError(path, None, None, f"not a text file ({exc.reason})") from None
