"""The words of ISO G-code as pmcam's reader (:mod:`pmcam.toolpath.gcode_reader`)
takes them: the tokenizer of one line, and the tables of the words it understands,
skips (they are no moves along the toolpath) and refuses (cycles, macros, subprograms,
variables, cutter compensation, rotary-axis positions), for every dialect; and the
records the reader fills from them: the program's modal state and one line's words."""

from __future__ import annotations

import re
import math
from dataclasses import dataclass, field

from pmcam.errors import ToolpathError
from pmcam.toolpath.rows import usable

NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)"
TOKEN = re.compile(
    rf"\s*(?:(?P<assign>[A-Z_][A-Z_]*\d*)\s*=\s*(?P<avalue>\S+?)(?=\s|$)"      # A3=0.5, R1=2
    rf"|(?P<word>[A-Z]+)\s*(?P<number>{NUMBER})"                          # G43.5, TX+0.1
    rf"|(?P<ident>[A-Z_][A-Z0-9_]*)"                                      # TRAORI, LN, FMAX
    rf"|(?P<other>\S))", re.IGNORECASE)
BLOCK_NUMBER = re.compile(r"\s*\d+(?=\s|$)")
#: Whole lines that do not move the machine (Heidenhain tool calls, blank forms, TCPM
#: switches, structure items), and the program's first and last line.
SKIP_LINE = re.compile(r"\s*(?:\d+\s+)?(?P<what>TOOL\s+CALL|TOOL\s+DEF|BLK\s+FORM|FUNCTION\s+TCPM|"
                        r"FUNCTION\s+RESET\s+TCPM|\*)", re.IGNORECASE)
#: Heidenhain blocks refused whole (their arguments are no G-code words).
REFUSED_START = re.compile(r"\s*(?:\d+\s+)?(?P<word>FN|CYCL|LBL|CALL|PLANE)\b", re.IGNORECASE)
PROGRAM = re.compile(r"\s*(?:\d+\s+)?(?P<end>BEGIN|END)\s+PGM\b(?:\s+\S+)?(?:\s+(?P<unit>MM|INCH)\b)?",
                      re.IGNORECASE)

SKIP_G = {"4", "40", "43", "49", "54", "55", "56", "57", "58", "59", "54.1", "61", "61.1", "64", "641", "642",
           "643", "644", "80", "98", "99", "17.1", "5.1", "8", "9", "60", "601", "602", "28", "30", "53",
           "500", "153", "15", "69", "50.1", "13.1", "40.1", "43.4", "15.1"}
END_M = {"2", "30"}
SKIP_M = {"0", "1", "3", "4", "5", "6", "7", "8", "9", "10", "11", "12", "13", "17", "18", "19", "126",
           "127", "128", "129", "140", "141", "144", "145", "148", "149"}
SKIP_WORDS = set("STDH")             # spindle speed, tool, tool offsets
SKIP_IDENTS = {"ORIWKS", "ORIMKS", "ORIVECT", "ORIAXES", "ORICONO", "ORIPLANE", "SOFT", "BRISK", "FFWON",
                "FFWOF", "CFTCP", "CFC", "CFIN", "COMPOF", "COMPCAD", "COMPCURV", "STOPRE", "SUPA", "MSG",
                "WORKPIECE", "UPATH", "SPATH", "DIAMOF", "STOP", "CYCLE832", "G642"}
REFUSED_IDENTS = {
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
REFUSED_G = {
    "41": "cutter radius compensation", "42": "cutter radius compensation", "41.2": "cutter radius compensation",
    "42.2": "cutter radius compensation", "73": "a canned cycle", "74": "a canned cycle", "76": "a canned cycle",
    "65": "a macro call", "66": "a macro call", "66.1": "a macro call", "67": "a macro call", "68": "a coordinate rotation",
    "68.2": "a tilted work plane", "51": "scaling", "51.1": "mirroring", "52": "a local coordinate shift",
    "92": "a position preset", "93": "inverse-time feed", "95": "feed per revolution", "16": "polar coordinates",
    "10": "data setting", "12.1": "polar interpolation", "7.1": "cylindrical interpolation", "5": "high-speed mode"}
REFUSED_M = {"98": "a subprogram call", "99": "a subprogram return", "198": "a subprogram call"}
ROTARY = set("ABCUVW")
UNITS_G = {"20": "in", "70": "in", "700": "in", "21": "mm", "71": "mm", "710": "mm"}


@dataclass(frozen=True)
class Token:
    kind: str            # "word", "assign" or "ident"
    name: str            # upper case
    text: str            # the number or assigned value as written
    col: int             # 1-based column


def strip_comments(source, lineno, text: str) -> str:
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


def tokens(source: str, lineno: int, text: str) -> list[Token]:
    """The words of one G-code line (comments cut, a leading block number dropped)."""
    text = strip_comments(source, lineno, text)
    pos = 0
    m = BLOCK_NUMBER.match(text)
    if m:
        pos = m.end()
    out = []
    while pos < len(text):
        m = TOKEN.match(text, pos)
        if m is None or m.end() == pos:          # (only trailing blanks are left)
            break
        col = m.start() + len(m.group(0)) - len(m.group(0).lstrip()) + 1
        if m.group("assign"):
            out.append(Token("assign", m.group("assign").upper(), m.group("avalue"), col))
        elif m.group("word"):
            out.append(Token("word", m.group("word").upper(), m.group("number"), col))
        elif m.group("ident"):
            out.append(Token("ident", m.group("ident").upper(), "", col))
        else:
            ch = m.group("other")
            what = {"#": "a macro variable (#)", "/": "a block-delete slash", "[": "an expression",
                    "=": "an assignment"}.get(ch, f"the character {ch!r}")
            raise ToolpathError(source, lineno, col, f"{what} is not understood by pmcam's G-code reader")
        pos = m.end()
    return out


def word_code(text: str) -> str:
    """A G or M number as a code: G01 -> "1", G43.50 -> "43.5"."""
    value = float(text)
    return str(int(value)) if value == int(value) else repr(value)


def word_value(source, lineno, tok: Token) -> float:
    try:
        value = float(tok.text)
    except ValueError:
        raise ToolpathError(source, lineno, tok.col, f"{tok.name}={tok.text} is not a number") from None
    problem = usable(value)
    if problem:
        raise ToolpathError(source, lineno, tok.col, f"{tok.name}{tok.text} {problem}")
    return value


@dataclass
class ModalState:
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


@dataclass
class LineWords:
    """What the words of one ISO line ask for (file units): the target, an arc's centre
    (I, J, K) or radius, a tool vector and the column of its first word, the motion G
    word, and whether the line moves, names an arc, switches tool vectors on or is a
    reference move (G28, G30, G53)."""
    target: list
    centre: list = field(default_factory=lambda: [None] * 3)
    radius: float | None = None
    vector: list | None = None
    vector_col: int | None = None
    motion: str | None = None
    moved: bool = False
    arc_words: bool = False
    switched_on: bool = False
    reference: bool = False
    ijk: dict = field(default_factory=dict)
