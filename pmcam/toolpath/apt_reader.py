"""The APT CLDATA toolpath reader (docs/formats.md, "APT CLDATA").

``GOTO/x,y,z[,i,j,k]``, ``FEDRAT/f[,MMPM|IPM]``, ``RAPID``, ``MULTAX``, ``UNITS``, ``$$``
comments, ``$`` continuation lines and ``FINI``; other words are skipped with one warning
each. ``UNITS/MM|INCHES|CM`` sets the coordinate unit unless ``--units`` is given.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.errors import ToolpathError
from pmcam.machine.model import LENGTH_UNITS_M, Machine
from pmcam.toolpath.model import Toolpath, unit_scale
from pmcam.toolpath.rows import Rows, converted, stacked, usable, usable_feed

_FEED_UNITS_M = {"MMPM": 1e-3, "IPM": 0.0254}
_APT_UNITS = {"MM": "mm", "INCHES": "in", "INCH": "in", "CM": "cm", "FEET": None}


def _statements(handle, source: str):
    """(first line, text) of each statement, continuation lines joined, comments cut."""
    pending, pending_line = "", 0
    for lineno, raw in enumerate(handle, start=1):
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
            yield pending_line, pending + text
            pending = ""
        else:
            yield lineno, text
    if pending:
        raise ToolpathError(source, pending_line, None, "the file ends inside a continued statement")


def _goto_values(source, line, offset, args) -> list[float]:
    if len(args) not in (3, 6):
        raise ToolpathError(source, line, offset, f"GOTO takes 3 or 6 numbers (x, y, z[, i, j, k]), got {len(args)}")
    values = []
    col = offset
    for a in args:
        try:
            v = float(a)
        except ValueError:
            raise ToolpathError(source, line, col, f"{a!r} is not a number (GOTO)") from None
        problem = usable(v)
        if problem:
            raise ToolpathError(source, line, col, f"{a} {problem} (GOTO)")
        values.append(v)
        col += len(a) + 1
    return values


def _feed(source, line, offset, args) -> float:
    """A FEDRAT's feed: metres per minute when it names its unit, else minus the feed in
    the coordinate unit (resolved once the file's unit is known)."""
    number, unit = None, None
    for a in args:
        if a.upper() in _FEED_UNITS_M:
            unit = a.upper()
        else:
            try:
                number = float(a)
            except ValueError:
                raise ToolpathError(source, line, offset, f"{a!r} is not a feed (FEDRAT)") from None
    if number is None or number <= 0:
        raise ToolpathError(source, line, offset, "FEDRAT needs a positive feed")
    if usable_feed(number):
        raise ToolpathError(source, line, offset, f"FEDRAT/{number:g} {usable_feed(number)}")
    return number * _FEED_UNITS_M[unit] if unit else -number


class _State:
    """The modal state of an APT file as it is read."""

    def __init__(self):
        self.axis = (0.0, 0.0, 1.0)
        self.feed = math.nan
        self.rapid_next = False
        self.units = None
        self.skipped: dict[str, list[int]] = {}


def _statement(state: _State, parsed: dict, rows: Rows, source: str, line: int, text: str) -> bool:
    """Apply one statement; False at FINI."""
    word, _, rest = text.strip().partition("/")
    word = word.strip().upper()
    args = [a.strip() for a in rest.split(",")] if rest.strip() else []
    offset = text.find("/") + 2 if "/" in text else 1
    if word == "GOTO":
        values = _goto_values(source, line, offset, args)
        if len(values) == 6:
            norm = math.sqrt(values[3] ** 2 + values[4] ** 2 + values[5] ** 2)
            if norm < 1e-12:
                raise ToolpathError(source, line, offset, "zero tool axis (i, j, k = 0, 0, 0)")
            state.axis = (values[3] / norm, values[4] / norm, values[5] / norm)
        for name, value in zip("xyzijk", (*values[:3], *state.axis)):
            parsed[name].append(value)
        parsed["feed"].append(state.feed)
        parsed["rapid"].append(state.rapid_next)
        parsed["lines"].append(line)
        rows.row_done()
        state.rapid_next = False
    elif word == "FEDRAT":
        state.feed = _feed(source, line, offset, args)
    elif word == "RAPID":
        state.rapid_next = True
    elif word == "UNITS" and args:
        name = args[0].upper()
        if name not in _APT_UNITS or _APT_UNITS[name] is None:
            raise ToolpathError(source, line, offset, f"unsupported unit UNITS/{args[0]}")
        state.units = _APT_UNITS[name]
    elif word == "MULTAX":
        pass                                    # GOTO with 6 numbers carries the axis either way
    elif word == "FINI":
        return False
    else:
        state.skipped.setdefault(word or text.strip()[:20], []).append(line)
    return True


def read_apt(handle, source: str, machine: Machine, units: str | None, rows: Rows):
    """Read an APT CLDATA toolpath from an open text handle into the machine's unit."""
    state = _State()
    parsed = rows.columns(["x", "y", "z", "i", "j", "k", "feed", "rapid", "lines"], {"rapid": "b", "lines": "q"})
    for line, text in _statements(handle, source):
        if not _statement(state, parsed, rows, source, line, text):
            break
    if not rows.count:
        raise ToolpathError(source, None, None, "empty toolpath: no GOTO statements")
    warnings = tuple(
        f"{source}:{at[0]}: skipped APT word {w}" + (f" (and {len(at) - 1} more, lines {at[1]}..{at[-1]})"
                                                    if len(at) > 1 else "")
        for w, at in state.skipped.items())
    if units is not None and state.units is not None and units != state.units:
        warnings += (f"{source}: the file says UNITS in {state.units}, --units {units} given: "
                     f"using {units}",)
    scale = unit_scale(units or state.units, machine)
    metres_to_machine = 1.0 / LENGTH_UNITS_M[machine.length_unit]
    columns = rows.finish()
    # negative: a feed in the coordinate unit; positive: metres per minute (MMPM, IPM)
    feeds = converted(columns["feed"], lambda f: np.where(f < 0, -f * scale, f * metres_to_machine))
    return Toolpath(source, stacked(columns, "xyz", lambda v: v * scale), stacked(columns, "ijk"), None,
                    None, feeds, converted(columns["rapid"], lambda v: v != 0, bool), columns["lines"], warnings,
                    units or state.units or machine.length_unit, "apt")
