"""Rotary-axis angles to tool axes: the kinematics of the five-axis machine a program was
posted for (``--source-kinematics``).

Under tool-centre-point control a program's X Y Z are the tool tip in the workpiece frame and
its rotary words (``A``, ``B``, ``C``, degrees) give only the tool axis. With the rotary axes
taken as met walking the machine's chain from the workpiece to the tool (table axes first, the
one nearest the part first; then head axes, the base side first), each with its direction
``u_i`` at zero angles and its sign ``s_i`` (+1: a positive angle turns the tool right-handed
about +u_i as seen from the workpiece, the ISO convention; -1: a reversed axis), the tool axis
in the workpiece frame is

    t = R(u_1, s_1 q_1) R(u_2, s_2 q_2) t_0

with ``t_0`` the tool direction at zero angles (+z), R(u, q) the active right-handed rotation.
Pivots and offsets drop out of t. Checked against LinuxCNC's own kinematics (trtfuncs.c:
xyzac-trt's t = (sin A sin C, -k sin A cos C, cos A), xyzbc-trt's (k sin B cos C, sin B sin C,
cos B), k = +1 with ``conventional-directions``, -1 by default).

A machine file of one's own is TOML (``load_source_kinematics``)::

    name = "my-mill"                         # for messages
    tcp_on = ["M428"]                        # words a site uses to switch TCP control on and off,
    tcp_off = ["M429"]                       # beside each dialect's own (TRAORI, M128, G43.4, ...)
    tool = [0.0, 0.0, 1.0]                   # t_0
    [[axes]]                                 # in chain order, workpiece side first
    letter = "C"
    direction = [0.0, 0.0, 1.0]
    sign = -1
    [[axes]]
    letter = "A"
    direction = [1.0, 0.0, 0.0]
    sign = -1

Shapes: angles (n, k) degrees for the k axes in chain order, axes (n, 3) unit vectors.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmcam.errors import InputError

_X, _Y, _Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class RotaryAxis:
    letter: str                     # "A", "B" or "C": the program's word
    direction: tuple                # (3,) unit vector, the axis at zero angles
    sign: float = 1.0               # +1 ISO, -1 reversed


@dataclass(frozen=True)
class SourceKinematics:
    """The rotary axes of the machine a program was posted for (module docstring)."""
    name: str
    axes: tuple                     # RotaryAxis, in chain order from the workpiece
    tool: tuple = _Z                # t_0
    tcp_on: tuple = ()              # site words switching TCP control on (M428) and off (M429)
    tcp_off: tuple = ()

    @property
    def letters(self) -> str:
        return "".join(a.letter for a in self.axes)

    def tool_axes(self, angles_deg) -> np.ndarray:
        """(n, 3) tool axes in the workpiece frame for (n, k) angles in chain order (deg)."""
        q = np.radians(np.atleast_2d(np.asarray(angles_deg, dtype=float)))
        t = np.broadcast_to(np.asarray(self.tool, dtype=float), (len(q), 3)).copy()
        for index in range(len(self.axes) - 1, -1, -1):        # the axis nearest the tool first
            axis = self.axes[index]
            t = _rotate(np.asarray(axis.direction, dtype=float), axis.sign * q[:, index], t)
        return t


    def tool_axis(self, angles_deg) -> tuple:
        """The tool axis (3,) for one state's angles (k,) in chain order (deg): :meth:`tool_axes`
        of one row, in plain floats (a reader asks one block at a time)."""
        x, y, z = self.tool
        for axis, q in zip(reversed(self.axes), reversed(list(angles_deg))):
            (ux, uy, uz), angle = axis.direction, math.radians(axis.sign * q)
            c, s = math.cos(angle), math.sin(angle)
            dot = (x * ux + y * uy + z * uz) * (1 - c)
            x, y, z = (x * c + (uy * z - uz * y) * s + ux * dot, y * c + (uz * x - ux * z) * s + uy * dot,
                       z * c + (ux * y - uy * x) * s + uz * dot)
        return (x, y, z)


def _rotate(u: np.ndarray, angle: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: each row of v (n, 3) turned by angle (n,) rad about the unit axis u (3,)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(u, v) * s + np.outer(v @ u, u) * (1 - c)


def _preset(name, *axes, tcp_on=(), tcp_off=()):
    return name, SourceKinematics(name, tuple(RotaryAxis(letter, direction, sign) for letter, direction, sign in axes),
                                  tcp_on=tcp_on, tcp_off=tcp_off)


_LINUXCNC = dict(tcp_on=("M428",), tcp_off=("M429",))
#: Machines by name: LinuxCNC's kinematics as its code defines them (the default
#: ``conventional-directions`` 0 reverses both rotary axes), and ISO-signed machines of each
#: layout (with ISO signs, a head-head, a table-table and a head-table machine with C as the
#: rotary axis share one formula: their chain order is C then the tilt axis).
PRESETS = dict([
    _preset("linuxcnc-xyzac-trt", ("C", _Z, -1.0), ("A", _X, -1.0), **_LINUXCNC),
    _preset("linuxcnc-xyzac-trt-conventional", ("C", _Z, 1.0), ("A", _X, 1.0), **_LINUXCNC),
    _preset("linuxcnc-xyzbc-trt", ("C", _Z, -1.0), ("B", _Y, -1.0), **_LINUXCNC),
    _preset("linuxcnc-xyzbc-trt-conventional", ("C", _Z, 1.0), ("B", _Y, 1.0), **_LINUXCNC),
    _preset("linuxcnc-xyzab-tdr", ("A", _X, 1.0), ("B", _Y, 1.0), **_LINUXCNC),
    _preset("linuxcnc-5axiskins", ("C", _Z, 1.0), ("B", _Y, -1.0), **_LINUXCNC),
    _preset("table-table-ac", ("C", _Z, 1.0), ("A", _X, 1.0)),
    _preset("table-table-bc", ("C", _Z, 1.0), ("B", _Y, 1.0)),
    _preset("head-table-ac", ("C", _Z, 1.0), ("A", _X, 1.0)),
    _preset("head-table-bc", ("C", _Z, 1.0), ("B", _Y, 1.0)),
    _preset("head-head-ca", ("C", _Z, 1.0), ("A", _X, 1.0)),
    _preset("head-head-cb", ("C", _Z, 1.0), ("B", _Y, 1.0)),
    _preset("head-head-ba", ("B", _Y, 1.0), ("A", _X, 1.0)),
])


def load_source_kinematics(name_or_path: str) -> SourceKinematics:
    """A preset by name (:data:`PRESETS`) or a TOML file of one's own (module docstring);
    an :class:`InputError` naming the file and the key where it is not usable."""
    if name_or_path in PRESETS:
        return PRESETS[name_or_path]
    path = Path(name_or_path)
    if not path.is_file():
        raise InputError(f"{name_or_path}: no such source kinematics (a TOML file, or one of "
                         f"{', '.join(PRESETS)})")
    try:
        tree = tomllib.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not a TOML file of UTF-8 text: {exc}") from None
    return _from_tree(tree, str(path))


def _from_tree(tree: dict, source: str) -> SourceKinematics:
    def fail(key, problem):
        raise InputError(f"{source}: {key}: {problem}")
    known = {"name", "tcp_on", "tcp_off", "tool", "axes"}
    for key in tree:
        if key not in known:
            fail(key, f"unknown key (known: {', '.join(sorted(known))})")
    axes = tree.get("axes")
    if not isinstance(axes, list) or not 1 <= len(axes) <= 3:
        fail("axes", "give one to three [[axes]] tables, in chain order from the workpiece")
    parsed, letters = [], set()
    for n, entry in enumerate(axes, start=1):
        key = f"axes[{n}]"
        if not isinstance(entry, dict) or set(entry) - {"letter", "direction", "sign"}:
            fail(key, "expected a table of letter, direction and sign")
        letter = entry.get("letter")
        if letter not in ("A", "B", "C") or letter in letters:
            fail(f"{key}.letter", f"expected A, B or C, once each, got {letter!r}")
        letters.add(letter)
        direction = _unit(entry.get("direction", {"A": _X, "B": _Y, "C": _Z}[letter]), f"{key}.direction", fail)
        sign = entry.get("sign", 1)
        if sign not in (1, -1):
            fail(f"{key}.sign", f"expected 1 (ISO) or -1 (reversed), got {sign!r}")
        parsed.append(RotaryAxis(letter, direction, float(sign)))
    words = []
    for key in ("tcp_on", "tcp_off"):
        value = tree.get(key, [])
        if not isinstance(value, list) or not all(isinstance(w, str) and w.strip() for w in value):
            fail(key, "expected a list of words such as [\"M428\"]")
        words.append(tuple(w.strip().upper() for w in value))
    name = tree.get("name", Path(source).stem)
    if not isinstance(name, str):
        fail("name", "expected a string")
    return SourceKinematics(name, tuple(parsed), _unit(tree.get("tool", _Z), "tool", fail), *words)


def _unit(value, key, fail) -> tuple:
    if (not isinstance(value, list | tuple) or len(value) != 3
            or not all(isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in value)):
        fail(key, f"expected three finite numbers, got {value!r}")
    norm = math.sqrt(sum(float(c) ** 2 for c in value))
    if not 1e-9 < norm < 1e9:
        fail(key, f"expected a non-zero vector, got {value!r}")
    return tuple(float(c) / norm for c in value)
