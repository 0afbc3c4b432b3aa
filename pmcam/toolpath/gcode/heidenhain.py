"""What is Heidenhain's own in a program (plain-language dialect, ``BEGIN PGM name MM``):

- ``CC`` (the circle centre), ``C .. DR±`` and ``CR .. R± DR±`` arcs (:func:`circle`);
- ``L X+.. Y+.. Z+.. [A/B/C..] F.. M..`` and ``LN .. TX TY TZ`` (a tool vector, with ``NX NY NZ``
  read and ignored); ``FMAX`` a rapid for its block; ``IX IY IZ`` incremental; values may be
  Q parameters (``X+Q1``); ``M128``/``M129`` and ``FUNCTION TCPM``/``FUNCTION RESET TCPM`` switch
  TCP control; ``M91``/``M92`` blocks are machine coordinates (no row);
- ``Q1 = ..`` and ``FN 0:`` .. ``FN 5:`` (:mod:`pmcam.toolpath.gcode.macros`);
- ``CYCL DEF 7`` (datum shift), ``CYCL DEF 19`` (working plane, spatial angles), ``PLANE SPATIAL``,
  ``PLANE EULER``, ``PLANE VECTOR``, ``PLANE RESET`` (:mod:`pmcam.toolpath.gcode.frames`);
- ``CYCL DEF 200`` (drilling, its Q parameters) run by ``CYCL CALL`` or an ``M99`` block;
  ``CYCL DEF 247`` (datum setting: the workpiece frame), ``32`` (tolerance) and ``9`` (dwell)
  are skipped; another cycle is refused by number.
"""

from __future__ import annotations

import re

import numpy as np

from pmcam.toolpath.gcode import moves
from pmcam.toolpath.gcode.cycles import Drill
from pmcam.toolpath.gcode.frames import from_vectors, heidenhain_euler, heidenhain_spatial
from pmcam.toolpath.gcode.macros import expand_q, heidenhain_assignment
from pmcam.toolpath.gcode.words import LineWords, strip_comments, tokens

_NUMBERED = r"^\s*(?:\d+\s+)?"
_CYCL_DEF = re.compile(_NUMBERED + r"CYCL\s+DEF\s+(?P<n>\d+)(?:\.(?P<sub>\d+))?(?P<rest>.*)$", re.IGNORECASE)
_CYCL_CALL = re.compile(_NUMBERED + r"CYCL\s+CALL\b(?P<rest>.*)$", re.IGNORECASE)
_PLANE = re.compile(_NUMBERED + r"PLANE\s+(?P<kind>\w+)(?P<rest>.*)$", re.IGNORECASE)
_FUNCTION = re.compile(_NUMBERED + r"FUNCTION\s+(?P<what>RESET\s+TCPM|TCPM|MODE)\b(?P<rest>.*)$", re.IGNORECASE)
_MOVE = re.compile(_NUMBERED + r"LN?\b", re.IGNORECASE)
#: how every block :func:`block` does begins: a line that begins otherwise is none of them
_BLOCK_START = re.compile(_NUMBERED + r"(?:FN\s*\d|Q[LR]?\d+\s*=|CYCL\b|PLANE\b|FUNCTION\b)", re.IGNORECASE)
#: a circle block: the keyword and a space (``C X+45 DR+``), never a rotary word (``C-6.898``)
_CIRCLE = re.compile(_NUMBERED + r"(?P<kind>CC|CR|C)(?=\s|$)", re.IGNORECASE)
_VALUE = re.compile(r"\b(?P<name>[A-Z]+)\s*(?P<v>[+-]?\s*(?:\d+\.?\d*|\.\d+))", re.IGNORECASE)
_SKIPPED = {"247": "CYCL DEF 247", "32": "CYCL DEF 32", "9": "CYCL DEF 9"}


def _uncommented(text: str) -> str:
    return text.split(";", 1)[0].rstrip().rstrip("~").rstrip()


def _values(reader, lineno, text: str) -> dict:
    text = expand_q(reader.source, lineno, text, reader.variables)
    return {m.group("name").upper(): float(m.group("v").replace(" ", "")) for m in _VALUE.finditer(text)}


def block(reader, lineno, raw: str) -> bool:
    """A Heidenhain block done (module docstring); False where the line is none of these."""
    if not _BLOCK_START.match(raw):
        return False
    text = _uncommented(raw)
    if heidenhain_assignment(reader.source, lineno, text, reader.variables):
        return True
    if m := _CYCL_DEF.match(text):
        cycle_definition(reader, lineno, m)
        return True
    if m := _CYCL_CALL.match(text):
        rest = m.group("rest").strip().upper()
        if rest.startswith(("PAT", "POS")):
            reader.fail(lineno, m.start("rest") + 1, f"CYCL CALL {rest.split()[0]} is not understood by pmcam")
        call_cycle(reader, lineno)
        return True
    if m := _PLANE.match(text):
        plane(reader, lineno, m)
        return True
    if m := _FUNCTION.match(text):
        what = " ".join(m.group("what").upper().split())
        if what == "MODE":
            reader.skip(lineno, "FUNCTION MODE")
        elif "AXIS SPAT" in m.group("rest").upper():
            reader.fail(lineno, m.start("rest") + 1, "FUNCTION TCPM .. AXIS SPAT (spatial angles for the rotary "
                                                     "words) is not understood by pmcam: post AXIS POS")
        else:
            reader.state.tcp = what == "TCPM" and "RESET" not in m.group("rest").upper()
        return True
    return False


def cycle_definition(reader, lineno, m) -> None:
    n, sub, rest = m.group("n"), m.group("sub"), m.group("rest")
    st, col = reader.state, m.group(0).upper().index("CYCL") + 1
    if n in _SKIPPED:
        reader.skip(lineno, _SKIPPED[n])
    elif n == "200":
        st.heidenhain_cycle = "200"
    elif n == "7":
        if sub not in (None, "0") and "#" in rest:
            reader.fail(lineno, col, "CYCL DEF 7 from a datum table (#) is not understood by pmcam")
        values = _values(reader, lineno, rest)
        frame = reader.m.frame.copy()
        for axis, v in values.items():
            if axis in ("X", "Y", "Z"):
                frame.shift[("X", "Y", "Z").index(axis)] = v
        reader.m.set_frame(frame)
    elif n == "19":
        if sub in (None, "0"):
            return
        values = _values(reader, lineno, rest)
        _tilt(reader, heidenhain_spatial(values.get("A", 0.0), values.get("B", 0.0), values.get("C", 0.0)))
    else:
        reader.fail(lineno, col, f"CYCL DEF {n} (a cycle pmcam does not expand) is not understood by pmcam")


def _tilt(reader, rotation) -> None:
    frame = reader.m.frame.copy()
    frame.set_tilt(rotation)
    reader.m.set_plane(frame)


def plane(reader, lineno, m) -> None:
    kind, col = m.group("kind").upper(), m.start("kind") + 1
    v = _values(reader, lineno, m.group("rest"))
    if kind == "RESET":
        return _tilt(reader, np.eye(3))
    if kind == "SPATIAL":
        return _tilt(reader, heidenhain_spatial(v.get("SPA", 0.0), v.get("SPB", 0.0), v.get("SPC", 0.0)))
    if kind == "EULER":
        return _tilt(reader, heidenhain_euler(v.get("EULPR", 0.0), v.get("EULNU", 0.0), v.get("EULROT", 0.0)))
    if kind == "VECTOR":
        rotation = from_vectors([v.get(k, 0.0) for k in ("BX", "BY", "BZ")], [v.get(k, 0.0) for k in ("NX", "NY", "NZ")])
        if rotation is None:
            reader.fail(lineno, col, "PLANE VECTOR with a zero normal, or a base vector along it")
        return _tilt(reader, rotation)
    reader.fail(lineno, col, f"PLANE {kind} is not understood by pmcam (it reads SPATIAL, EULER, VECTOR, RESET)")


def call_cycle(reader, lineno) -> None:
    """The cycle last defined (CYCL DEF 200) at the tool's position."""
    from pmcam.toolpath.gcode.sinumerik import run_cycle
    st = reader.state
    if st.heidenhain_cycle != "200":
        reader.fail(lineno, 1, "CYCL CALL without a drilling cycle defined (CYCL DEF 200)")
    q = {k: reader.variables.get(k, True) for k in ("Q200", "Q201", "Q202", "Q203", "Q204", "Q206")}
    if q["Q206"] > 0:
        reader.m.feed = q["Q206"]
    r = q["Q203"] + q["Q200"]
    run_cycle(reader, lineno, Drill(r, q["Q203"] + q["Q201"], q["Q203"] + max(q["Q200"], q["Q204"]),
                                    peck=q["Q202"] or None, rapid_gap=q["Q200"], start=q["Q203"]))


def is_move(text: str, dialect: str) -> bool:
    """An L or LN block, or in a Heidenhain program a circle block."""
    return _MOVE.match(text) is not None or (dialect == "heidenhain" and _CIRCLE.match(text) is not None)


def circle(reader, lineno, text: str, kind: str) -> None:
    """A circle block: ``CC`` with X and Y (the circle centre: modal; IX, IY from the position;
    alone, the position), ``C`` with X, Y and DR (an arc around it to X Y), ``CR`` with X, Y, R
    and DR (an arc by its radius, R < 0 for more than half a circle); DR+ counter-clockwise, in
    the XY plane (tool axis Z)."""
    text = re.sub(r"\bDR\s*([+-])", lambda g: "DR" + g.group(1) + "1", text, flags=re.IGNORECASE)
    toks = tokens(reader.source, lineno, text)
    st, m, col = reader.state, reader.m, toks[0].col
    w = LineWords(list(m.position))
    direction = radius = None
    for t in toks[1:]:
        if t.kind == "word" and t.name in ("X", "Y", "Z", "IX", "IY", "IZ"):
            reader.coordinate(lineno, t, "XYZ".index(t.name[-1]), w, t.name.startswith("I"))
        elif t.kind == "word" and t.name == "DR" and kind != "CC":
            direction = float(t.text)
        elif t.kind == "word" and t.name == "R" and kind == "CR":
            radius = reader.value(lineno, t)
        elif t.kind == "word" and t.name == "F" and kind != "CC":
            reader.set_feed(lineno, t, w)
        elif t.kind == "word" and t.name == "M":
            reader.m_word(lineno, t, w)
        else:
            reader.fail(lineno, t.col, f"{t.name}{t.text} is not understood in a Heidenhain {kind} block")
    if kind == "CC":
        centre = tuple(w.target[i] if i in w.given else m.position[i] for i in (0, 1))
        if any(v != v for v in centre):
            reader.fail(lineno, col, "CC before the X and Y positions are known")
        st.circle_centre = centre
        return
    if direction is None:
        reader.fail(lineno, col, f"{kind} needs its direction, DR+ or DR-")
    if kind == "C" and st.circle_centre is None:
        reader.fail(lineno, col, "C before a circle centre (CC)")
    if any(v != v for v in m.position):
        reader.fail(lineno, col, f"{kind} before the X, Y and Z positions are known")
    centre = [st.circle_centre[0], st.circle_centre[1], None] if kind == "C" else [None] * 3
    points = m.arc_points(reader.source, lineno, col, w.target, "17", direction < 0, centre, radius,
                          reader.options.tolerance / reader.file_scale(), True)
    m.follow(lineno, points, w.target)


def move(reader, lineno, raw: str) -> None:
    """An ``L`` or ``LN`` block, or a circle (module docstring)."""
    text = strip_comments(reader.source, lineno, expand_q(reader.source, lineno, _uncommented(raw), reader.variables))
    if reader.dialect == "heidenhain" and (c := _CIRCLE.match(text)):
        return circle(reader, lineno, text, c.group("kind").upper())
    toks = tokens(reader.source, lineno, text)
    st, kind = reader.state, toks[0].name
    w = LineWords(list(reader.m.position))
    vector, rapid = None, False
    if kind == "LN":
        reader.vector_dialect(lineno, toks[0].col, "heidenhain", "LN")
    for t in toks[1:]:
        name = t.name
        if t.kind == "word" and name in ("X", "Y", "Z", "IX", "IY", "IZ"):
            reader.coordinate(lineno, t, "XYZ".index(name[-1]), w, name.startswith("I"))
            w.moved = True
        elif t.kind == "word" and name in ("TX", "TY", "TZ"):
            if kind != "LN":
                reader.fail(lineno, t.col, f"{name} (a tool vector) goes with LN, not L")
            vector = vector or [0.0, 0.0, 0.0]
            vector["XYZ".index(name[-1])] = reader.value(lineno, t)
        elif t.kind == "word" and name in ("NX", "NY", "NZ"):
            reader.value(lineno, t)
        elif t.kind == "word" and name == "F":
            reader.set_feed(lineno, t, w)
        elif t.kind == "ident" and name == "FMAX":
            rapid = True
        elif t.kind == "word" and name == "M":
            reader.m_word(lineno, t, w)
        elif t.kind == "word" and name == "R" and float(t.text) == 0:
            pass                                      # R0: no radius compensation
        elif t.kind == "word" and name == "LA":
            pass                                      # M120 LA..: radius compensation's look-ahead
        elif t.kind == "word" and name in ("A", "B", "C"):
            reader.rotary_word(lineno, t, w)
        elif t.kind == "ident" or len(name) > 1:
            reader.keyword(lineno, t, w)
        else:
            reader.fail(lineno, t.col, f"{name}{t.text} is not understood in a Heidenhain {kind} block")
    if vector is not None:
        reader.set_axis(lineno, toks[0].col, vector)
        w.moved = True
    st.motion = "0" if rapid else "1"
    if w.reference:
        return
    if w.rotary:
        moves.rotary_move(reader, lineno, toks[0].col, w)
    elif w.moved:
        moves.move(reader, lineno, toks[0].col, w)
    if "M99" in w.words:
        call_cycle(reader, lineno)
