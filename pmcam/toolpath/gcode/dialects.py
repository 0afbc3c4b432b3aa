"""Which dialect a G-code program is written in, from its content (``--format`` names one
instead): the signs each control's programs carry in their first lines."""

from __future__ import annotations

import re

#: G-code dialects (``--format``); "gcode" reads any of them.
DIALECTS = ("gcode", "sinumerik", "heidenhain", "fanuc", "linuxcnc", "iso")
_SIGNS = (("heidenhain", re.compile(r"^\s*\d*\s*BEGIN\s+PGM\b", re.I)),
          ("sinumerik", re.compile(r"\b(TRAORI|TRAFOOF|MCALL|CYCLE\d+\s*\(|DEF\s+(REAL|INT)|SUPA|G64[1-4]?\b.*;|"
                                   r"ORIWKS|ORIAXES|SOFT|FFWON|\w+=\S)", re.I)),
          ("linuxcnc", re.compile(r"^\s*o\s*(<[^>]*>|\d+)\s+(sub|call|if|while|repeat|do)\b|#<|\bM4(28|29)\b", re.I)),
          ("fanuc", re.compile(r"^\s*[O:]\d+\b|\bG43\.[45]\b|\bG68\.2\b|\bM98\b|#\d+\s*=", re.I)))


def detect_dialect(handle, lines: int = 500) -> str:
    """The dialect a program is written in, from its first ``lines`` (the handle is rewound):
    ``BEGIN PGM`` Heidenhain; TRAORI, MCALL, CYCLE..( ), DEF REAL, NAME= Sinumerik; o-words,
    ``#<name>``, M428 LinuxCNC; O numbers, G43.4/G43.5, G68.2, M98, ``#1 =`` Fanuc; else ISO."""
    found = "iso"
    for _, text in zip(range(lines), handle):
        for dialect, sign in _SIGNS:
            if sign.search(text.split(";")[0] if dialect != "sinumerik" else text):
                found = dialect
                break
        if found != "iso":
            break
    handle.seek(0)
    return found
