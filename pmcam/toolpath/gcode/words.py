"""The words of ISO G-code as pmcam's reader (:mod:`pmcam.toolpath.gcode.reader`)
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
SKIP_LINE = re.compile(r"\s*(?:\d+\s+)?(?P<what>TOOL\s+CALL|TOOL\s+DEF|BLK\s+FORM|\*)", re.IGNORECASE)
#: Heidenhain blocks refused whole (their arguments are no G-code words).
REFUSED_START = re.compile(r"\s*(?:\d+\s+)?(?P<word>FN|LBL|CALL)\b", re.IGNORECASE)
PROGRAM = re.compile(r"\s*(?:\d+\s+)?(?P<end>BEGIN|END)\s+PGM\b(?:\s+\S+)?(?:\s+(?P<unit>MM|INCH)\b)?",
                      re.IGNORECASE)

SKIP_G = {"4", "40", "43", "54", "55", "56", "57", "58", "59", "54.1", "61", "61.1", "64", "641", "642",
           "643", "644", "17.1", "5.1", "8", "9", "60", "601", "602", "500", "153", "15", "50.1", "13.1", "40.1",
           "15.1", "53.1", "49.1", "5.2", "10.6", "111", "112", "5", "5.1", "8.1", "187", "103"}
#: G words that change how the control follows the path, and take P, Q or R as settings
#: (Fanuc's G05.1 Q1 AI contour control, G05 P10000 high-precision mode, G08 P1 look-ahead;
#: Haas's G187 P2 E0.01 smoothing and G103 P1 look-ahead)
SETTING_G = {"5", "5.1", "8", "8.1", "4", "54.1", "10.6", "187", "103"}
#: G words whose axis words are no position of the toolpath (returns, machine coordinates)
REFERENCE_G = {"28", "30", "53", "28.1", "30.1"}
#: drilling cycles the reader expands, and the modes of their retract
CYCLE_G = {"73", "81", "82", "83"}
END_M = {"2", "30"}
SKIP_M = {"0", "1", "3", "4", "5", "6", "7", "8", "9", "10", "11", "12", "13", "17", "18", "19", "126",
           "127", "140", "141", "144", "145", "148", "149", "116", "117", "118", "136", "137", "120"}
#: Heidenhain M words whose block positions are machine coordinates (no row)
REFERENCE_M = {"91", "92"}
SKIP_WORDS = set("STDH")             # spindle speed, tool, tool offsets
SKIP_IDENTS = {"ORIWKS", "ORIMKS", "ORIVECT", "ORIAXES", "ORICONO", "ORIPLANE", "SOFT", "BRISK", "FFWON",
                "FFWOF", "CFTCP", "CFC", "CFIN", "COMPOF", "COMPCAD", "COMPCURV", "STOPRE", "MSG",
                "WORKPIECE", "UPATH", "SPATH", "DIAMOF", "STOP", "CYCLE832", "G642", "ORIEULER", "ORIRPY",
                "ORIVIRT1", "ORIVIRT2", "ORIRESET", "TOFRAME", "TCARR", "PAROT", "PAROTOF", "TOROT", "TOROTOF",
                "G64", "G601", "CUT3DC", "CUT3DF", "CUTCONON", "CUTCONOF", "SPOS", "DYNNORM", "DYNPOS", "DYNROUGH",
                "DYNSEMIFIN", "DYNFINISH", "FNORM", "FLIN", "FCUB", "CPRECON", "CPRECOF", "G17", "G18", "G19"}
REFUSED_IDENTS = {
    "CYCL": "a Heidenhain cycle", "LBL": "a Heidenhain label (subprogram)", "FN": "a Heidenhain Q-parameter function",
    "IF": "program logic", "WHILE": "program logic", "FOR": "program logic", "REPEAT": "program logic",
    "GOTO": "a jump", "GOTOF": "a jump", "GOTOB": "a jump", "GOTOC": "a jump", "DEF": "a variable definition",
    "PROC": "a subprogram", "MCALL": "a modal subprogram call", "EXTCALL": "a subprogram call",
    "RL": "cutter radius compensation", "RR": "cutter radius compensation",
    "CT": "a Heidenhain tangential circle", "CP": "a Heidenhain helix",
    "RND": "a Heidenhain rounding", "CHF": "a Heidenhain chamfer", "APPR": "a Heidenhain approach",
    "DEP": "a Heidenhain departure", "SCALE": "a frame scaling", "MIRROR": "a frame mirror",
    "ASCALE": "a frame scaling", "AMIRROR": "a frame mirror", "CIP": "a circle through a point",
    "POLY": "a polynomial", "BSPLINE": "a spline", "ASPLINE": "a spline",
    "CSPLINE": "a spline", "CALL": "a subprogram call",
    "FAUTO": "a feed from the tool table", "AUTO": "a feed from the tool table"}
REFUSED_G = {
    "41": "cutter radius compensation", "42": "cutter radius compensation", "41.2": "cutter radius compensation",
    "42.2": "cutter radius compensation", "73": "a canned cycle", "74": "a canned cycle", "76": "a canned cycle",
    "65": "a macro call", "66": "a macro call", "66.1": "a macro call", "67": "a macro call", "68": "a coordinate rotation",
    "51": "scaling", "51.1": "mirroring", "52": "a local coordinate shift",
    "92": "a position preset", "95": "feed per revolution", "16": "polar coordinates", "68.3": "a tilted work plane "
    "by the tool axis", "68.4": "a tilted work plane by the tool axis", "84": "a tapping cycle", "85": "a boring cycle",
    "86": "a boring cycle", "87": "a boring cycle", "88": "a boring cycle", "89": "a boring cycle",
    "10": "data setting", "12.1": "polar interpolation", "7.1": "cylindrical interpolation",
    "254": "a dynamic work offset", "255": "a dynamic work offset"}
REFUSED_M = {"98": "a subprogram call (with other words on its line)", "99": "a subprogram return (with other "
             "words on its line)", "198": "a subprogram call of another file", "97": "a local subprogram call"}
ROTARY = set("ABCUVW")
UNITS_G = {"20": "in", "70": "in", "700": "in", "21": "mm", "71": "mm", "710": "mm"}


@dataclass(frozen=True)
class Token:
    kind: str            # "word", "assign" or "ident"
    name: str            # upper case
    text: str            # the number or assigned value as written
    col: int             # 1-based column


def strip_comments(source, lineno, text: str, parentheses: bool = True) -> str:
    """The line with ( .. ) and ; comments blanked (columns kept). A '(' right after '=' or
    a name (Sinumerik's ``X=(R1+2)``, ``IC(5)``, ``SIN(30)``) opens an expression, not a comment;
    without ``parentheses`` (Sinumerik, Heidenhain) only ';' starts one."""
    if not parentheses:
        return text.split(";", 1)[0].ljust(len(text))
    out, depth, opened, expr = [], 0, 0, 0
    for col, ch in enumerate(text):
        if depth == 0 and ch == ";":
            break
        if depth == 0 and ch == "(" and (expr or _opens_expression(text, col)):
            expr += 1
            out.append(ch)
        elif depth == 0 and ch == ")" and expr:
            expr -= 1
            out.append(ch)
        elif ch == "(" and not expr:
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


def _opens_expression(text: str, col: int) -> bool:
    """Whether the '(' at ``col`` follows '=' or a name of two letters or more (``CYCLE81``,
    ``IC``, ``SIN``): an address and its number (``X1``, ``M30``) is followed by a comment."""
    before = text[:col].rstrip()
    return before.endswith("=") or re.search(r"(?:^|[^A-Z0-9_])[A-Z_]{2,}[A-Z0-9_]*$", before, re.IGNORECASE) is not None


def tokens(source: str, lineno: int, text: str) -> list[Token]:
    """The words of one G-code line whose comments are blanked (:func:`strip_comments`), a
    leading block number dropped."""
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
    """A G or M number as a code: G01 -> "1", G43.50 -> "43.5"; a number no control has (beyond
    1e6) comes back as written, a code no table knows."""
    value = float(text)
    if not abs(value) < 1e6:
        return text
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
    """The modal state of a G-code program as it is read, beside its geometry
    (:class:`pmcam.toolpath.gcode.motion.Motion`)."""
    motion: str = "1"                     # "0", "1", "2", "3", or a drilling cycle "81" ..
    plane: str = "17"
    incremental: bool = False
    units: str | None = None
    vector_mode: str | None = None        # the dialect whose tool vectors are on, or None
    tcp: bool = False                     # tool-centre-point control on: rotary words give the axis
    rotary_at_rest: bool = False          # rotaries positioned outside TCP (3+2): X Y Z need a plane
    inverse_time: bool = False            # G93
    feed_per_minute: float = math.nan     # the last F of G94, taken up again after G93
    arc_centres: str | None = None        # "absolute" (G90.1) or "incremental" (G91.1) where declared
    retract: str = "99"                   # drilling cycles' retract: "98" (initial height) or "99" (R, the
                                          # reference interpreter's default)
    drill: dict = field(default_factory=dict)       # the active drilling cycle's words
    modal_cycle: object = None            # Sinumerik MCALL's cycle, run at every position
    heidenhain_cycle: object = None       # the cycle CYCL DEF last defined
    circle_centre: tuple | None = None    # Heidenhain's CC (X, Y), program frame
    skipped: dict = field(default_factory=dict)
    unknown_start: list = field(default_factory=list)


@dataclass
class LineWords:
    """What the words of one ISO line ask for (file units): the target, an arc's centre
    (I, J, K) or radius, a tool vector and the column of its first word, rotary angles, the
    motion G word, and whether the line moves, names an arc, switches tool vectors on or is a
    reference move (G28, G30, G53, SUPA)."""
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
    rotary: dict = field(default_factory=dict)      # letter -> (value, column)
    given: set = field(default_factory=set)         # the axes X Y Z the line names
    inverse_f: float | None = None                  # F under G93 (1/min)
    words: dict = field(default_factory=dict)       # other addresses kept for what the line asks (Q, P, L)
    plane_words: str | None = None                  # a G word that makes X Y Z I J K a frame (68.2)
