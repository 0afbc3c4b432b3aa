"""The ISO G-code toolpath reader (docs/formats.md, "G-code"), one tokenizer for the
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
and APT readers do; rows are 0-based, ``lines`` 1-based. The words and their tables are
:mod:`pmcam.toolpath.gcode_words`, the arcs' chords :mod:`pmcam.toolpath.arcs`.
"""

from __future__ import annotations

import math
import re

from pmcam.errors import ToolpathError
from pmcam.machine.model import Machine
from pmcam.toolpath.arcs import PLANES, arc_points, offset_centre, radius_centre
from pmcam.toolpath.gcode_words import (END_M, PROGRAM, REFUSED_G, REFUSED_IDENTS, REFUSED_M, REFUSED_START, ROTARY, SKIP_G,
                          SKIP_IDENTS, SKIP_LINE, SKIP_M, SKIP_WORDS, UNITS_G, LineWords, ModalState, Token, tokens,
                          word_code, word_value)
from pmcam.toolpath.model import Toolpath, unit_scale
from pmcam.toolpath.rows import Rows, converted, stacked, usable_feed

#: G-code dialects (``--format``); "gcode" reads any of them.
DIALECTS = ("gcode", "sinumerik", "heidenhain", "fanuc", "iso")


class _Reader:
    """Interprets one G-code line after another into rows (module docstring)."""

    def __init__(self, source: str, rows: Rows, dialect: str, tool_axis, tolerance: float, machine: Machine,
                 units: str | None):
        self.source, self.rows, self.only = source, rows, dialect
        norm = math.sqrt(sum(float(c) ** 2 for c in tool_axis))
        if not norm > 1e-12:
            raise ToolpathError(source, None, None, f"zero tool axis {tuple(tool_axis)}")
        self.state = ModalState(axis=tuple(float(c) / norm for c in tool_axis))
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
        program = PROGRAM.match(text)
        if program:
            if program.group("end").upper() == "END":
                self.ended = True
            elif program.group("unit"):
                self.set_units(lineno, program.start("unit") + 1, "mm" if program.group("unit").upper() == "MM" else "in")
            return
        skipped = SKIP_LINE.match(text)
        if skipped:
            if skipped.group("what") != "*":
                self.skip(lineno, " ".join(skipped.group("what").upper().split()))
            return
        refused = REFUSED_START.match(text)
        if refused:
            word = refused.group("word").upper()
            self.fail(lineno, refused.start("word") + 1, f"{word} ({REFUSED_IDENTS[word]}) is not understood by pmcam")
        toks = tokens(self.source, lineno, text)
        if not toks:
            return
        if toks[0].kind == "ident" and toks[0].name in ("L", "LN"):
            return self.heidenhain_move(lineno, toks)
        self.iso_line(lineno, toks)

    def keyword(self, lineno, t: Token):
        """A word of letters (and a number) that is not an address: a switch that is
        understood, skipped or refused."""
        st, name = self.state, t.name
        full = name + t.text
        if full == "TRAORI":
            self.vector_dialect(lineno, t.col, "sinumerik", "TRAORI")
            st.vector_mode = "sinumerik"
        elif full == "TRAFOOF":
            st.vector_mode = None
        elif full in SKIP_IDENTS:
            self.skip(lineno, full)
        elif name in REFUSED_IDENTS:
            self.fail(lineno, t.col, f"{full} ({REFUSED_IDENTS[name]}) is not understood by pmcam")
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
        v = word_value(self.source, lineno, tok)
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
                vector["XYZ".index(t.name[-1])] = word_value(self.source, lineno, t)
            elif t.kind == "word" and t.name in ("NX", "NY", "NZ"):
                word_value(self.source, lineno, t)
            elif t.kind == "word" and t.name == "F":
                self.set_feed(lineno, t)
            elif t.kind == "ident" and t.name == "FMAX":
                rapid = True
            elif t.kind == "word" and t.name == "M":
                self.m_word(lineno, t)
            elif t.kind == "word" and t.name == "R" and float(t.text) == 0:
                pass                                      # R0: no radius compensation
            elif t.kind == "word" and t.name in ROTARY:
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
        f = word_value(self.source, lineno, tok)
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
        code = word_code(tok.text)
        if code in END_M:
            self.ended = True
        elif code in REFUSED_M:
            self.fail(lineno, tok.col, f"M{tok.text} ({REFUSED_M[code]}) is not understood by pmcam")
        elif code in SKIP_M:
            self.skip(lineno, f"M{code}")
        else:
            self.fail(lineno, tok.col, f"M{tok.text} is not understood by pmcam")

    def iso_line(self, lineno, toks):
        """An ISO line: its words read (:meth:`iso_word`), then what they ask for done."""
        st = self.state
        w = LineWords(list(st.position))
        for t in toks:
            self.iso_word(lineno, t, w)
        if w.motion is not None:
            st.motion = w.motion
        arc = st.motion in ("2", "3")
        if w.ijk:
            first_col = min(t.col for t in w.ijk.values())
            if st.vector_mode == "fanuc" and not arc:
                w.vector = [word_value(self.source, lineno, w.ijk[n]) if n in w.ijk else 0.0 for n in "IJK"]
                w.vector_col = first_col
            elif arc:
                if st.vector_mode == "fanuc":
                    self.fail(lineno, first_col, "an arc under G43.5, where I, J, K are the tool vector: give R")
                for n, tok in w.ijk.items():
                    w.centre["IJK".index(n)] = word_value(self.source, lineno, tok)
                w.arc_words = True
            else:
                self.fail(lineno, first_col, "I, J, K outside an arc (G2/G3) and without G43.5 are not understood")
        if w.vector is not None:
            self.set_axis(lineno, w.vector_col, w.vector)
            w.moved = w.moved or not w.switched_on        # (G43.5's own I J K set the first vector)
        if w.arc_words and not arc:
            self.fail(lineno, toks[0].col, "an arc centre or radius without G2 or G3")
        if not w.moved or w.reference:      # (G28/G30's words are a via point, G53's machine coordinates)
            return
        if arc:
            self.arc_to(lineno, toks[0].col, w.target, w.centre, w.radius)
        else:
            self.move_to(lineno, toks[0].col, w.target, st.motion == "0")

    def iso_word(self, lineno, t: Token, w: "LineWords"):
        """One word of an ISO line, into the line's words ``w`` (or the modal state)."""
        st, name = self.state, t.name
        if t.kind == "ident" or (t.kind == "word" and len(name) > 1):
            self.keyword(lineno, t)
        elif t.kind == "assign":
            self.assign_word(lineno, t, w)
        elif name == "G":
            self.g_word(lineno, t, w)
        elif name == "M":
            self.m_word(lineno, t)
        elif name == "N" or name == "O":
            pass
        elif name in ("X", "Y", "Z"):
            self.coordinate(lineno, t, "XYZ".index(name), w.target, st.incremental)
            w.moved = True
        elif name in ("I", "J", "K"):
            w.ijk[name] = t
        elif name == "R":
            w.radius, w.arc_words = word_value(self.source, lineno, t), True
        elif name == "F":
            self.set_feed(lineno, t)
        elif name == "L":
            self.fail(lineno, t.col, f"L{t.text} (a subprogram call) is not understood by pmcam")
        elif name in ROTARY:
            self.rotary(lineno, t)
        elif name in SKIP_WORDS:
            self.skip(lineno, name)
        elif name == "P" or name == "Q":
            self.fail(lineno, t.col, f"{name}{t.text} (a cycle or subprogram parameter) is not understood by pmcam")
        else:
            self.fail(lineno, t.col, f"{name}{t.text} is not understood by pmcam")

    def assign_word(self, lineno, t: Token, w: "LineWords"):
        """A Sinumerik ``NAME=value`` word."""
        st, name = self.state, t.name
        if name in ("A3", "B3", "C3"):
            self.vector_dialect(lineno, t.col, "sinumerik", name)
            if st.vector_mode != "sinumerik":
                self.fail(lineno, t.col, f"{name}= (a tool vector) needs TRAORI on")
            w.vector = w.vector or [0.0, 0.0, 0.0]
            w.vector_col = w.vector_col or t.col
            w.vector["ABC".index(name[0])] = word_value(self.source, lineno, t)
        elif name in ("X", "Y", "Z"):
            self.coordinate(lineno, t, "XYZ".index(name), w.target, st.incremental)
            w.moved = True
        elif name == "F":
            self.set_feed(lineno, t)
        elif name in ("CR", "AR"):
            if name == "AR":
                self.fail(lineno, t.col, "AR= (an arc by its angle) is not understood by pmcam")
            w.radius, w.arc_words = word_value(self.source, lineno, t), True
        else:
            self.fail(lineno, t.col, f"{name}={t.text} (a variable or an address pmcam does not know) "
                                     "is not understood by pmcam")

    def g_word(self, lineno, t: Token, w: "LineWords"):
        """A G word: motion (kept for the line), plane, units, distance mode, tool vectors;
        refused or skipped where pmcam does not follow it."""
        st, code = self.state, word_code(t.text)
        if code in ("0", "1", "2", "3"):
            w.motion = code
        elif code in ("17", "18", "19"):
            st.plane = code
        elif code in UNITS_G:
            self.set_units(lineno, t.col, UNITS_G[code])
        elif code == "94":
            pass                                  # feed per minute, as pmcam reads F
        elif code == "90":
            st.incremental = False
        elif code == "91":
            st.incremental = True
        elif code == "43.5":
            self.vector_dialect(lineno, t.col, "fanuc", "G43.5")
            st.vector_mode, w.switched_on = "fanuc", True
        elif code == "49":
            st.vector_mode = None
        elif code in REFUSED_G or (code.split(".")[0].isdigit() and 73 <= int(code.split(".")[0]) <= 89
                                    and code != "80"):
            what = REFUSED_G.get(code, "a canned cycle")
            self.fail(lineno, t.col, f"G{t.text} ({what}) is not understood by pmcam")
        elif code in SKIP_G:
            self.skip(lineno, f"G{code}")
            w.reference = w.reference or code in ("28", "30", "53")
        else:
            self.fail(lineno, t.col, f"G{t.text} is not understood by pmcam")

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
        u, v, _ = PLANES[st.plane]
        if radius is not None:
            c = radius_centre(self.source, lineno, col, start, target, st.plane, clockwise, radius)
        else:
            c = offset_centre(self.source, lineno, col, start, target, st.plane, centre)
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
