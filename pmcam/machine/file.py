"""TOML trees as machine files use them: decoded, overlaid on defaults, their values
checked (numbers, vectors, angles in degrees) and written back. Every error names the
file and the key (:class:`pmcam.errors.MachineFileError`). Angles come back in rad."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np

from pmcam.errors import MachineFileError


def read_text(path) -> str:
    """A machine file's text; a :class:`MachineFileError` naming the line and column of a
    byte that is not UTF-8, or why the file cannot be read."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MachineFileError(path, "", f"cannot read machine file: {exc.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = len(data[data.rfind(b"\n", 0, exc.start) + 1:exc.start].decode("utf-8", "replace")) + 1
        raise MachineFileError(f"{path}:{line}:{col}", "", f"byte 0x{data[exc.start]:02x} is not UTF-8 text "
                                                           "(save the file as UTF-8)") from None


def load_toml(text: str, source: str) -> dict:
    """The TOML text of ``source`` decoded."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MachineFileError(source, "", f"not valid TOML: {exc}") from None
    except (ValueError, RecursionError) as exc:      # an integer of thousands of digits, nesting past the stack
        raise MachineFileError(source, "", f"not a usable TOML file: {str(exc).split(';')[0]}") from None


def merge(defaults: dict, override: dict, source: str, prefix: str) -> dict:
    """Overlay ``override`` on ``defaults``; a key unknown to ``defaults`` is an error."""
    merged = copy.deepcopy(defaults)
    for key, value in override.items():
        full = f"{prefix}{key}"
        if key not in defaults:
            known = ", ".join(sorted(defaults))
            raise MachineFileError(source, full, f"unknown key (known here: {known})")
        if isinstance(defaults[key], dict):
            if not isinstance(value, dict):
                raise MachineFileError(source, full, "expected a table")
            merged[key] = merge(defaults[key], value, source, prefix=f"{full}.")
        else:
            if isinstance(value, dict):
                raise MachineFileError(source, full, "expected a value, got a table")
            merged[key] = value
    return merged


def number(tree: dict, key: str, source: str, *, positive=False, nonnegative=False) -> float:
    """The finite number at ``key`` ("section.name" or "name")."""
    section, _, name = key.rpartition(".")
    value = tree[section][name] if section else tree[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MachineFileError(source, key, f"expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise MachineFileError(source, key, f"must be finite, got {value}")
    if positive and value <= 0:
        raise MachineFileError(source, key, f"must be positive, got {value:g}")
    if nonnegative and value < 0:
        raise MachineFileError(source, key, f"must not be negative, got {value:g}")
    return value


def vector(tree: dict, key: str, source: str, size: int, *, positive=False) -> np.ndarray:
    """The ``size`` finite numbers at ``key`` ("section.name"), a read-only array."""
    section, _, name = key.rpartition(".")
    value = tree[section][name]
    if not isinstance(value, list) or len(value) != size:
        raise MachineFileError(source, key, f"expected a list of {size} numbers, got {value!r}")
    out = np.empty(size)
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise MachineFileError(source, f"{key}[{i}]", f"expected a finite number, got {item!r}")
        if positive and item <= 0:
            raise MachineFileError(source, f"{key}[{i}]", f"must be positive, got {item:g}")
        out[i] = float(item)
    out.setflags(write=False)
    return out


def angle(tree, key, source, *, low=0.0, high=180.0) -> float:
    """The angle at ``key`` (deg in the file, within (low, high]) in rad."""
    value = number(tree, key, source)
    if not low < value <= high:
        raise MachineFileError(source, key, f"must be in ({low:g}, {high:g}] deg, got {value:g}")
    return math.radians(value)


def _dump_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_dump_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def dump_toml(tree: dict) -> str:
    """A tree of top-level values and tables as TOML text that :func:`load_toml` reads back."""
    lines = [f"{k} = {_dump_value(v)}" for k, v in tree.items() if not isinstance(v, dict)]
    for key, table in tree.items():
        if isinstance(table, dict):
            lines.append(f"\n[{key}]")
            lines.extend(f"{k} = {_dump_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"
