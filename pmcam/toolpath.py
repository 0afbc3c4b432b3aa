"""Toolpaths: tool (TCP) poses in the workpiece frame, read from CSV or APT CLDATA.

Formats are those of spec/interfaces.md. A :class:`Toolpath` holds n rows:

- ``positions`` : (n, 3) TCP in the workpiece frame, machine length unit.
- ``axes`` : (n, 3) unit tool axes (five-axis input), or None.
- ``euler`` : (n, 3) ZYZ angles of the tool frame in the workpiece frame, rad (six-axis
  input), or None. Exactly one of ``axes`` and ``euler`` is set.
- ``torsion`` : (n,) pinned tool torsion, rad, NaN where free (five-axis only), or None.
- ``feed`` : (n,) commanded feed, length units per minute, NaN where none was given yet.
- ``rapid`` : (n,) True where the row is reached by a positioning move.
- ``lines`` : (n,) the file line of each row (1-based).

The tool frames these describe, with the torsion of five-axis input as the planner's
free parameter, are built in :class:`pmcam.redundancy.PathPoses`.

Readers stream the file line by line into typed arrays, moved a chunk of rows at a
time into :mod:`pmcam.store` arrays (on disk for long files, so memory stays bounded),
and stop at the first unusable value with a :class:`ToolpathError` naming file, line
and column.
"""

from __future__ import annotations

import math
import os
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import store
from .errors import ToolpathError
from .machine import LENGTH_UNITS_M, Machine


@dataclass(frozen=True)
class Toolpath:
    source: str
    positions: np.ndarray
    axes: np.ndarray | None
    euler: np.ndarray | None
    torsion: np.ndarray | None
    feed: np.ndarray
    rapid: np.ndarray
    lines: np.ndarray
    warnings: tuple[str, ...] = field(default=())

    def __len__(self) -> int:
        return self.positions.shape[0]

    @property
    def five_axis(self) -> bool:
        """True when the torsion about the tool axis is free for the planner to choose."""
        return self.axes is not None


def unit_scale(units: str | None, machine: Machine) -> float:
    """Factor from toolpath length unit to the machine's (None: the machine's own)."""
    if units is None:
        return 1.0
    return LENGTH_UNITS_M[units] / LENGTH_UNITS_M[machine.length_unit]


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
    scale = unit_scale(units, machine)
    with handle:
        try:
            first = _first_content_line(handle)
            handle.seek(0)
            rows = _Rows(handle, progress)
            if first is not None and _APT_START.match(first):
                return _read_apt(handle, str(path), machine, units, rows)
            return _read_csv(handle, str(path), scale, rows)
        except UnicodeDecodeError as exc:
            raise ToolpathError(path, None, None, f"not a text file ({exc.reason})") from None


_APT_START = re.compile(r"^\s*(\$\$|[A-Z][A-Z0-9]*\s*/|GOTO|RAPID|FINI|MULTAX|FEDRAT|PARTNO|UNITS)",
                        re.IGNORECASE)


def _first_content_line(handle):
    for line in handle:
        if line.strip() and not line.lstrip().startswith("#"):
            return line
    return None


class _Rows:
    """Values parsed row by row into compact typed arrays, moved every chunk of rows
    (``store.LIMITS.chunk_rows``) into :class:`pmcam.store.Builder` s, so a long file goes
    to disk as it is read."""

    def __init__(self, handle, progress=None):
        self.handle, self.progress = handle, progress
        self.size = os.fstat(handle.fileno()).st_size
        self.count = 0

    def columns(self, names, typecodes=None):
        """Start the named columns (typecodes of :mod:`array`, default "d"); their arrays."""
        typecodes = typecodes or {}
        self.codes = {n: typecodes.get(n, "d") for n in names}
        self.values = {n: array(c) for n, c in self.codes.items()}
        self.built = {n: store.Builder((), _DTYPES[c]) for n, c in self.codes.items()}
        return self.values           # (the same dict as its arrays move to the store)

    def row_done(self):
        self.count += 1
        if self.count % store.LIMITS.chunk_rows == 0:
            self._flush()

    def _flush(self):
        for n, code in self.codes.items():
            self.built[n].append(np.frombuffer(self.values[n], dtype=_DTYPES[code]))
            self.values[n] = array(code)
        if self.progress and self.size:          # the byte position of the buffered reader
            self.progress(min(1.0, self.handle.buffer.tell() / self.size))

    def finish(self) -> dict:
        self._flush()
        return {n: b.finish() for n, b in self.built.items()}


_DTYPES = {"d": np.float64, "b": np.int8, "q": np.int64}


def _stacked(columns: dict, names, transform=lambda v: v) -> np.ndarray:
    """(n, len(names)) array of the named columns, ``transform`` applied a chunk at a time."""
    return store.computed((len(columns[names[0]]), len(names)),
                          lambda a, b: transform(np.column_stack([columns[c][a:b] for c in names])))


def _converted(values: np.ndarray, transform, dtype=float) -> np.ndarray:
    return store.computed(values.shape, lambda a, b: transform(values[a:b]), dtype)


def _unit_rows(v):
    return v / np.linalg.norm(v, axis=1)[:, None]


# --- CSV ------------------------------------------------------------------------------

_ORIENT_AXIS = ("i", "j", "k")
_ORIENT_EULER = ("phi", "theta", "psi")
_KNOWN = {"x", "y", "z", *_ORIENT_AXIS, *_ORIENT_EULER, "feed", "motion", "torsion"}
_MOTION = {"cut": False, "g1": False, "g01": False, "rapid": True, "g0": True, "g00": True}


def _read_csv(handle, source: str, scale: float, rows: "_Rows") -> Toolpath:
    header = None
    header_line = 0
    lineno = 0
    for raw in handle:
        lineno += 1
        text = raw.rstrip("\r\n")
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        header, header_line = text, lineno
        break
    if header is None:
        raise ToolpathError(source, None, None, "empty toolpath: no header row and no data")
    fields, starts = _split(header)
    names = [f.strip().lower() for f in fields]
    index = {}
    for col, name in enumerate(names):
        if name not in _KNOWN:
            raise ToolpathError(source, header_line, starts[col] + 1,
                                f"unknown column {fields[col].strip()!r} (known: x, y, z, i, j, k, "
                                "phi, theta, psi, feed, motion, torsion)")
        if name in index:
            raise ToolpathError(source, header_line, starts[col] + 1, f"column {name!r} appears twice")
        index[name] = col
    for name in ("x", "y", "z"):
        if name not in index:
            raise ToolpathError(source, header_line, None, f"missing column {name!r}")
    has_axis = [n for n in _ORIENT_AXIS if n in index]
    has_euler = [n for n in _ORIENT_EULER if n in index]
    if has_axis and has_euler:
        second = max(index[has_axis[0]], index[has_euler[0]])
        raise ToolpathError(source, header_line, starts[second] + 1,
                            "both orientation forms given (i, j, k and phi, theta, psi): use one")
    if not has_axis and not has_euler:
        raise ToolpathError(source, header_line, None,
                            "missing orientation columns: give i, j, k (tool axis) or phi, theta, psi")
    orient = _ORIENT_AXIS if has_axis else _ORIENT_EULER
    for name in orient:
        if name not in index:
            raise ToolpathError(source, header_line, None, f"missing column {name!r}")
    if "torsion" in index and not has_axis:
        raise ToolpathError(source, header_line, starts[index["torsion"]] + 1,
                            "a torsion column goes with i, j, k input only (phi, theta, psi fix it)")

    numeric = ["x", "y", "z", *orient] + [n for n in ("feed", "torsion") if n in index]
    columns = rows.columns([*numeric, "rapid", "lines"], {"rapid": "b", "lines": "q"})
    motion_col = index.get("motion")
    ncols = len(names)
    feed_now = math.nan
    torsion_now = math.nan
    for raw in handle:
        lineno += 1
        text = raw.rstrip("\r\n")
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        fields, starts = _split(text)
        if len(fields) != ncols:
            raise ToolpathError(source, lineno, None,
                                f"expected {ncols} fields as in the header (line {header_line}), got {len(fields)}")
        for name in numeric:
            col = index[name]
            cell = fields[col].strip()
            if name in ("feed", "torsion") and cell == "":
                value = feed_now if name == "feed" else math.nan
            else:
                try:
                    value = float(cell)
                except ValueError:
                    raise ToolpathError(source, lineno, starts[col] + 1,
                                        f"{cell!r} is not a number (column {name})") from None
                if not math.isfinite(value):
                    raise ToolpathError(source, lineno, starts[col] + 1,
                                        f"{cell} is not a finite number (column {name})")
                if name == "feed":
                    if value <= 0:
                        raise ToolpathError(source, lineno, starts[col] + 1,
                                            f"feed must be positive, got {cell}")
                    feed_now = value
            columns[name].append(value)
        if orient is _ORIENT_AXIS:
            i, j, k = (columns[n][-1] for n in _ORIENT_AXIS)
            if i * i + j * j + k * k < 1e-24:
                raise ToolpathError(source, lineno, starts[index["i"]] + 1, "zero tool axis (i, j, k = 0, 0, 0)")
        if motion_col is not None:
            word = fields[motion_col].strip().lower()
            if word not in _MOTION:
                raise ToolpathError(source, lineno, starts[motion_col] + 1,
                                    f"motion must be cut, rapid, G1 or G0, got {fields[motion_col].strip()!r}")
            columns["rapid"].append(_MOTION[word])
        else:
            columns["rapid"].append(False)
        columns["lines"].append(lineno)
        rows.row_done()
    del torsion_now
    if not rows.count:
        raise ToolpathError(source, header_line, None, "empty toolpath: a header but no data rows")
    columns = rows.finish()
    n = rows.count
    positions = _stacked(columns, "xyz", lambda v: v * scale)
    axes = euler = torsion = None
    if orient is _ORIENT_AXIS:
        axes = _stacked(columns, _ORIENT_AXIS, _unit_rows)
        if "torsion" in columns:
            torsion = _converted(columns["torsion"], np.radians)
    else:
        euler = _stacked(columns, _ORIENT_EULER, np.radians)
    feed = _converted(columns["feed"], lambda v: v * scale) if "feed" in columns else store.full(n, np.nan)
    return Toolpath(source, positions, axes, euler, torsion, feed,
                    _converted(columns["rapid"], lambda v: v != 0, bool), columns["lines"])


def _split(text: str):
    """Fields of a CSV line and the 0-based character column where each starts."""
    fields = text.split(",")
    starts, pos = [], 0
    for f in fields:
        starts.append(pos)
        pos += len(f) + 1
    return fields, starts


# --- APT CLDATA -----------------------------------------------------------------------

_FEED_UNITS_M = {"MMPM": 1e-3, "IPM": 0.0254}


_APT_UNITS = {"MM": "mm", "INCHES": "in", "INCH": "in", "CM": "cm", "FEET": None}


def _read_apt(handle, source: str, machine: Machine, units: str | None, rows: "_Rows") -> Toolpath:
    """APT CLDATA. ``UNITS/MM|INCHES|CM`` sets the coordinate unit unless ``units`` is given."""
    file_units = None
    parsed = rows.columns(["x", "y", "z", "i", "j", "k", "feed", "rapid", "lines"], {"rapid": "b", "lines": "q"})
    skipped: dict[str, list[int]] = {}
    axis = (0.0, 0.0, 1.0)
    feed_now = math.nan
    rapid_next = False
    lineno = 0
    pending = ""
    pending_line = 0
    for raw in handle:
        lineno += 1
        text = raw.rstrip("\r\n")
        stripped = text.strip()
        if stripped.startswith("$$") or not stripped:
            if pending:
                raise ToolpathError(source, lineno, None, "a continued statement ends at a comment or blank line")
            continue
        comment = text.find("$$")
        if comment >= 0:
            text = text[:comment]
        if text.rstrip().endswith("$"):            # continuation onto the next line
            if not pending:
                pending_line = lineno
            pending += text.rstrip()[:-1]
            continue
        if pending:
            text, start_line, pending = pending + text, pending_line, ""
        else:
            start_line = lineno
        word, _, rest = text.strip().partition("/")
        word = word.strip().upper()
        args = [a.strip() for a in rest.split(",")] if rest.strip() else []
        offset = text.find("/") + 2 if "/" in text else 1
        if word == "GOTO":
            if len(args) not in (3, 6):
                raise ToolpathError(source, start_line, offset,
                                    f"GOTO takes 3 or 6 numbers (x, y, z[, i, j, k]), got {len(args)}")
            values = []
            col = offset
            for a in args:
                try:
                    v = float(a)
                except ValueError:
                    raise ToolpathError(source, start_line, col, f"{a!r} is not a number (GOTO)") from None
                if not math.isfinite(v):
                    raise ToolpathError(source, start_line, col, f"{a} is not a finite number (GOTO)")
                values.append(v)
                col += len(a) + 1
            if len(values) == 6:
                norm = math.sqrt(values[3] ** 2 + values[4] ** 2 + values[5] ** 2)
                if norm < 1e-12:
                    raise ToolpathError(source, start_line, offset, "zero tool axis (i, j, k = 0, 0, 0)")
                axis = (values[3] / norm, values[4] / norm, values[5] / norm)
            for name, value in zip("xyzijk", (*values[:3], *axis)):
                parsed[name].append(value)
            parsed["feed"].append(feed_now)
            parsed["rapid"].append(rapid_next)
            parsed["lines"].append(start_line)
            rows.row_done()
            rapid_next = False
        elif word == "FEDRAT":
            number, unit = None, None
            for a in args:
                if a.upper() in _FEED_UNITS_M:
                    unit = a.upper()
                else:
                    try:
                        number = float(a)
                    except ValueError:
                        raise ToolpathError(source, start_line, offset, f"{a!r} is not a feed (FEDRAT)") from None
            if number is None or not math.isfinite(number) or number <= 0:
                raise ToolpathError(source, start_line, offset, "FEDRAT needs a positive feed")
            # A feed with its own unit is kept in metres per minute until the end.
            feed_now = number * _FEED_UNITS_M[unit] if unit else -number
        elif word == "RAPID":
            rapid_next = True
        elif word == "UNITS" and args:
            name = args[0].upper()
            if name not in _APT_UNITS or _APT_UNITS[name] is None:
                raise ToolpathError(source, start_line, offset, f"unsupported unit UNITS/{args[0]}")
            file_units = _APT_UNITS[name]
        elif word == "MULTAX":
            pass                                    # GOTO with 6 numbers carries the axis either way
        elif word == "FINI":
            break
        else:
            skipped.setdefault(word or text.strip()[:20], []).append(start_line)
    if pending:
        raise ToolpathError(source, pending_line, None, "the file ends inside a continued statement")
    if not rows.count:
        raise ToolpathError(source, None, None, "empty toolpath: no GOTO statements")
    warnings = tuple(
        f"{source}:{at[0]}: skipped APT word {w}" + (f" (and {len(at) - 1} more, lines {at[1]}..{at[-1]})"
                                                    if len(at) > 1 else "")
        for w, at in skipped.items())
    if units is not None and file_units is not None and units != file_units:
        warnings += (f"{source}: the file says UNITS in {file_units}, --units {units} given: "
                     f"using {units}",)
    used = units or file_units
    scale = unit_scale(used, machine)
    metres_to_machine = 1.0 / LENGTH_UNITS_M[machine.length_unit]
    columns = rows.finish()
    # negative: a feed in the coordinate unit; positive: metres per minute (MMPM, IPM)
    feeds = _converted(columns["feed"], lambda f: np.where(f < 0, -f * scale, f * metres_to_machine))
    return Toolpath(source, _stacked(columns, "xyz", lambda v: v * scale), _stacked(columns, "ijk"), None,
                    None, feeds, _converted(columns["rapid"], lambda v: v != 0, bool), columns["lines"], warnings)
