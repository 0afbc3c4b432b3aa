"""Numeric variables and their arithmetic, as posts use them, for every dialect:

- RS274/NGC (LinuxCNC) and Fanuc macro B: ``#1``, ``#<name>``, ``#[expr]``; ``#1 = 5``; values
  ``X#1``, ``X[#1 * 2 + 1]``, ``XSIN[30]``, ``ATAN[y]/[x]``; operators ``**``, ``* / MOD``,
  ``+ -``, ``EQ NE GT GE LT LE``, ``AND OR XOR``; an unset numbered parameter reads 0;
- Sinumerik: ``R1``, ``R[1]``, names declared by ``DEF REAL`` or set as ``_NAME=..``; values
  ``X=R1*2``, ``Z=_Z_HOME``; ``( )``, ``+ - * /``, ``DIV MOD``, ``== <> > < >= <=``, ``SIN( )``,
  ``ATAN2( , )``, ``POT( )`` ...;
- Heidenhain: ``Q1``, ``QL1``, ``QR1``; ``Q1 = Q2 * 3``, ``FN 0: Q1 = +5``, ``FN 1: Q1 = +Q2 + +3``
  (the arithmetic FN 0 to FN 5); values ``X+Q1``, ``X-Q1``.

Trigonometry in degrees, as the controls. Every failure is a :class:`ToolpathError` naming
the file, line and column (an unknown name, a division by zero, a value beyond 1e9, a
malformed expression). No value leaves here that is not finite.
"""

from __future__ import annotations

import math
import re

from pmcam.errors import ToolpathError

_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:E[+-]?\d+)?(?![A-Z_]))|(?P<name>[A-Z_][A-Z0-9_]*)"
                    r"|(?P<ref>#<[^>]*>|#)|(?P<op>\*\*|==|<>|>=|<=|[-+*/()\[\],<>=:]))", re.IGNORECASE)
_DEG = math.pi / 180
_FUNCTIONS = {
    "SIN": lambda x: math.sin(x * _DEG), "COS": lambda x: math.cos(x * _DEG), "TAN": lambda x: math.tan(x * _DEG),
    "ASIN": lambda x: math.asin(x) / _DEG, "ACOS": lambda x: math.acos(x) / _DEG,
    "ATAN": lambda x: math.atan(x) / _DEG, "SQRT": math.sqrt, "ABS": abs, "EXP": math.exp, "LN": math.log,
    "ROUND": lambda x: float(math.floor(x + 0.5)), "FIX": lambda x: float(math.floor(x)),
    "FUP": lambda x: float(math.ceil(x)), "TRUNC": lambda x: float(math.trunc(x)),
    "SQR": lambda x: x * x, "POT": lambda x: x * x,
}
#: binary operators by precedence, lowest first
_BINARY = [({"OR", "XOR"}, None), ({"AND"}, None),
           ({"EQ", "NE", "GT", "GE", "LT", "LE", "==", "<>", ">", ">=", "<", "<="}, None),
           ({"+", "-"}, None), ({"*", "/", "MOD", "DIV"}, None), ({"**"}, None)]
_COMPARE = {"EQ": "==", "NE": "<>", "GT": ">", "GE": ">=", "LT": "<", "LE": "<="}
LIMIT = 1e9


class Variables:
    """A program's variables by name (``#1``, ``#<name>``, ``R1``, ``_NAME``, ``Q1``), one
    table for the program; ``declared`` names a program has set or declared (Sinumerik)."""

    def __init__(self):
        self.values: dict[str, float] = {}

    def get(self, name: str, numbered_default: bool) -> float | None:
        if name in self.values:
            return self.values[name]
        return 0.0 if numbered_default else None

    def set(self, name: str, value: float) -> None:
        self.values[name] = value


class Expression:
    """One expression's tokens, parsed and evaluated on the spot (recursive descent)."""

    def __init__(self, source, lineno, text: str, start_col: int, variables: Variables):
        self.source, self.lineno, self.variables = source, lineno, variables
        self.toks, pos = [], 0
        while pos < len(text) and text[pos:].strip():
            m = _TOKEN.match(text, pos)
            if m is None or m.end() == pos:
                self.fail(start_col + pos + len(text[pos:]) - len(text[pos:].lstrip()), f"{text[pos:].strip()[0]!r} "
                          "is not understood in an expression")
            kind = m.lastgroup
            self.toks.append((kind, m.group(kind).upper() if kind != "ref" else m.group(kind), start_col + m.start(kind)))
            pos = m.end()
        self.i = 0
        self.end_col = start_col + len(text)

    def fail(self, col, problem):
        raise ToolpathError(self.source, self.lineno, col, problem)

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else ("end", "", self.end_col)

    def take(self, value=None):
        tok = self.peek()
        if value is not None and tok[1] != value:
            self.fail(tok[2], f"expected {value!r} in the expression, found {tok[1] or 'its end'!r}")
        self.i += 1
        return tok

    def value(self) -> float:
        """The whole text as one expression."""
        v = self.binary(0)
        if self.i < len(self.toks):
            self.fail(self.peek()[2], f"{self.peek()[1]!r} after the end of the expression")
        return v

    def binary(self, level: int) -> float:
        if level == len(_BINARY):
            return self.unary()
        left = self.binary(level + 1)
        ops = _BINARY[level][0]
        while self.peek()[1] in ops and self.peek()[0] in ("op", "name"):
            _, op, col = self.take()
            right = self.binary(level + 1) if op != "**" else self.binary(level)
            left = self.apply(op, left, right, col)
        return left

    def apply(self, op, a, b, col) -> float:
        op = _COMPARE.get(op, op)
        try:
            out = {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b, "/": lambda: a / b,
                   "DIV": lambda: float(math.trunc(a / b)), "MOD": lambda: math.fmod(a, b) if a * b >= 0 else a % b,
                   "**": lambda: a ** b, "==": lambda: float(a == b), "<>": lambda: float(a != b),
                   ">": lambda: float(a > b), ">=": lambda: float(a >= b), "<": lambda: float(a < b),
                   "<=": lambda: float(a <= b), "AND": lambda: float(bool(a) and bool(b)),
                   "OR": lambda: float(bool(a) or bool(b)), "XOR": lambda: float(bool(a) != bool(b))}[op]()
        except (ZeroDivisionError, OverflowError, ValueError):
            self.fail(col, f"{op} of {a:g} and {b:g} has no value")
        return self.finite(out, col)

    def finite(self, v, col) -> float:
        if isinstance(v, complex) or not math.isfinite(v) or abs(v) > LIMIT:
            self.fail(col, f"the expression's value {v} is not a finite number within 1e9")
        return float(v)

    def unary(self) -> float:
        kind, text, col = self.peek()
        if text in ("-", "+"):
            self.take()
            v = self.unary()
            return -v if text == "-" else v
        return self.atom()

    def atom(self) -> float:
        kind, text, col = self.take()
        if kind == "num":
            return self.finite(float(text), col)
        if text in ("[", "("):
            v = self.binary(0)
            self.take("]" if text == "[" else ")")
            return v
        if kind == "ref":
            return self.parameter(text, col)
        if kind == "name":
            return self.name(text, col)
        self.fail(col, f"{text or 'the end'!r} where a value is expected")

    def parameter(self, text, col) -> float:
        if text.startswith("#<"):
            name = "#<" + text[2:-1].strip().lower() + ">"
            v = self.variables.get(name, False)
            if v is None:
                self.fail(col, f"the parameter {text} is read before it is set")
            return v
        number = self.atom()                    # #1, #[expr], ##2
        if number != int(number) or not 0 <= number <= 99999:
            self.fail(col, f"#{number:g} is not a parameter number")
        return self.variables.get(f"#{int(number)}", True)

    def name(self, text, col) -> float:
        if text in _FUNCTIONS or text in ("ATAN2", "EXISTS"):
            if self.peek()[1] not in ("[", "("):
                self.fail(col, f"{text} needs its argument in brackets")
            close = "]" if self.take()[1] == "[" else ")"
            args = [self.binary(0)]
            if text == "ATAN2" and self.peek()[1] == ",":
                self.take()
                args.append(self.binary(0))
            self.take(close)
            if text == "ATAN" and self.peek()[1] == "/" and self.i + 1 < len(self.toks) and self.toks[self.i + 1][1] == "[":
                self.take()
                self.take("[")
                args.append(self.binary(0))
                self.take("]")
            try:
                v = math.atan2(*args) / _DEG if len(args) == 2 else _FUNCTIONS[text](args[0])
            except (ValueError, OverflowError, KeyError):
                self.fail(col, f"{text} of {', '.join(f'{a:g}' for a in args)} has no value")
            return self.finite(v, col)
        if re.fullmatch(r"R\d+", text) or re.fullmatch(r"Q[LR]?\d+", text):
            return self.variables.get(text, True)
        if text == "R" and self.peek()[1] == "[":           # R[expr]
            self.take()
            n = self.binary(0)
            self.take("]")
            return self.variables.get(f"R{int(n)}", True)
        if text in ("TRUE", "FALSE"):
            return float(text == "TRUE")
        v = self.variables.get(text, False)
        if v is None:
            self.fail(col, f"{text} is not a variable the program has set or declared")
        return v


def evaluate(source, lineno, text: str, col: int, variables: Variables) -> float:
    """The value of the expression ``text`` (starting at 1-based column ``col``)."""
    return Expression(source, lineno, text, col, variables).value()
