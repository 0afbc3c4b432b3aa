"""What is Sinumerik's own in a program (the ISO words are the reader's):

- ``DEF REAL _A, _B=2`` (and ``INT``, ``BOOL``) declare numeric variables; ``R1=5``,
  ``_X_HOME=0`` set them; ``X=R1*2``, ``Z=_Z_HOME`` read them (``DEF STRING`` and the other
  types are skipped: no position uses them);
- ``X=IC(5)`` incremental and ``X=AC(5)`` absolute for one word; ``C=DC(90)``, ``ACP``, ``ACN``
  (a rotary axis's way round) read as the angle;
- frames: ``TRANS``, ``ATRANS``, ``ROT``, ``AROT`` (:mod:`pmcam.toolpath.gcode.frames`), and
  ``CYCLE800`` (its arguments ``_FR, _TC, _ST, _MODE, _X0, _Y0, _Z0, _A, _B, _C, _X1, _Y1, _Z1``);
- drilling: ``CYCLE81``, ``CYCLE82``, ``CYCLE83`` at the tool's position, or with ``MCALL`` at
  every position after (a bare ``MCALL`` ends it) (:mod:`pmcam.toolpath.gcode.cycles`);
- ``CYCLE832`` (the path-following tolerance) and ``MSG( )`` are skipped; another cycle is
  refused by name. ``SUPA`` (machine coordinates) makes its line no row.
"""

from __future__ import annotations

import math
import re

import numpy as np

from pmcam.toolpath.gcode.cycles import Drill
from pmcam.toolpath.gcode.expressions import evaluate
from pmcam.toolpath.gcode.frames import cycle800_rotation, rpy

FRAME_WORDS = {"TRANS", "ATRANS", "ROT", "AROT"}
_DEF = re.compile(r"^\s*(?:N\d+\s*)?DEF\s+(?P<type>REAL|INT|BOOL|CHAR|STRING\s*\[\s*\d+\s*\]|AXIS|FRAME)\s+(?P<rest>.*)$",
                  re.IGNORECASE)
_CALL = re.compile(r"(?P<mcall>\bMCALL\s+)?\b(?P<name>CYCLE\d+|MSG)\s*\(", re.IGNORECASE)
_SKIPPED_CYCLES = {"CYCLE832", "MSG"}
_TRAORI_NUMBER = re.compile(r"\b(TRAORI|TRAFOOF)\s*\([^)]*\)", re.IGNORECASE)
_MCALL = re.compile(r"\bMCALL\b", re.IGNORECASE)
_WRAPPERS = re.compile(r"^\s*(?P<f>IC|AC|DC|ACP|ACN)\s*\((?P<v>.*)\)\s*$", re.IGNORECASE)


def _split_args(text: str) -> list[str]:
    """Top-level comma-separated arguments."""
    out, depth, cur = [], 0, []
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    out.append("".join(cur))
    return out


def _closing(text: str, start: int) -> int:
    depth = 0
    for j in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[j], 0)
        if depth == 0:
            return j
    return -1


def pre_line(reader, lineno, text: str) -> str:
    """A line's declarations, cycle calls and MCALL done; the rest of its text returned."""
    d = _DEF.match(text)
    if d:
        kind = d.group("type").upper()
        if kind in ("REAL", "INT", "BOOL"):
            declare(reader, lineno, d.group("rest"), d.start("rest") + 1)
        else:
            reader.skip(lineno, f"DEF {kind.split('[')[0].strip()}")
        return ""
    if "(" in text:                                   # (a cycle call or TRAORI(1) needs one)
        text = _TRAORI_NUMBER.sub(lambda m: m.group(1).ljust(len(m.group(0))), text)   # TRAORI(1): as TRAORI
    while "(" in text and (m := _CALL.search(text)):
        close = _closing(text, m.end() - 1)
        if close < 0:
            reader.fail(lineno, m.end(), f"{m.group('name')}( is not closed on its line")
        name = m.group("name").upper()
        args = _split_args(text[m.end():close])
        text = text[:m.start()] + " " * (close + 1 - m.start()) + text[close + 1:]
        call(reader, lineno, m.start("name") + 1, name, args, m.start("mcall") + 1 if m.group("mcall") else None)
    bare = _MCALL.search(text) if "MCALL" in text.upper() else None
    if bare:
        reader.state.modal_cycle = None
        text = text[:bare.start()] + " " * 5 + text[bare.end():]
    return text


def declare(reader, lineno, rest: str, col: int) -> None:
    for item in _split_args(rest):
        name, _, value = item.partition("=")
        name = name.strip().upper()
        if not re.fullmatch(r"[A-Z_][A-Z0-9_]*", name):
            reader.fail(lineno, col, f"DEF: {name!r} is not a variable name")
        reader.variables.set(name, evaluate(reader.source, lineno, value, col, reader.variables) if value.strip() else 0.0)


def _numbers(reader, lineno, col, args) -> list:
    out = []
    for a in args:
        a = a.strip()
        out.append(None if not a or a.startswith('"') else evaluate(reader.source, lineno, a, col, reader.variables))
    return out


def call(reader, lineno, col, name, args, mcall_col) -> None:
    if name in _SKIPPED_CYCLES:
        reader.skip(lineno, name)
        return
    if name == "CYCLE800":
        return cycle800(reader, lineno, col, _numbers(reader, lineno, col, args))
    if name not in ("CYCLE81", "CYCLE82", "CYCLE83"):
        reader.fail(lineno, col, f"{name} (a cycle) is not understood by pmcam")
    cycle = drilling(reader, lineno, col, name, _numbers(reader, lineno, col, args))
    if mcall_col is not None:
        reader.state.modal_cycle = cycle
    else:
        run_cycle(reader, lineno, cycle)


def drilling(reader, lineno, col, name, v) -> Drill:
    """CYCLE81/82/83's moves (:mod:`pmcam.toolpath.gcode.cycles`)."""
    v = v + [None] * (12 - len(v))
    rtp, rfp, sdis, dp, dpr = v[:5]
    if rtp is None or rfp is None or (dp is None and not dpr):
        reader.fail(lineno, col, f"{name} needs RTP, RFP and DP or DPR")
    r = rfp + abs(sdis or 0.0)
    bottom = rfp - abs(dpr) if dpr else dp
    if name != "CYCLE83":
        return Drill(r, bottom, rtp)
    fdep, fdpr, dam, vari = v[5], v[6], v[7] or 0.0, v[11] or 0
    first = fdep if fdep is not None else (rfp - abs(fdpr) if fdpr else None)
    mm = reader.from_mm(1.0)
    return Drill(r, bottom, rtp, peck=None if first is None else r - first, full_retract=vari == 1,
                 chip_break=mm, rapid_gap=mm, degression=abs(dam))


def run_cycle(reader, lineno, cycle: Drill) -> None:
    m = reader.m
    if any(math.isnan(v) for v in m.position):
        reader.fail(lineno, 1, "a drilling cycle before the X, Y and Z positions are known")
    x, y, z = m.position
    if z < cycle.r:                          # below the clearance plane: up to it first
        m.line_to(lineno, [x, y, cycle.r], True)
        z = cycle.r
    for point, rapid in cycle.moves(x, y, z)[1:]:      # (the first is the move to x, y: made)
        m.line_to(lineno, list(point), rapid)


def cycle800(reader, lineno, col, v) -> None:
    v = v + [None] * (13 - len(v))
    numbers = [x or 0.0 for x in v[4:13]]
    frame = reader.m.frame.without_tilt()
    if not any(numbers):
        reader.m.set_frame(frame)
        return
    mode = int(v[3] or 0)
    rotation = cycle800_rotation(mode, *numbers[3:6])
    if rotation is None:
        reader.fail(lineno, col, f"CYCLE800 with _MODE {mode} (projected or direct angles) is not understood by "
                                 "pmcam: post axis by axis or solid angles")
    frame.set_tilt(np.eye(3), numbers[0:3])
    frame.add_tilt(rotation)
    frame.add_tilt(None, numbers[6:9])
    reader.m.set_frame(frame)
    reader.m.axis = frame.normal()


def frame(reader, lineno, toks) -> None:
    """TRANS, ATRANS, ROT, AROT with their X Y Z (module docstring)."""
    kind = toks[0].name
    values = {}
    for t in toks[1:]:
        if t.name in ("X", "Y", "Z") and t.kind in ("word", "assign"):
            values[t.name] = reader.value(lineno, t)
        elif t.kind == "word" and t.name == "N":
            continue
        else:
            reader.fail(lineno, t.col, f"{t.name}{'=' if t.kind == 'assign' else ''}{t.text} is not understood in "
                                       f"{kind}")
    xyz = [values.get(a, 0.0) for a in "XYZ"]
    f = reader.m.frame.copy()
    if kind == "TRANS":
        f.set_tilt(np.eye(3), xyz)
    elif kind == "ATRANS":
        f.add_tilt(None, xyz)
    elif kind == "ROT":
        f.set_tilt(rpy(*xyz))
    else:
        f.add_tilt(rpy(*xyz))
    reader.m.set_plane(f)


def assigned_value(reader, lineno, tok) -> float:
    """The value of ``NAME=expr`` (module docstring: IC, AC, DC, ACP, ACN read as their value)."""
    text = tok.text
    m = _WRAPPERS.match(text)
    if m:
        text = m.group("v")
    return evaluate(reader.source, lineno, text, tok.col + len(tok.name) + 1, reader.variables)


def assign_word(reader, lineno, t, w) -> None:
    """A Sinumerik ``NAME=value`` word."""
    st, name = reader.state, t.name
    if name in ("A3", "B3", "C3"):
        reader.vector_dialect(lineno, t.col, "sinumerik", name)
        if st.vector_mode != "sinumerik":
            reader.fail(lineno, t.col, f"{name}= (a tool vector) needs TRAORI on")
        w.vector = w.vector or [0.0, 0.0, 0.0]
        w.vector_col = w.vector_col or t.col
        w.vector["ABC".index(name[0])] = assigned_value(reader, lineno, t)
    elif name in ("X", "Y", "Z"):
        wrapper = _WRAPPERS.match(t.text)
        incremental = st.incremental if not wrapper else wrapper.group("f").upper() == "IC"
        reader.coordinate(lineno, t, "XYZ".index(name), w, incremental)
        w.moved = True
    elif name in ("A", "B", "C"):
        reader.rotary_word(lineno, t, w)
    elif name in ("I", "J", "K"):
        w.ijk[name] = t
    elif name == "F":
        reader.set_feed(lineno, t, w)
    elif name == "CR":
        w.radius, w.arc_words = assigned_value(reader, lineno, t), True
    elif name == "AR":
        reader.fail(lineno, t.col, "AR= (an arc by its angle) is not understood by pmcam")
    elif name in ("T", "D", "S", "H"):                # T="ENDMILL_1": a tool by its name, no move
        reader.skip(lineno, name)
    elif re.fullmatch(r"R\d+|_\w+", name) or name in reader.variables.values:
        reader.variables.set(name, assigned_value(reader, lineno, t))
    else:
        reader.fail(lineno, t.col, f"{name}={t.text} (a variable or an address pmcam does not know) "
                                   "is not understood by pmcam")
