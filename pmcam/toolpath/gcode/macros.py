"""A line's variables done before its words are read: assignments made, values put in.

- RS274/NGC and Fanuc: ``#1 = 5``, ``#<_depth> = [#1 * 2]`` (on a line, every value is read
  before any assignment of the line takes effect, as LinuxCNC); a word's value that is a
  parameter, a bracketed expression or a function (``X#1``, ``Z-[#2 + 1]``, ``XSIN[30]``) is put
  in as its number;
- Heidenhain: ``Q1 = Q2 * 3`` and ``FN 0: Q1 = +5`` .. ``FN 5: Q1 = SQRT +Q2``; a word's ``+Q1`` or
  ``-Q1`` is put in as its number.

Named parameters of RS274/NGC without a leading underscore are local to a subprogram call
(:mod:`pmcam.toolpath.gcode.program` saves and restores them). Text in, text out, columns
kept where the number is no longer than what it replaces.
"""

from __future__ import annotations

import re

import numpy as np

from pmcam.errors import ToolpathError
from pmcam.toolpath.gcode.expressions import Variables, evaluate

_FUNCTION = re.compile(r"(ABS|ACOS|ASIN|ATAN|COS|EXP|FIX|FUP|LN|ROUND|SIN|SQRT|TAN|EXISTS)\s*\[", re.IGNORECASE)
_Q_LINE = re.compile(r"^\s*(?:\d+\s+)?(?:FN\s*(?P<fn>\d+)\s*:\s*)?(?P<name>Q[LR]?\d+)\s*=\s*(?P<expr>.*?)\s*$",
                     re.IGNORECASE)
_FN = re.compile(r"^\s*(?:\d+\s+)?(?P<fn>FN)\s*(?P<n>\d+)", re.IGNORECASE)
_Q_VALUE = re.compile(r"(?<=[A-Z])\s*(?P<sign>[+-])?\s*(?P<q>Q[LR]?\d+)\b", re.IGNORECASE)


def number(value: float) -> str:
    """A value as the plain decimal the tokenizer reads, every digit of the float kept."""
    return np.format_float_positional(value, trim="-", unique=True)


def _matching(text: str, i: int, source, lineno) -> int:
    """The index after the bracket that closes the one at ``text[i]``."""
    depth = 0
    for j in range(i, len(text)):
        depth += {"[": 1, "]": -1}.get(text[j], 0)
        if depth == 0:
            return j + 1
    raise ToolpathError(source, lineno, i + 1, "a '[' is not closed on its line")


def _value_end(text: str, i: int, source, lineno) -> int:
    """The index after the real value (number, parameter, bracket or function) at ``i``."""
    while i < len(text) and text[i] in " \t":
        i += 1
    if i >= len(text):
        raise ToolpathError(source, lineno, i + 1, "a value is missing at the end of the line")
    ch = text[i]
    if ch in "+-":
        return _value_end(text, i + 1, source, lineno)
    if ch == "[":
        return _matching(text, i, source, lineno)
    if ch == "#":
        if i + 1 < len(text) and text[i + 1] == "<":
            end = text.find(">", i)
            if end < 0:
                raise ToolpathError(source, lineno, i + 1, "a '#<' name is not closed by '>'")
            return end + 1
        return _value_end(text, i + 1, source, lineno)
    m = _FUNCTION.match(text, i)
    if m:
        end = _matching(text, m.end() - 1, source, lineno)
        if m.group(1).upper() == "ATAN" and text[end:end + 2] == "/[":
            end = _matching(text, end + 1, source, lineno)
        return end
    m = re.compile(r"\d+\.?\d*|\.\d+").match(text, i)
    if not m:
        raise ToolpathError(source, lineno, i + 1, f"{text[i]!r} is not a value")
    return m.end()


def expand_ngc(source, lineno, text: str, variables: Variables) -> str:
    """RS274/NGC's parameters on one line (comments already blanked; module docstring)."""
    if "#" not in text and "[" not in text:
        return text
    out, sets, i = [], [], 0
    while i < len(text):
        ch = text[i]
        if ch == "#":                                   # an assignment: #ref = value
            ref_end = _value_end(text, i, source, lineno)
            eq = ref_end
            while eq < len(text) and text[eq] in " \t":
                eq += 1
            if eq >= len(text) or text[eq] != "=":
                raise ToolpathError(source, lineno, i + 1, "a parameter outside a value (#n = value sets one)")
            end = _value_end(text, eq + 1, source, lineno)
            sets.append((_reference(source, lineno, text[i:ref_end], i + 1, variables),
                         evaluate(source, lineno, text[eq + 1:end], eq + 2, variables)))
            out.append(" " * (end - i))
            i = end
        elif ch.isalpha() and not (i and text[i - 1].isalpha()):
            j = i + 1
            while j < len(text) and text[j] in " \t":
                j += 1
            if j < len(text) and (text[j] in "#[" or (text[j] in "+-" and j + 1 < len(text) and text[j + 1] in "#[")
                                  or (_FUNCTION.match(text, j) and not text[i + 1:j].strip())):
                end = _value_end(text, j, source, lineno)
                value = number(evaluate(source, lineno, text[j:end], j + 1, variables))
                out.append(ch + value.ljust(end - i - 1))
                i = end
            else:
                out.append(ch)
                i += 1
        else:
            out.append(ch)
            i += 1
    for name, value in sets:
        variables.set(name, value)
    return "".join(out)


def _reference(source, lineno, ref: str, col: int, variables: Variables) -> str:
    """The parameter a reference names: ``#<name>``, or ``#n`` with n possibly computed."""
    if ref.startswith("#<"):
        return "#<" + ref[2:-1].strip().lower() + ">"
    n = evaluate(source, lineno, ref[1:], col + 1, variables)
    if n != int(n) or not 1 <= n <= 99999:
        raise ToolpathError(source, lineno, col, f"#{n:g} is not a parameter number")
    return f"#{int(n)}"


def heidenhain_assignment(source, lineno, text: str, variables: Variables) -> bool:
    """A Q-parameter assignment (``Q1 = Q2 * 3``, ``FN 1: Q1 = +Q2 + +3``) done; False where the line is none."""
    fn = _FN.match(text)
    if fn and fn.group("n") not in ("0", "1", "2", "3", "4", "5"):
        raise ToolpathError(source, lineno, fn.start("fn") + 1, f"FN {fn.group('n')} is not understood by pmcam "
                            "(it reads FN 0 to FN 5, the arithmetic)")
    m = _Q_LINE.match(text)
    if not m:
        return False
    expr, fn, col = m.group("expr"), m.group("fn"), m.start("expr") + 1
    if fn == "4":                                  # FN 4's DIV is a real division
        expr = re.sub(r"\bDIV\b", "/", expr, flags=re.IGNORECASE)
    elif fn == "5":
        expr = "SQRT(" + re.sub(r"^\s*SQRT\s*", "", expr, flags=re.IGNORECASE) + ")"
    variables.set(m.group("name").upper(), evaluate(source, lineno, expr, col, variables))
    return True


def expand_q(source, lineno, text: str, variables: Variables) -> str:
    """Heidenhain's ``X+Q1`` / ``X-Q1`` values put in (module docstring)."""
    if "Q" not in text.upper():
        return text

    def put(m):
        value = variables.get(m.group("q").upper(), True)
        if m.group("sign") == "-":
            value = -value
        return number(value) if value < 0 else "+" + number(value)
    return _Q_VALUE.sub(put, text)
