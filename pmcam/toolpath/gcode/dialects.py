"""Which dialect a G-code program is written in, from its content (``--format`` names one
instead): the signs each control's programs carry in their first lines."""

from __future__ import annotations

import re

from pmcam.errors import ToolpathError
from pmcam.toolpath.gcode.words import strip_comments

#: G-code dialects (``--format``); "gcode" reads any of them.
DIALECTS = ("gcode", "sinumerik", "heidenhain", "fanuc", "linuxcnc", "iso")
#: (dialect, sign, whether the sign is read on the raw line; else on the code, comments blanked)
_SIGNS = (("heidenhain", re.compile(r"^\s*\d*\s*BEGIN\s+PGM\b", re.I), False),
          ("sinumerik", re.compile(r"\b(TRAORI|TRAFOOF|MCALL|CYCLE\d+\s*\(|DEF\s+(REAL|INT)|SUPA|ORIWKS|ORIAXES|SOFT|FFWON)"
                                   r"|(?<![#\w<])[A-Z_][A-Z0-9_]*=\S", re.I), False),
          ("sinumerik", re.compile(r"\bG64[1-4]?\b.*;", re.I), True),       # G64 ;comment
          ("linuxcnc", re.compile(r"^\s*o\s*(<[^>]*>|\d+)\s+(sub|call|if|while|repeat|do)\b|#<|\bM4(28|29)\b", re.I),
           False),
          ("fanuc", re.compile(r"^\s*[O:]\d+\b|\bG43\.[45]\b|\bG68\.2\b|\bM98\b|#\d+\s*=", re.I), False))


def _code(text: str) -> str:
    """A line's code, its comments blanked (a Sinumerik expression's parentheses kept)."""
    try:
        return strip_comments("", 0, text)
    except ToolpathError:             # (an unclosed comment: the reader names it; here the line as it is)
        return text


def detect_dialect(handle, lines: int = 500) -> str:
    """The dialect a program is written in, from its first ``lines`` (the handle is rewound):
    ``BEGIN PGM`` Heidenhain; TRAORI, MCALL, CYCLE..( ), DEF REAL, NAME= Sinumerik; o-words,
    ``#<name>``, M428 LinuxCNC; O numbers, G43.4/G43.5, G68.2, M98, ``#1 =`` Fanuc; else ISO.
    Signs are read outside comments (a comment's "soft" is no Sinumerik SOFT)."""
    found = "iso"
    for _, text in zip(range(lines), handle):
        code = _code(text)
        for dialect, sign, raw in _SIGNS:
            if sign.search(text if raw else code):
                found = dialect
                break
        if found != "iso":
            break
    handle.seek(0)
    return found
