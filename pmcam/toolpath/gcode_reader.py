"""The ISO G-code toolpath reader (spec/interfaces.md, "G-code"), one tokenizer for the
dialects that post five-axis work with the tool axis as a vector:

- Sinumerik, ``TRAORI`` on: ``G1 X.. Y.. Z.. A3=.. B3=.. C3=.. F..`` (on a line that gives
  any of A3, B3, C3 the omitted ones are 0);
- Heidenhain: ``LN X+.. Y+.. Z+.. TX.. TY.. TZ.. F..`` (``NX NY NZ`` read and ignored),
  ``L`` lines, ``FMAX`` rapids, ``BEGIN PGM .. MM|INCH``;
- Fanuc tool centre point type 2: ``G43.5 H.. I.. J.. K..``, then ``G1 X.. Y.. Z.. I.. J.. K..``;
- plain ISO code: ``G0/G1 X Y Z F``, ``G2/G3`` arcs (I J K or R, in G17/G18/G19) with a
  fixed tool axis (``tool_axis``, default +z).

Tool vectors point from the tip toward the holder; their length is ignored. Common to
all: modal motion and coordinates, ``N`` line numbers, ``( .. )`` and ``;`` comments,
``G20/G21`` (Sinumerik ``G70/G71``, ``G700/G710``) inch/mm, ``G90/G91``, ``F`` per minute
(``G94``), ``M30``/``M2`` (Heidenhain ``END PGM``) end the program. Arcs become chords
whose sagitta stays within ``tolerance`` (machine unit). ``G0`` (``FMAX``) rows are
rapids. Cycles, macros, subprogram calls, variables, cutter compensation and rotary-axis
positions are refused naming file, line, column and the word; words that do not move the
machine (spindle, coolant, tool change, offsets) are skipped with one warning counting them.

Values are kept in the file's unit and scaled to the machine's at the end, as the CSV
and APT readers do; rows are 0-based, ``lines`` 1-based.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..errors import ToolpathError
from ..machine import Machine
from .model import Toolpath, unit_scale
from .rows import Rows, converted, stacked, usable, usable_feed

#: G-code dialects (``--format``); "gcode" reads any of them.
DIALECTS = ("gcode", "sinumerik", "heidenhain", "fanuc", "iso")

#: The largest angle one chord of an arc spans, deg, whatever the tolerance.
ARC_MAX_STEP_DEG = 10.0

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)"
_TOKEN = re.compile(
    rf"\s*(?:(?P<assign>[A-Z_][A-Z_]*\d*)\s*=\s*(?P<avalue>\S+?)(?=\s|$)"      # A3=0.5, R1=2
    rf"|(?P<word>[A-Z]+)\s*(?P<number>{_NUMBER})"                          # G43.5, TX+0.1
    rf"|(?P<ident>[A-Z_][A-Z0-9_]*)"                                      # TRAORI, LN, FMAX
    rf"|(?P<other>\S))", re.IGNORECASE)
_BLOCK_NUMBER = re.compile(r"\s*\d+(?=\s|$)")
#: Whole lines that do not move the machine (Heidenhain tool calls, blank forms, TCPM
#: switches, structure items), and the program's first and last line.
_SKIP_LINE = re.compile(r"\s*(?:\d+\s+)?(?P<what>TOOL\s+CALL|TOOL\s+DEF|BLK\s+FORM|FUNCTION\s+TCPM|"
                        r"FUNCTION\s+RESET\s+TCPM|\*)", re.IGNORECASE)
#: Heidenhain blocks refused whole (their arguments are no G-code words).
_REFUSED_START = re.compile(r"\s*(?:\d+\s+)?(?P<word>FN|CYCL|LBL|CALL|PLANE)\b", re.IGNORECASE)
_PROGRAM = re.compile(r"\s*(?:\d+\s+)?(?P<end>BEGIN|END)\s+PGM\b(?:\s+\S+)?(?:\s+(?P<unit>MM|INCH)\b)?",
                      re.IGNORECASE)

_SKIP_G = {"4", "40", "43", "49", "54", "55", "56", "57", "58", "59", "54.1", "61", "61.1", "64", "641", "642",
           "643", "644", "80", "98", "99", "17.1", "5.1", "8", "9", "60", "601", "602", "28", "30", "53",
           "500", "153", "15", "69", "50.1", "13.1", "40.1", "43.4", "15.1"}
_END_M = {"2", "30"}
_SKIP_M = {"0", "1", "3", "4", "5", "6", "7", "8", "9", "10", "11", "12", "13", "17", "18", "19", "126",
           "127", "128", "129", "140", "141", "144", "145", "148", "149"}
_SKIP_WORDS = set("STDH")             # spindle speed, tool, tool offsets
_SKIP_IDENTS = {"ORIWKS", "ORIMKS", "ORIVECT", "ORIAXES", "ORICONO", "ORIPLANE", "SOFT", "BRISK", "FFWON",
                "FFWOF", "CFTCP", "CFC", "CFIN", "COMPOF", "COMPCAD", "COMPCURV", "STOPRE", "SUPA", "MSG",
                "WORKPIECE", "UPATH", "SPATH", "DIAMOF", "STOP", "CYCLE832", "G642"}
_REFUSED_IDENTS = {
    "CYCL": "a Heidenhain cycle", "LBL": "a Heidenhain label (subprogram)", "FN": "a Heidenhain Q-parameter function",
    "IF": "program logic", "WHILE": "program logic", "FOR": "program logic", "REPEAT": "program logic",
    "GOTO": "a jump", "GOTOF": "a jump", "GOTOB": "a jump", "GOTOC": "a jump", "DEF": "a variable definition",
    "PROC": "a subprogram", "MCALL": "a modal subprogram call", "EXTCALL": "a subprogram call",
    "RL": "cutter radius compensation", "RR": "cutter radius compensation", "CC": "a Heidenhain circle centre",
    "C": "a Heidenhain circle", "CR": "a Heidenhain circle", "CT": "a Heidenhain circle", "CP": "a Heidenhain helix",
    "RND": "a Heidenhain rounding", "CHF": "a Heidenhain chamfer", "APPR": "a Heidenhain approach",
    "DEP": "a Heidenhain departure", "TRANS": "a frame shift", "ATRANS": "a frame shift", "ROT": "a frame rotation",
    "AROT": "a frame rotation", "SCALE": "a frame scaling", "MIRROR": "a frame mirror", "CIP": "a circle through a point",
    "POLY": "a polynomial", "BSPLINE": "a spline", "ASPLINE": "a spline",
    "CSPLINE": "a spline", "CALL": "a subprogram call", "PLANE": "a tilted working plane",
    "FAUTO": "a feed from the tool table", "AUTO": "a feed from the tool table"}
_REFUSED_G = {
    "41": "cutter radius compensation", "42": "cutter radius compensation", "41.2": "cutter radius compensation",
    "42.2": "cutter radius compensation", "73": "a canned cycle", "74": "a canned cycle", "76": "a canned cycle",
    "65": "a macro call", "66": "a macro call", "66.1": "a macro call", "67": "a macro call", "68": "a coordinate rotation",
    "68.2": "a tilted work plane", "51": "scaling", "51.1": "mirroring", "52": "a local coordinate shift",
    "92": "a position preset", "93": "inverse-time feed", "95": "feed per revolution", "16": "polar coordinates",
    "10": "data setting", "12.1": "polar interpolation", "7.1": "cylindrical interpolation", "5": "high-speed mode"}
_REFUSED_M = {"98": "a subprogram call", "99": "a subprogram return", "198": "a subprogram call"}
_ROTARY = set("ABCUVW")
_UNITS_G = {"20": "in", "70": "in", "700": "in", "21": "mm", "71": "mm", "710": "mm"}


@dataclass(frozen=True)
class _Token:
    kind: str            # "word", "assign" or "ident"
    name: str            # upper case
    text: str            # the number or assigned value as written
    col: int             # 1-based column


def _strip_comments(source, lineno, text: str) -> str:
    """The line with ( .. ) and ; comments blanked (columns kept)."""
    out, depth, opened = [], 0, 0
    for col, ch in enumerate(text):
        if depth == 0 and ch == ";":
            break
        if ch == "(":
            if depth == 0:
                opened = col
            depth += 1
            out.append(" ")
        elif ch == ")" and depth:
            depth -= 1
            out.append(" ")
        else:
            out.append(" " if depth else ch)
    if depth:
        raise ToolpathError(source, lineno, opened + 1, "a comment '(' is not closed on its line")
    return "".join(out)


def tokens(source: str, lineno: int, text: str) -> list[_Token]:
    """The words of one G-code line (comments cut, a leading block number dropped)."""
    text = _strip_comments(source, lineno, text)
    pos = 0
    m = _BLOCK_NUMBER.match(text)
    if m:
        pos = m.end()
    out = []
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:          # (only trailing blanks are left)
            break
        col = m.start() + len(m.group(0)) - len(m.group(0).lstrip()) + 1
        if m.group("assign"):
            out.append(_Token("assign", m.group("assign").upper(), m.group("avalue"), col))
        elif m.group("word"):
            out.append(_Token("word", m.group("word").upper(), m.group("number"), col))
        elif m.group("ident"):
            out.append(_Token("ident", m.group("ident").upper(), "", col))
        else:
            ch = m.group("other")
            what = {"#": "a macro variable (#)", "/": "a block-delete slash", "[": "an expression",
                    "=": "an assignment"}.get(ch, f"the character {ch!r}")
            raise ToolpathError(source, lineno, col, f"{what} is not understood by pmcam's G-code reader")
        pos = m.end()
    return out


def _code(text: str) -> str:
    """A G or M number as a code: G01 -> "1", G43.50 -> "43.5"."""
    value = float(text)
    return str(int(value)) if value == int(value) else repr(value)


def _number(source, lineno, tok: _Token) -> float:
    try:
        value = float(tok.text)
    except ValueError:
        raise ToolpathError(source, lineno, tok.col, f"{tok.name}={tok.text} is not a number") from None
    problem = usable(value)
    if problem:
        raise ToolpathError(source, lineno, tok.col, f"{tok.name}{tok.text} {problem}")
    return value


@dataclass
class _State:
    """The modal state of a G-code program as it is read (file units)."""
    axis: tuple
    position: list = field(default_factory=lambda: [math.nan] * 3)
    motion: str = "1"                     # "0", "1", "2", "3"
    plane: str = "17"
    incremental: bool = False
    feed: float = math.nan
    units: str | None = None
    vector_mode: str | None = None        # the dialect whose tool vectors are on, or None
    moved: bool = False
    skipped: dict = field(default_factory=dict)
    unknown_start: list = field(default_factory=list)


_PLANES = {"17": (0, 1, 2), "18": (2, 0, 1), "19": (1, 2, 0)}     # (u, v, normal) axis indices


def arc_points(start, end, centre, plane: str, clockwise: bool, tolerance: float, full: bool):
    """(m, 3) points of an arc after ``start`` up to ``end`` (exact), (3,) each: centre
    (3,) in the plane (its normal component ignored), the normal coordinate linear in the
    angle (a helix), the radius linear from start to end; chords with sagitta within
    ``tolerance`` and at most ARC_MAX_STEP_DEG each."""
    u, v, w = _PLANES[plane]
    r0 = math.hypot(start[u] - centre[u], start[v] - centre[v])
    r1 = math.hypot(end[u] - centre[u], end[v] - centre[v])
    a0 = math.atan2(start[v] - centre[v], start[u] - centre[u])
    a1 = math.atan2(end[v] - centre[v], end[u] - centre[u])
    sweep = (a0 - a1) % (2 * math.pi) if clockwise else (a1 - a0) % (2 * math.pi)
    if full and sweep < 1e-12:
        sweep = 2 * math.pi
    sweep = -sweep if clockwise else sweep
    r = max(r0, r1)
    step = math.radians(ARC_MAX_STEP_DEG)
    if tolerance < r:
        step = min(step, 2 * math.acos(1 - tolerance / r))
    m = max(1, math.ceil(abs(sweep) / step - 1e-12))
    f = np.arange(1, m + 1) / m
    radius = r0 + (r1 - r0) * f
    out = np.empty((m, 3))
    out[:, u] = centre[u] + radius * np.cos(a0 + sweep * f)
    out[:, v] = centre[v] + radius * np.sin(a0 + sweep * f)
    out[:, w] = start[w] + (end[w] - start[w]) * f
    out[-1] = end
    return out


def radius_centre(source, lineno, col, start, end, plane: str, clockwise: bool, radius: float):
    """The centre (3,) of an arc given by its radius (R > 0: at most a half circle,
    R < 0: more), in the plane."""
    u, v, _ = _PLANES[plane]
    du, dv = end[u] - start[u], end[v] - start[v]
    chord = math.hypot(du, dv)
    if chord < 1e-12:
        raise ToolpathError(source, lineno, col, "an arc given by R cannot be a full circle: give I, J, K")
    if chord > 2 * abs(radius) * (1 + 1e-9):
        raise ToolpathError(source, lineno, col, f"R{radius:g} is shorter than half the chord ({chord / 2:.6g})")
    h = math.sqrt(max(radius * radius - chord * chord / 4, 0.0))
    # to the left of the chord for a counter-clockwise arc of at most 180 deg
    side = (1 if not clockwise else -1) * (1 if radius > 0 else -1)
    centre = list(start)
    centre[u] = start[u] + du / 2 - side * h * dv / chord
    centre[v] = start[v] + dv / 2 + side * h * du / chord
    return centre


class _Reader:
    """Interprets one G-code line after another into rows (module docstring)."""

    def __init__(self, source: str, rows: Rows, dialect: str, tool_axis, tolerance: float, machine: Machine,
                 units: str | None):
        self.source, self.rows, self.only = source, rows, dialect
        norm = math.sqrt(sum(float(c) ** 2 for c in tool_axis))
        if not norm > 1e-12:
            raise ToolpathError(source, None, None, f"zero tool axis {tuple(tool_axis)}")
        self.state = _State(axis=tuple(float(c) / norm for c in tool_axis))
        self.columns = rows.columns(["x", "y", "z", "i", "j", "k", "feed", "rapid", "lines"], {"rapid": "b", "lines": "q"})
        self.units, self.machine = units, machine
        self.tolerance = tolerance
        self.ended = False

    # ---- helpers
    def fail(self, lineno, col, problem):
        raise ToolpathError(self.source, lineno, col, problem)

    def skip(self, lineno, word):
        self.state.skipped.setdefault(word, []).append(lineno)

    def vector_dialect(self, lineno, col, dialect, word):
        """A tool-vector word of ``dialect``: allowed unless --format names another."""
        if self.only not in ("gcode", dialect):
            self.fail(lineno, col, f"{word} is a {dialect.capitalize()} word; the file is read as --format {self.only}")

    def file_scale(self) -> float:
        """File unit to machine unit, as far as the file has said."""
        return unit_scale(self.units or self.state.units, self.machine)

    def emit(self, lineno, point, rapid):
        st, c = self.state, self.columns
        for name, value in zip("xyz", point):
            c[name].append(value)
        for name, value in zip("ijk", st.axis):
            c[name].append(value)
        c["feed"].append(st.feed)
        c["rapid"].append(rapid)
        c["lines"].append(lineno)
        self.rows.row_done()
        st.moved = True

    # ---- one line
    def line(self, lineno: int, text: str):
        program = _PROGRAM.match(text)
        if program:
            if program.group("end").upper() == "END":
                self.ended = True
            elif program.group("unit"):
                self.set_units(lineno, program.start("unit") + 1, "mm" if program.group("unit").upper() == "MM" else "in")
            return
        skipped = _SKIP_LINE.match(text)
        if skipped:
            if skipped.group("what") != "*":
                self.skip(lineno, " ".join(skipped.group("what").upper().split()))
            return
        refused = _REFUSED_START.match(text)
        if refused:
            word = refused.group("word").upper()
            self.fail(lineno, refused.start("word") + 1, f"{word} ({_REFUSED_IDENTS[word]}) is not understood by pmcam")
        toks = tokens(self.source, lineno, text)
        if not toks:
            return
        if toks[0].kind == "ident" and toks[0].name in ("L", "LN"):
            return self.heidenhain_move(lineno, toks)
        self.iso_line(lineno, toks)

    def keyword(self, lineno, t: _Token):
        """A word of letters (and a number) that is not an address: a switch that is
        understood, skipped or refused."""
        st, name = self.state, t.name
        full = name + t.text
        if full == "TRAORI":
            self.vector_dialect(lineno, t.col, "sinumerik", "TRAORI")
            st.vector_mode = "sinumerik"
        elif full == "TRAFOOF":
            st.vector_mode = None
        elif full in _SKIP_IDENTS:
            self.skip(lineno, full)
        elif name in _REFUSED_IDENTS:
            self.fail(lineno, t.col, f"{full} ({_REFUSED_IDENTS[name]}) is not understood by pmcam")
        elif re.fullmatch(r"CYCLE|POCKET|SLOT|HOLES|LONGHOLE|CYCL\w*", name):
            self.fail(lineno, t.col, f"{full} (a cycle) is not understood by pmcam")
        else:
            self.fail(lineno, t.col, f"{full} is not understood by pmcam")

    def set_units(self, lineno, col, unit):
        st = self.state
        if st.units is not None and st.units != unit and st.moved:
            self.fail(lineno, col, f"the unit changes from {st.units} to {unit} after moves: one unit per file")
        st.units = unit

    def coordinate(self, lineno, tok, axis_index, values, incremental):
        v = _number(self.source, lineno, tok)
        base = self.state.position[axis_index]
        if incremental:
            if math.isnan(base):
                self.fail(lineno, tok.col, f"an incremental {tok.name} before the {'XYZ'[axis_index]} position is known")
            v += base
        values[axis_index] = v

    def heidenhain_move(self, lineno, toks):
        st = self.state
        target = list(st.position)
        vector, rapid, moved = None, False, False
        if toks[0].name == "LN":
            self.vector_dialect(lineno, toks[0].col, "heidenhain", "LN")
        for t in toks[1:]:
            if t.kind == "word" and t.name in ("X", "Y", "Z", "IX", "IY", "IZ"):
                self.coordinate(lineno, t, "XYZ".index(t.name[-1]), target, t.name.startswith("I"))
                moved = True
            elif t.kind == "word" and t.name in ("TX", "TY", "TZ"):
                if toks[0].name != "LN":
                    self.fail(lineno, t.col, f"{t.name} (a tool vector) goes with LN, not L")
                vector = vector or [0.0, 0.0, 0.0]
                vector["XYZ".index(t.name[-1])] = _number(self.source, lineno, t)
            elif t.kind == "word" and t.name in ("NX", "NY", "NZ"):
                _number(self.source, lineno, t)
            elif t.kind == "word" and t.name == "F":
                self.set_feed(lineno, t)
            elif t.kind == "ident" and t.name == "FMAX":
                rapid = True
            elif t.kind == "word" and t.name == "M":
                self.m_word(lineno, t)
            elif t.kind == "word" and t.name == "R" and float(t.text) == 0:
                pass                                      # R0: no radius compensation
            elif t.kind == "word" and t.name in _ROTARY:
                self.rotary(lineno, t)
            elif t.kind == "ident" or len(t.name) > 1:
                self.keyword(lineno, t)
            else:
                self.fail(lineno, t.col, f"{t.name}{t.text} is not understood in a Heidenhain {toks[0].name} block")
        if vector is not None:
            self.set_axis(lineno, toks[0].col, vector)
            moved = True
        if moved:
            self.move_to(lineno, toks[0].col, target, rapid)

    def set_feed(self, lineno, tok):
        f = _number(self.source, lineno, tok)
        if f <= 0:
            self.fail(lineno, tok.col, f"the feed must be positive, got F{tok.text}")
        if usable_feed(f):
            self.fail(lineno, tok.col, f"F{tok.text} {usable_feed(f)}")
        self.state.feed = f

    def set_axis(self, lineno, col, vector):
        n = math.sqrt(sum(c * c for c in vector))
        if n < 1e-12:
            self.fail(lineno, col, "zero tool vector")
        self.state.axis = tuple(c / n for c in vector)

    def rotary(self, lineno, tok):
        self.fail(lineno, tok.col, f"{tok.name}{tok.text} is a rotary-axis position, which needs the machine's "
                                   "kinematics: post the tool axis as a vector (A3= B3= C3=, LN .. TX TY TZ, or "
                                   "G43.5 with I J K)")

    def m_word(self, lineno, tok):
        code = _code(tok.text)
        if code in _END_M:
            self.ended = True
        elif code in _REFUSED_M:
            self.fail(lineno, tok.col, f"M{tok.text} ({_REFUSED_M[code]}) is not understood by pmcam")
        elif code in _SKIP_M:
            self.skip(lineno, f"M{code}")
        else:
            self.fail(lineno, tok.col, f"M{tok.text} is not understood by pmcam")

    def iso_line(self, lineno, toks):
        st = self.state
        target = list(st.position)
        centre, radius, vector, vector_col = [None] * 3, None, None, None
        motion_given, moved, arc_words, switched_on, reference = None, False, False, False, False
        ijk = {}
        for t in toks:
            name = t.name
            if t.kind == "ident" or (t.kind == "word" and len(name) > 1):
                self.keyword(lineno, t)
            elif t.kind == "assign":
                if name in ("A3", "B3", "C3"):
                    self.vector_dialect(lineno, t.col, "sinumerik", name)
                    if st.vector_mode != "sinumerik":
                        self.fail(lineno, t.col, f"{name}= (a tool vector) needs TRAORI on")
                    vector = vector or [0.0, 0.0, 0.0]
                    vector_col = vector_col or t.col
                    vector["ABC".index(name[0])] = _number(self.source, lineno, t)
                elif name in ("X", "Y", "Z"):
                    self.coordinate(lineno, t, "XYZ".index(name), target, st.incremental)
                    moved = True
                elif name == "F":
                    self.set_feed(lineno, t)
                elif name in ("CR", "AR"):
                    if name == "AR":
                        self.fail(lineno, t.col, "AR= (an arc by its angle) is not understood by pmcam")
                    radius, arc_words = _number(self.source, lineno, t), True
                else:
                    self.fail(lineno, t.col, f"{name}={t.text} (a variable or an address pmcam does not know) "
                                             "is not understood by pmcam")
            elif name == "G":
                code = _code(t.text)
                if code in ("0", "1", "2", "3"):
                    motion_given = code
                elif code in ("17", "18", "19"):
                    st.plane = code
                elif code in _UNITS_G:
                    self.set_units(lineno, t.col, _UNITS_G[code])
                elif code == "94":
                    pass                                  # feed per minute, as pmcam reads F
                elif code == "90":
                    st.incremental = False
                elif code == "91":
                    st.incremental = True
                elif code == "43.5":
                    self.vector_dialect(lineno, t.col, "fanuc", "G43.5")
                    st.vector_mode, switched_on = "fanuc", True
                elif code == "49":
                    st.vector_mode = None
                elif code in _REFUSED_G or (code.split(".")[0].isdigit() and 73 <= int(code.split(".")[0]) <= 89
                                            and code != "80"):
                    what = _REFUSED_G.get(code, "a canned cycle")
                    self.fail(lineno, t.col, f"G{t.text} ({what}) is not understood by pmcam")
                elif code in _SKIP_G:
                    self.skip(lineno, f"G{code}")
                    reference = reference or code in ("28", "30", "53")
                else:
                    self.fail(lineno, t.col, f"G{t.text} is not understood by pmcam")
            elif name == "M":
                self.m_word(lineno, t)
            elif name == "N" or name == "O":
                pass
            elif name in ("X", "Y", "Z"):
                self.coordinate(lineno, t, "XYZ".index(name), target, st.incremental)
                moved = True
            elif name in ("I", "J", "K"):
                ijk[name] = t
            elif name == "R":
                radius, arc_words = _number(self.source, lineno, t), True
            elif name == "F":
                self.set_feed(lineno, t)
            elif name == "L":
                self.fail(lineno, t.col, f"L{t.text} (a subprogram call) is not understood by pmcam")
            elif name in _ROTARY:
                self.rotary(lineno, t)
            elif name in _SKIP_WORDS:
                self.skip(lineno, name)
            elif name == "P" or name == "Q":
                self.fail(lineno, t.col, f"{name}{t.text} (a cycle or subprogram parameter) is not understood by pmcam")
            else:
                self.fail(lineno, t.col, f"{name}{t.text} is not understood by pmcam")
        if motion_given is not None:
            st.motion = motion_given
        arc = st.motion in ("2", "3")
        if ijk:
            first_col = min(t.col for t in ijk.values())
            if st.vector_mode == "fanuc" and not arc:
                vector = [_number(self.source, lineno, ijk[n]) if n in ijk else 0.0 for n in "IJK"]
                vector_col = first_col
            elif arc:
                if st.vector_mode == "fanuc":
                    self.fail(lineno, first_col, "an arc under G43.5, where I, J, K are the tool vector: give R")
                for n, tok in ijk.items():
                    centre["IJK".index(n)] = _number(self.source, lineno, tok)
                arc_words = True
            else:
                self.fail(lineno, first_col, "I, J, K outside an arc (G2/G3) and without G43.5 are not understood")
        if vector is not None:
            self.set_axis(lineno, vector_col, vector)
            moved = moved or not switched_on          # (G43.5's own I J K set the first vector)
        if arc_words and not arc:
            self.fail(lineno, toks[0].col, "an arc centre or radius without G2 or G3")
        if not moved or reference:          # (G28/G30's words are a via point, G53's machine coordinates)
            return
        if arc:
            self.arc_to(lineno, toks[0].col, target, centre, radius)
        else:
            self.move_to(lineno, toks[0].col, target, st.motion == "0")

    def move_to(self, lineno, col, target, rapid):
        st = self.state
        unknown = [a for a, v in zip("XYZ", target) if math.isnan(v)]
        if unknown:
            if not rapid:
                self.fail(lineno, col, f"a cutting move before the {', '.join(unknown)} position is known "
                                       "(no earlier move set it)")
            st.position = target
            st.unknown_start.append(lineno)
            return
        st.position = target
        self.emit(lineno, target, rapid)

    def arc_to(self, lineno, col, target, centre, radius):
        st = self.state
        start = st.position
        if any(math.isnan(v) for v in start + target):
            self.fail(lineno, col, "an arc before the X, Y and Z positions are known")
        clockwise = st.motion == "2"
        u, v, _ = _PLANES[st.plane]
        if radius is not None:
            c = radius_centre(self.source, lineno, col, start, target, st.plane, clockwise, radius)
        else:
            if centre[u] is None and centre[v] is None:
                self.fail(lineno, col, "an arc needs its centre (I, J, K) or its radius (R)")
            c = [start[i] + (centre[i] or 0.0) for i in range(3)]
            r0 = math.hypot(start[u] - c[u], start[v] - c[v])
            r1 = math.hypot(target[u] - c[u], target[v] - c[v])
            if abs(r0 - r1) > 1e-3 * max(r0, r1) + 1e-9:
                self.fail(lineno, col, f"the arc's end is not on its circle (radius {r0:.6g} at the start, "
                                       f"{r1:.6g} at the end)")
        tol = self.tolerance / self.file_scale()
        full = radius is None and math.hypot(target[u] - start[u], target[v] - start[v]) < 1e-12
        for point in arc_points(start, target, c, st.plane, clockwise, tol, full):
            self.emit(lineno, point, False)
        st.position = target

    def warnings(self) -> tuple[str, ...]:
        st = self.state
        out = []
        if st.skipped:
            total = sum(len(v) for v in st.skipped.values())
            words = ", ".join(f"{w} x{len(v)}" if len(v) > 1 else w for w, v in sorted(st.skipped.items()))
            out.append(f"{self.source}: skipped {total} word(s) that are no moves along the toolpath ({words})")
        if st.unknown_start:
            lines = st.unknown_start
            out.append(f"{self.source}:{lines[0]}: {len(lines)} rapid move(s) before X, Y and Z were all known "
                       "(lines " + f"{lines[0]}..{lines[-1]}" + "): the plan's positioning move replaces them")
        if self.units is not None and st.units is not None and self.units != st.units:
            out.append(f"{self.source}: the file says {st.units}, --units {self.units} given: using {self.units}")
        return tuple(out)


def read_gcode(handle, source: str, machine: Machine, units: str | None, rows: Rows, dialect: str = "gcode",
               tool_axis=(0.0, 0.0, 1.0), tolerance: float = 1e-3) -> Toolpath:
    """Read a G-code toolpath from an open text handle into the machine's unit (module
    docstring); ``dialect`` one of DIALECTS, ``tool_axis`` (3,) the fixed axis of
    three-axis code, ``tolerance`` the chord error of arcs in the machine unit."""
    reader = _Reader(source, rows, dialect, tool_axis, tolerance, machine, units)
    for lineno, raw in enumerate(handle, start=1):
        text = raw.rstrip("\r\n")
        stripped = text.strip()
        if not stripped or stripped.startswith("%") or stripped.startswith("*"):
            continue
        reader.line(lineno, text)
        if reader.ended:
            break
    if not rows.count:
        raise ToolpathError(source, None, None, "empty toolpath: no moves in the G-code")
    scale = reader.file_scale()
    columns = rows.finish()
    return Toolpath(source, stacked(columns, "xyz", lambda v: v * scale), stacked(columns, "ijk"), None, None,
                    converted(columns["feed"], lambda f: f * scale), converted(columns["rapid"], lambda v: v != 0, bool),
                    columns["lines"], reader.warnings())
