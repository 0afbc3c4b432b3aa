"""The CSV toolpath reader (docs/formats.md, "CSV").

A header row names the columns, in any order, case-insensitive; ``#`` starts a comment
line. Positions are scaled to the machine unit; angles (degrees in the file) become rad.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from pmcam.files import arrays as store
from pmcam.errors import ToolpathError
from pmcam.toolpath.model import Toolpath
from pmcam.toolpath.rows import MAX_MAGNITUDE, MIN_FEED, Rows, converted, stacked, unit_rows, usable, usable_feed

_ORIENT_AXIS = ("i", "j", "k")
_ORIENT_EULER = ("phi", "theta", "psi")
_KNOWN = {"x", "y", "z", *_ORIENT_AXIS, *_ORIENT_EULER, "feed", "motion", "torsion", "line"}
_MOTION = {"cut": False, "g1": False, "g01": False, "rapid": True, "g0": True, "g00": True}
#: Lines parsed at once, and the characters such a block may hold (anything else, a NUL
#: or a tab among them, is read line by line, as are the words "nan" and "inf").
BLOCK_LINES = 1024
_BLOCK_CHARACTERS = frozenset("0123456789.+-eE, " + "".join(_MOTION) + "".join(_MOTION).upper())


@dataclass(frozen=True)
class _Header:
    line: int                   # file line of the header
    index: dict                 # column name -> 0-based field index
    orient: tuple               # _ORIENT_AXIS or _ORIENT_EULER
    numeric: list               # numeric columns in reading order

    @property
    def width(self) -> int:
        return len(self.index)


def _split(text: str):
    """Fields of a CSV line and the 0-based character column where each starts."""
    fields = text.split(",")
    starts, pos = [], 0
    for f in fields:
        starts.append(pos)
        pos += len(f) + 1
    return fields, starts


def _content_lines(handle):
    """(line number, text) of the lines that are neither blank nor comments."""
    for lineno, raw in enumerate(handle, start=1):
        text = raw.rstrip("\r\n")
        if text.strip() and not text.lstrip().startswith("#"):
            yield lineno, text


def _shown(text: str, most: int = 40) -> str:
    """``text`` quoted for a message, cut to ``most`` characters."""
    return repr(text) if len(text) <= most else repr(text[:most]) + f"... ({len(text)} characters)"


def _separator_hint(text: str) -> str:
    """A hint when a line separates its fields by something other than commas."""
    for sep, name in ((";", "';'"), ("\t", "tabs")):
        if sep in text:
            return f" (the line has {name}: pmcam reads comma-separated values)"
    return ""


def _parse_header(source: str, line: int, header: str) -> _Header:
    if "," not in header and _separator_hint(header):
        col = min(i for i in (header.find(";"), header.find("\t")) if i >= 0) + 1
        raise ToolpathError(source, line, col, "the header's fields are not separated by commas"
                            + _separator_hint(header))
    fields, starts = _split(header)
    names = [f.strip().lower() for f in fields]
    index = {}
    for col, name in enumerate(names):
        if name not in _KNOWN:
            raise ToolpathError(source, line, starts[col] + 1,
                                f"unknown column {_shown(fields[col].strip())} (known: x, y, z, i, j, k, "
                                "phi, theta, psi, feed, motion, torsion, line)")
        if name in index:
            raise ToolpathError(source, line, starts[col] + 1, f"column {_shown(name)} appears twice")
        index[name] = col
    for name in ("x", "y", "z"):
        if name not in index:
            raise ToolpathError(source, line, None, f"missing column {name!r}")
    has_axis = [n for n in _ORIENT_AXIS if n in index]
    has_euler = [n for n in _ORIENT_EULER if n in index]
    if has_axis and has_euler:
        second = max(index[has_axis[0]], index[has_euler[0]])
        raise ToolpathError(source, line, starts[second] + 1,
                            "both orientation forms given (i, j, k and phi, theta, psi): use one")
    if not has_axis and not has_euler:
        raise ToolpathError(source, line, None,
                            "missing orientation columns: give i, j, k (tool axis) or phi, theta, psi")
    orient = _ORIENT_AXIS if has_axis else _ORIENT_EULER
    for name in orient:
        if name not in index:
            raise ToolpathError(source, line, None, f"missing column {name!r}")
    if "torsion" in index and not has_axis:
        raise ToolpathError(source, line, starts[index["torsion"]] + 1,
                            "a torsion column goes with i, j, k input only (phi, theta, psi fix it)")
    numeric = ["x", "y", "z", *orient] + [n for n in ("feed", "torsion") if n in index]
    return _Header(line, index, orient, numeric)


class _RowParser:
    """Appends one data line's values to the columns, or raises naming line and column."""

    def __init__(self, source: str, header: _Header, columns: dict):
        self.source, self.header, self.columns = source, header, columns
        self.feed_now = math.nan

    def number(self, lineno, col, name, cell) -> float:
        if name in ("feed", "torsion") and cell == "":
            return self.feed_now if name == "feed" else math.nan
        try:
            value = float(cell)
        except ValueError:
            raise ToolpathError(self.source, lineno, col + 1, f"{_shown(cell)} is not a number (column {name})") from None
        problem = usable(value)
        if problem:
            raise ToolpathError(self.source, lineno, col + 1, f"{cell} {problem} (column {name})")
        if name == "feed":
            if value <= 0:
                raise ToolpathError(self.source, lineno, col + 1, f"feed must be positive, got {cell}")
            problem = usable_feed(value)
            if problem:
                raise ToolpathError(self.source, lineno, col + 1, f"{cell} {problem}")
            self.feed_now = value
        return value

    def row(self, lineno: int, text: str) -> None:
        h, columns = self.header, self.columns
        fields, starts = _split(text)
        if len(fields) != h.width:
            col = len(text) + 1 if len(fields) < h.width else starts[h.width] + 1
            raise ToolpathError(self.source, lineno, col,
                                f"expected {h.width} fields as in the header (line {h.line}), got {len(fields)}"
                                + _separator_hint(text))
        for name in h.numeric:
            col = h.index[name]
            columns[name].append(self.number(lineno, starts[col], name, fields[col].strip()))
        if h.orient is _ORIENT_AXIS:
            i, j, k = (columns[n][-1] for n in _ORIENT_AXIS)
            if i * i + j * j + k * k < 1e-24:
                raise ToolpathError(self.source, lineno, starts[h.index["i"]] + 1, "zero tool axis (i, j, k = 0, 0, 0)")
        motion = h.index.get("motion")
        if motion is not None:
            word = fields[motion].strip().lower()
            if word not in _MOTION:
                raise ToolpathError(self.source, lineno, starts[motion] + 1,
                                    f"motion must be cut, rapid, G1 or G0, got {_shown(fields[motion].strip())}")
            columns["rapid"].append(_MOTION[word])
        else:
            columns["rapid"].append(False)
        columns["lines"].append(lineno if "line" not in h.index else self.source_line(lineno, fields, starts))

    def source_line(self, lineno, fields, starts) -> int:
        """A ``line`` cell: the row's line in the program it came from (``pmcam convert``)."""
        col = self.header.index["line"]
        cell = fields[col].strip()
        if not re.fullmatch(r"\d{1,12}", cell) or int(cell) < 1:
            raise ToolpathError(self.source, lineno, starts[col] + 1, f"line must be a line number (1, 2, ...), "
                                                                     f"got {_shown(cell)}")
        return int(cell)

    def block(self, lines: list) -> None:
        """Append the (line number, text) ``lines`` at once where every value is usable,
        else one at a time (which names the first line and column at fault, and carries
        an empty feed or torsion cell forward)."""
        values = self._parsed(lines)
        if values is None:
            for lineno, text in lines:
                self.row(lineno, text)
            return
        columns = self.columns
        source_lines = values.pop("line", None)
        for name, column in values.items():
            columns[name].extend(column.tolist())
        columns["lines"].extend(source_lines if source_lines is not None else (lineno for lineno, _ in lines))
        if "feed" in values:
            self.feed_now = float(values["feed"][-1])

    def _parsed(self, lines: list):
        """{column: (k,) values} of ``lines``, with "rapid", or None where any line has the
        wrong field count or any value is not usable (module docstring)."""
        h = self.header
        if any(text.count(",") != h.width - 1 for _, text in lines):
            return None
        joined = ",".join(text for _, text in lines)
        if not _BLOCK_CHARACTERS.issuperset(joined):
            return None
        cells = joined.split(",")
        try:                               # (float, as line by line: the same numbers)
            values = {name: np.array(list(map(float, cells[h.index[name]::h.width]))) for name in h.numeric}
        except ValueError:                 # a word or an empty cell
            return None
        numbers = np.column_stack(list(values.values()))
        if not (np.isfinite(numbers).all() and (np.abs(numbers) <= MAX_MAGNITUDE).all()):
            return None
        if "feed" in values and not (values["feed"] >= MIN_FEED).all():
            return None
        if h.orient is _ORIENT_AXIS and not (sum(values[n] ** 2 for n in _ORIENT_AXIS) >= 1e-24).all():
            return None
        if "line" in h.index:
            numbers = cells[h.index["line"]::h.width]
            if not all(c.strip().isdigit() and 0 < len(c.strip()) <= 12 and int(c) > 0 for c in numbers):
                return None
            values["line"] = [int(c) for c in numbers]
        motion = h.index.get("motion")
        if motion is None:
            values["rapid"] = np.zeros(len(lines), dtype=bool)
        else:
            words = np.char.lower(np.char.strip(np.array(cells[motion::h.width])))
            known = np.isin(words, list(_MOTION))
            if not known.all():
                return None
            values["rapid"] = np.isin(words, [w for w, rapid in _MOTION.items() if rapid])
        return values


def read_csv(handle, source: str, scale: float, rows: Rows):
    """Read a CSV toolpath from an open text handle; lengths times ``scale`` (file unit to
    machine unit)."""
    lines = _content_lines(handle)
    first = next(lines, None)
    if first is None:
        raise ToolpathError(source, None, None, "empty toolpath: no header row and no data")
    header = _parse_header(source, *first)
    parser = _RowParser(source, header, rows.columns([*header.numeric, "rapid", "lines"],
                                                     {"rapid": "b", "lines": "q"}))
    while True:                  # blocks that end where the rows' chunks end
        block = list(itertools.islice(lines, min(BLOCK_LINES, rows.until_flush())))
        if not block:
            break
        parser.block(block)
        rows.rows_done(len(block))
    if not rows.count:
        raise ToolpathError(source, header.line, None, "empty toolpath: a header but no data rows")
    columns = rows.finish()
    positions = stacked(columns, "xyz", lambda v: v * scale)
    axes = euler = torsion = None
    if header.orient is _ORIENT_AXIS:
        axes = stacked(columns, _ORIENT_AXIS, unit_rows)
        if "torsion" in columns:
            torsion = converted(columns["torsion"], np.radians)
    else:
        euler = stacked(columns, _ORIENT_EULER, np.radians)
    feed = converted(columns["feed"], lambda v: v * scale) if "feed" in columns else store.full(rows.count, np.nan)
    return Toolpath(source, positions, axes, euler, torsion, feed,
                    converted(columns["rapid"], lambda v: v != 0, bool), columns["lines"])


def csv_columns(toolpath: Toolpath, scale: float = 1.0, partial: bool = False) -> tuple[list[str], np.ndarray]:
    """The numeric columns of a toolpath's CSV and their values (n, k), lengths divided by
    ``scale``: x, y, z, the tool axis or the ZYZ angles (deg), the torsion (deg) and the feed;
    those two where given on every row, or with ``partial`` where given on any (an empty cell
    where not: the reader takes it as none, and a feed as the one before)."""
    names, data = ["x", "y", "z"], [np.asarray(toolpath.positions, dtype=float) / scale]
    given = np.any if partial else np.all
    if toolpath.five_axis:
        names += ["i", "j", "k"]
        data.append(np.asarray(toolpath.axes, dtype=float))
        if toolpath.torsion is not None and given(np.isfinite(np.asarray(toolpath.torsion, dtype=float))):
            names.append("torsion")
            data.append(np.degrees(np.asarray(toolpath.torsion, dtype=float))[:, None])
    else:
        names += ["phi", "theta", "psi"]
        data.append(np.degrees(np.asarray(toolpath.euler, dtype=float)))
    feed = np.asarray(toolpath.feed, dtype=float)
    if partial or np.isfinite(feed).all():         # (a feed applies from its row on)
        names.append("feed")
        data.append(feed[:, None] / scale)
    return names, np.hstack(data)


def write_csv(path, toolpath: Toolpath) -> None:
    """A toolpath as a CSV file pmcam reads back (in the unit the toolpath is held in, the
    machine's): :func:`csv_columns` and ``motion``."""
    from pmcam.files.atomic import atomic_output
    columns, values = csv_columns(toolpath)
    with atomic_output(path) as handle:
        handle.write(",".join(columns + ["motion"]) + "\n")
        for row, r in zip(values, np.asarray(toolpath.rapid)):
            handle.write(",".join([f"{v:.12g}" for v in row] + ["rapid" if r else "cut"]) + "\n")
