"""The G-code reader: a program interpreted as its control would, into tool poses in the
workpiece frame (docs/formats.md, "G-code").

The way through the package: :mod:`~pmcam.toolpath.gcode.program` gives the lines in the
order the control executes them (subprograms, repeats, conditions);
:mod:`~pmcam.toolpath.gcode.macros` makes a line's assignments and puts its variables'
values in (:mod:`~pmcam.toolpath.gcode.expressions`); :mod:`~pmcam.toolpath.gcode.words`
cuts it into words; this module follows them (modal state, units, distance modes, TCP
control, inverse time), with :mod:`~pmcam.toolpath.gcode.sinumerik` and
:mod:`~pmcam.toolpath.gcode.heidenhain` for what is a dialect's own;
:mod:`~pmcam.toolpath.gcode.motion` writes the rows (through the tilted working planes and
datum shifts of :mod:`~pmcam.toolpath.gcode.frames`, rotary angles turned into tool axes by
:mod:`~pmcam.toolpath.gcode.rotary`, arcs as chords by :mod:`~pmcam.toolpath.gcode.arcs`),
and :mod:`~pmcam.toolpath.gcode.cycles` expands drilling cycles into their moves.

Tool vectors point from the tip toward the holder; their length is ignored. Values are kept
in the file's unit and scaled to the machine's at the end; rows are 0-based, ``lines``
1-based. Anything a control would execute and this reader does not follow is refused with
``file:line:col`` and the word; words that do not move the tool, or change only how the
control follows the path, are skipped with one warning that counts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pmcam.errors import ToolpathError
from pmcam.machine.model import LENGTH_UNITS_M, Machine
from pmcam.toolpath.gcode import heidenhain, moves, sinumerik
from pmcam.toolpath.gcode.dialects import detect_dialect
from pmcam.toolpath.gcode.expressions import Variables
from pmcam.toolpath.gcode.macros import expand_ngc
from pmcam.toolpath.gcode.motion import Motion
from pmcam.toolpath.gcode.program import Program
from pmcam.toolpath.gcode.words import (CYCLE_G, END_M, PROGRAM, REFERENCE_G, REFERENCE_M, REFUSED_G, REFUSED_IDENTS,
                                        REFUSED_M, REFUSED_START, ROTARY, SETTING_G, SKIP_G, SKIP_IDENTS, SKIP_LINE,
                                        SKIP_M, SKIP_WORDS, UNITS_G, LineWords, ModalState, Token, strip_comments,
                                        tokens, word_code, word_value)
from pmcam.toolpath.model import Toolpath, unit_scale
from pmcam.toolpath.rows import Rows, converted, stacked, usable_feed

ARC_CENTRES = ("auto", "incremental", "absolute")


@dataclass(frozen=True)
class GcodeOptions:
    """How to read a program: ``tool_axis`` (3,) of three-axis code, arcs' chord error
    ``tolerance`` and rotary moves' ``angle_step_deg`` (machine unit, deg), the machine it was
    posted for (a :class:`~pmcam.toolpath.gcode.rotary.SourceKinematics` or None), and how
    arc centres are given where the file does not say (``ARC_CENTRES``)."""
    tool_axis: tuple = (0.0, 0.0, 1.0)
    tolerance: float = 1e-3
    angle_step_deg: float = 0.05
    kinematics: object = None
    arc_centres: str = "auto"


class _Reader:
    """Interprets one G-code line after another into rows (module docstring)."""

    def __init__(self, source: str, rows: Rows, dialect: str, options: GcodeOptions, machine: Machine,
                 units: str | None):
        self.source, self.rows, self.only, self.options = source, rows, dialect, options
        norm = math.sqrt(sum(float(c) ** 2 for c in options.tool_axis))
        if not norm > 1e-12:
            raise ToolpathError(source, None, None, f"zero tool axis {tuple(options.tool_axis)}")
        self.state = ModalState()
        columns = rows.columns(["x", "y", "z", "i", "j", "k", "feed", "rapid", "lines"], {"rapid": "b", "lines": "q"})
        self.m = Motion(columns, rows, tuple(float(c) / norm for c in options.tool_axis), options.kinematics,
                        options.angle_step_deg)
        self.variables = Variables()
        self.units, self.machine = units, machine
        self.ended = False
        self.dialect = dialect
        k = options.kinematics
        self.tcp_words = ({w: True for w in k.tcp_on} | {w: False for w in k.tcp_off}) if k else {}

    # ---- helpers
    def fail(self, lineno, col, problem):
        raise ToolpathError(self.source, lineno, col, problem)

    def skip(self, lineno, word):
        self.state.skipped.setdefault(word, []).append(lineno)

    def vector_dialect(self, lineno, col, dialect, word):
        """A word of ``dialect``: allowed unless --format names another."""
        if self.only not in ("gcode", dialect):
            self.fail(lineno, col, f"{word} is a {dialect.capitalize()} word; the file is read as --format {self.only}")

    @property
    def file_unit(self) -> str:
        """The unit of the file's numbers: --units, else what the file has said, else the machine's."""
        return self.units or self.state.units or self.machine.length_unit

    def file_scale(self) -> float:
        return unit_scale(self.file_unit, self.machine)             # file unit to machine unit

    def from_mm(self, mm: float) -> float:
        return mm * 1e-3 / LENGTH_UNITS_M[self.file_unit]          # a control's fixed length, in the file's unit

    def value(self, lineno, tok: Token) -> float:
        """A word's number, or (Sinumerik ``X=R1*2``) its expression's value."""
        try:
            float(tok.text)
        except ValueError:
            return sinumerik.assigned_value(self, lineno, tok)
        return word_value(self.source, lineno, tok)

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
        if heidenhain.block(self, lineno, text):
            return
        if heidenhain.is_move(text, self.dialect):
            return heidenhain.move(self, lineno, text)
        refused = REFUSED_START.match(text)
        if refused:
            word = refused.group("word").upper()
            self.fail(lineno, refused.start("word") + 1, f"{word} ({REFUSED_IDENTS[word]}) is not understood by pmcam")
        text = strip_comments(self.source, lineno, text, self.dialect not in ("sinumerik", "heidenhain"))
        text = sinumerik.pre_line(self, lineno, text)
        text = expand_ngc(self.source, lineno, text, self.variables)
        toks = tokens(self.source, lineno, text)
        if not toks:
            return
        if toks[0].kind == "ident" and toks[0].name in sinumerik.FRAME_WORDS:
            return sinumerik.frame(self, lineno, toks)
        self.iso_line(lineno, toks)

    def keyword(self, lineno, t: Token, w: LineWords | None = None):
        """A word of letters (and a number) that is not an address: a switch that is
        understood, skipped or refused."""
        st, name = self.state, t.name
        full = name + t.text
        if full in self.tcp_words:
            st.tcp = self.tcp_words[full]
        elif full == "TRAORI":
            self.vector_dialect(lineno, t.col, "sinumerik", "TRAORI")
            st.vector_mode, st.tcp = "sinumerik", True
        elif full == "TRAFOOF":
            st.vector_mode, st.tcp = None, False
        elif full == "SUPA" and w is not None:
            w.reference = True
        elif full in SKIP_IDENTS:
            self.skip(lineno, full)
        elif name in REFUSED_IDENTS:
            self.fail(lineno, t.col, f"{full} ({REFUSED_IDENTS[name]}) is not understood by pmcam")
        else:
            self.fail(lineno, t.col, f"{full} is not understood by pmcam")

    def set_units(self, lineno, col, unit):
        st = self.state
        if st.units is not None and st.units != unit and self.m.moved:
            self.fail(lineno, col, f"the unit changes from {st.units} to {unit} after moves: one unit per file")
        st.units = unit

    def coordinate(self, lineno, tok, axis_index, w: LineWords, incremental):
        v = self.value(lineno, tok)
        w.given.add(axis_index)
        if w.reference or w.plane_words:
            w.target[axis_index] = v
            return
        base = self.m.position[axis_index]
        if incremental:
            if math.isnan(base):
                self.fail(lineno, tok.col, f"an incremental {tok.name} before the {'XYZ'[axis_index]} position is known")
            v += base
        w.target[axis_index] = v

    def set_feed(self, lineno, tok, w: LineWords | None = None):
        f = self.value(lineno, tok)
        if f <= 0:
            self.fail(lineno, tok.col, f"the feed must be positive, got F{tok.text}")
        if self.state.inverse_time and w is not None:
            w.inverse_f = f
            return
        if usable_feed(f):
            self.fail(lineno, tok.col, f"F{tok.text} {usable_feed(f)}")
        self.m.feed = self.state.feed_per_minute = f

    def set_axis(self, lineno, col, vector):
        n = math.sqrt(sum(c * c for c in vector))
        if n < 1e-12:
            self.fail(lineno, col, "zero tool vector")
        axis = tuple(c / n for c in vector)
        self.m.axis = tuple(float(c) for c in self.m.frame.rotation @ axis) if self.m.frame_tilted else axis

    def rotary_word(self, lineno, tok, w: LineWords):
        k = self.options.kinematics
        if k is None:
            self.fail(lineno, tok.col, f"{tok.name}{tok.text} is a rotary-axis angle: give --source-kinematics (the "
                                       "five-axis machine the program was posted for) to turn it into a tool axis")
        if tok.name not in k.letters:
            self.fail(lineno, tok.col, f"{tok.name}{tok.text}: the source kinematics {k.name} has no {tok.name} axis "
                                       f"(its rotary axes: {', '.join(k.letters)})")
        w.rotary[tok.name] = (self.value(lineno, tok), tok.col)

    def m_word(self, lineno, tok, w: LineWords | None = None):
        code = word_code(tok.text)
        if f"M{code}" in self.tcp_words:
            self.state.tcp = self.tcp_words[f"M{code}"]
        elif code in ("128", "129"):
            self.vector_dialect(lineno, tok.col, "heidenhain", f"M{code}")
            self.state.tcp = code == "128"
        elif code in END_M:
            self.ended = True
        elif code in REFERENCE_M and w is not None:
            w.reference = True
        elif code == "99" and self.state.heidenhain_cycle is not None and w is not None:
            w.words["M99"] = tok
        elif code in REFUSED_M:
            self.fail(lineno, tok.col, f"M{tok.text} ({REFUSED_M[code]}) is not understood by pmcam")
        elif code in SKIP_M:
            self.skip(lineno, f"M{code}")
        else:
            hint = " (LinuxCNC's TCP switch, a site's remap: give --source-kinematics, e.g. linuxcnc-xyzac-trt)" \
                if code in ("428", "429") else ""
            self.fail(lineno, tok.col, f"M{tok.text} is not understood by pmcam{hint}")

    def iso_line(self, lineno, toks):
        """An ISO line: its words read (:meth:`iso_word`), then what they ask for done."""
        st = self.state
        w = LineWords(list(self.m.position))
        w.reference = any(t.kind == "word" and t.name == "G" and word_code(t.text) in REFERENCE_G or
                          t.kind == "ident" and t.name == "SUPA" for t in toks)
        w.plane_words = "68.2" if any(t.kind == "word" and t.name == "G" and word_code(t.text) == "68.2"
                                      for t in toks) else None
        for t in toks:
            self.iso_word(lineno, t, w)
        if w.plane_words:
            return moves.plane_68_2(self, lineno, w)
        if w.motion is not None:
            st.motion = w.motion
            if w.motion not in CYCLE_G:
                st.drill = {}                 # a motion not a cycle ends the cycles' initial level
        if w.reference:                      # G28/G30/G53/SUPA: the named axes leave for the machine's home
            for index in w.given:
                self.m.position[index] = math.nan
            return
        self.vectors(lineno, toks, w)
        if st.motion in CYCLE_G and (w.moved or w.motion in CYCLE_G):
            return moves.drill(self, lineno, toks[0].col, w)
        moves.stray_words(self, lineno, w)
        if w.arc_words and st.motion not in ("2", "3"):
            self.fail(lineno, toks[0].col, "an arc centre or radius without G2 or G3")
        if w.rotary:
            return moves.rotary_move(self, lineno, toks[0].col, w)
        if w.moved:
            moves.move(self, lineno, toks[0].col, w)
        if st.modal_cycle is not None and w.moved:
            sinumerik.run_cycle(self, lineno, st.modal_cycle)
        if "M99" in w.words:
            heidenhain.call_cycle(self, lineno)

    def vectors(self, lineno, toks, w: LineWords):
        """I, J, K as a Fanuc tool vector or an arc's centre; the line's tool vector set."""
        st = self.state
        arc = st.motion in ("2", "3")
        if w.ijk:
            first_col = min(t.col for t in w.ijk.values())
            if st.vector_mode == "fanuc" and not arc:
                w.vector = [self.value(lineno, w.ijk[n]) if n in w.ijk else 0.0 for n in "IJK"]
                w.vector_col = first_col
            elif arc:
                if st.vector_mode == "fanuc":
                    self.fail(lineno, first_col, "an arc under G43.5, where I, J, K are the tool vector: give R")
                for n, tok in w.ijk.items():
                    w.centre["IJK".index(n)] = self.value(lineno, tok)
                w.arc_words = True
            else:
                self.fail(lineno, first_col, "I, J, K outside an arc (G2/G3) and without G43.5 are not understood")
        if w.vector is not None:
            self.set_axis(lineno, w.vector_col, w.vector)
            w.moved = w.moved or not w.switched_on        # (G43.5's own I J K set the first vector)

    def iso_word(self, lineno, t: Token, w: LineWords):
        """One word of an ISO line, into the line's words ``w`` (or the modal state)."""
        st, name = self.state, t.name
        if t.kind == "ident" or (t.kind == "word" and len(name) > 1):
            self.keyword(lineno, t, w)
        elif t.kind == "assign":
            sinumerik.assign_word(self, lineno, t, w)
        elif name == "G":
            self.g_word(lineno, t, w)
        elif name == "M":
            self.m_word(lineno, t, w)
        elif name == "N" or name == "O":
            pass
        elif name in ("X", "Y", "Z"):
            self.coordinate(lineno, t, "XYZ".index(name), w, st.incremental)
            w.moved = True
        elif name in ("I", "J", "K"):
            w.ijk[name] = t
        elif name == "R":
            w.radius, w.arc_words = self.value(lineno, t), st.motion not in CYCLE_G and w.motion not in CYCLE_G
        elif name == "F":
            self.set_feed(lineno, t, w)
        elif name in ROTARY and name in "ABC":
            self.rotary_word(lineno, t, w)
        elif name in SKIP_WORDS:
            self.skip(lineno, name)
        elif name in ("P", "Q", "L", "E"):
            w.words[name] = t
        else:
            self.fail(lineno, t.col, f"{name}{t.text} is not understood by pmcam")

    def g_word(self, lineno, t: Token, w: LineWords):
        """A G word: motion (kept for the line), plane, units, distance modes, feed modes, tool
        vectors and TCP, drilling cycles; refused or skipped where pmcam does not follow it."""
        st, code = self.state, word_code(t.text)
        modal = {"17": ("plane", "17"), "18": ("plane", "18"), "19": ("plane", "19"), "90": ("incremental", False),
                 "91": ("incremental", True), "90.1": ("arc_centres", "absolute"),
                 "91.1": ("arc_centres", "incremental"), "98": ("retract", "98"), "99": ("retract", "99")}
        if code in ("0", "1", "2", "3") or code in CYCLE_G:
            w.motion = code
        elif code in modal:
            setattr(st, *modal[code])
        elif code in UNITS_G:
            self.set_units(lineno, t.col, UNITS_G[code])
        elif code in ("93", "94"):
            if code == "94" and st.inverse_time:
                self.m.feed = st.feed_per_minute
            st.inverse_time = code == "93"
        elif code == "80":
            st.motion, st.drill = "0" if st.motion in CYCLE_G else st.motion, {}
        elif code in ("43.5", "43.4", "234"):              # (G234: Haas's G43.4)
            self.vector_dialect(lineno, t.col, "fanuc", f"G{code}")
            st.tcp = True
            if code == "43.5":
                st.vector_mode, w.switched_on = "fanuc", True
        elif code == "49":
            st.vector_mode, st.tcp = None, False
        elif code == "69":
            self.m.set_frame(self.m.frame.without_tilt())
        elif code in REFERENCE_G or code == "68.2":
            self.skip(lineno, f"G{code}") if code in REFERENCE_G else None
        elif code in REFUSED_G or (code.split(".")[0].isdigit() and 73 <= int(code.split(".")[0]) <= 89):
            what = REFUSED_G.get(code, "a canned cycle")
            self.fail(lineno, t.col, f"G{t.text} ({what}) is not understood by pmcam")
        elif code in SKIP_G:
            self.skip(lineno, f"G{code}")
            if code in SETTING_G:
                w.words["dwell"] = True             # (their P, Q, R are a time, an offset, a mode)
        else:
            self.fail(lineno, t.col, f"G{t.text} is not understood by pmcam")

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
        if self.m.rotary_moves:
            out.append(f"{self.source}: {self.m.rotary_moves} G93 move(s) of the rotary axes alone keep the feed "
                       "before them (the tip does not move there)")
        if self.units is not None and st.units is not None and self.units != st.units:
            out.append(f"{self.source}: the file says {st.units}, --units {self.units} given: using {self.units}")
        return tuple(out)


def read_gcode(handle, source: str, machine: Machine, units: str | None, rows: Rows, dialect: str = "gcode",
               options: GcodeOptions = GcodeOptions()) -> Toolpath:
    """Read a G-code toolpath from an open text handle into the machine's unit (module
    docstring); ``dialect`` one of DIALECTS ("gcode": the file's own, :func:`detect_dialect`,
    any dialect's words read)."""
    reader = _Reader(source, rows, dialect, options, machine, units)
    reader.dialect = detect_dialect(handle) if dialect == "gcode" else dialect
    for lineno, raw in Program(handle, source, reader.variables):
        stripped = raw.strip()
        if not stripped or stripped.startswith("%") or stripped.startswith("*"):
            continue
        reader.line(lineno, raw.rstrip("~ \t") if stripped.endswith("~") else raw)
        if reader.ended:
            break
    if not rows.count:
        raise ToolpathError(source, None, None, "empty toolpath: no moves in the G-code")
    scale = reader.file_scale()
    columns = rows.finish()
    return Toolpath(source, stacked(columns, "xyz", lambda v: v * scale), stacked(columns, "ijk"), None, None,
                    converted(columns["feed"], lambda f: f * scale), converted(columns["rapid"], lambda v: v != 0, bool),
                    columns["lines"], reader.warnings(), reader.file_unit,
                    reader.dialect)

