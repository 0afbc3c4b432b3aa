"""A program's lines in the order its control executes them: subprograms and labels inside
the file, repeats and conditions.

- RS274/NGC (LinuxCNC): ``o100 sub`` .. ``o100 endsub``, ``o100 call [a] [b]`` (arguments into
  ``#1``, ``#2`` .., local to the call), ``return``, ``if``/``elseif``/``else``/``endif``,
  ``while``/``endwhile``, ``do``/``while``, ``repeat [n]``/``endrepeat``, ``break``, ``continue``;
- Fanuc: ``O1000`` starts a subprogram, ``M98 P1000 [L n]`` calls it n times, ``M99`` returns
  (in the main program it ends it);
- Heidenhain: ``LBL 1`` (or ``LBL "name"``) .. ``LBL 0``, ``CALL LBL 1`` (a subprogram, to its
  ``LBL 0``) and ``CALL LBL 1 REP n`` (the section from ``LBL 1`` to the call, n more times).

A file with none of these is streamed line by line; one with any of them is held whole (a
call may jump to a label anywhere). A call of a subprogram in another file is refused by
name. Lines are yielded as (1-based line number, text); an endless loop stops after
:data:`MOST_JUMPS` jumps back (loops' turns and calls) with a located error.
"""

from __future__ import annotations

import re

from pmcam.errors import ToolpathError
from pmcam.toolpath.gcode.expressions import Variables, evaluate

#: The most jumps back (a loop's turn, a call, a repeat) a program may make: an endless loop
#: is refused, not run for ever.
MOST_JUMPS = 200_000
MOST_DEPTH = 64

_O_WORD = re.compile(r"^\s*(?:N\d+\s*)?O\s*(?P<label><[^>]*>|\d+)\s*(?P<kw>[A-Z]+)?(?P<rest>.*)$", re.IGNORECASE)
_M98 = re.compile(r"^\s*(?:N\d+\s*)?M0*98\s*P\s*(?P<p>\d+)\s*(?:L\s*(?P<l>\d+))?\s*$", re.IGNORECASE)
_M99 = re.compile(r"^\s*(?:N\d+\s*)?M0*99\s*(?:P\s*\d+\s*)?$", re.IGNORECASE)
_LBL = re.compile(r"^\s*(?:\d+\s+)?LBL\s+(?P<label>\"[^\"]*\"|\w+)\s*$", re.IGNORECASE)
_CALL_LBL = re.compile(r"^\s*(?:\d+\s+)?CALL\s+LBL\s+(?P<label>\"[^\"]*\"|\w+)(?:\s+REP\s*(?P<rep>\d+)(?:\s*/\s*\d+)?)?\s*$",
                       re.IGNORECASE)
_HELD = re.compile(r"^\s*(?:N\d+\s*)?(?:O\s*(?:<[^>]*>|\d+)\s*(?:SUB|IF|WHILE|DO|REPEAT|CALL)\b|[O:]\d+\s*(?:\(.*)?$"
                   r"|M0*9[89]\b)|^\s*(?:\d+\s+)?(?:LBL|CALL\s+LBL)\b", re.IGNORECASE)


_COMMENT = re.compile(r"\([^)]*\)|;.*$")
_PROGRAM_NUMBER = re.compile(r"^\s*[O:]\s*(\d+)\s*$", re.IGNORECASE)


def _local(name: str) -> bool:
    """An RS274/NGC named parameter local to its call (``#<name>``, not ``#<_name>``)."""
    return name.startswith("#<") and not name.startswith("#<_")


def _comment_free(text: str) -> str:
    return _COMMENT.sub("", text)


class Program:
    """The lines of one program, executed (module docstring)."""

    def __init__(self, handle, source: str, variables: Variables):
        self.source, self.variables = source, variables
        self.lines = None
        held = any(_HELD.search(_comment_free(line)) for line in handle)
        handle.seek(0)
        if held:
            self.lines = [line.rstrip("\r\n") for line in handle]
        self.handle = handle

    def fail(self, lineno, problem, col=1):
        raise ToolpathError(self.source, lineno, col, problem)

    def __iter__(self):
        if self.lines is None:
            for lineno, raw in enumerate(self.handle, start=1):
                yield lineno, raw.rstrip("\r\n")
            return
        yield from _Run(self).run()


class _Run:
    """One execution of a held program: a program counter and a stack of calls and loops."""

    def __init__(self, program: Program):
        self.p, self.lines = program, program.lines
        self.calls: list = []               # (return index, saved locals, kind)
        self.loops: list = []               # (label, start index, kind, count left)
        self.subs = self._labels()

    def _labels(self) -> dict:
        out = {}
        for i, line in enumerate(self.lines):
            text = _comment_free(line)
            m = _O_WORD.match(text)
            if m and (m.group("kw") or "").upper() == "SUB":
                out["o" + m.group("label").lower()] = i
            elif _PROGRAM_NUMBER.match(text) and not (m and m.group("kw")):
                out["O" + str(int(re.findall(r"\d+", text)[0]))] = i
            elif (lbl := _LBL.match(text)) and lbl.group("label") != "0":
                out["LBL" + lbl.group("label").upper()] = i
        return out

    def run(self):
        i, jumps = 0, 0
        while 0 <= i < len(self.lines):
            text = _comment_free(self.lines[i])
            jump = self.control(i, text)
            if jump is None:
                yield i + 1, self.lines[i]
                i += 1
                continue
            if jump == "end":
                return
            if jump <= i:
                jumps += 1
                if jumps > MOST_JUMPS:
                    self.p.fail(i + 1, f"the program jumps back more than {MOST_JUMPS:,} times (an endless loop?)")
            i = jump

    def control(self, i: int, text: str):
        """The index to go on at where line i is a control line, "end", or None."""
        if (m := _O_WORD.match(text)) and m.group("kw"):
            return self.o_word(i, "o" + m.group("label").lower(), m.group("kw").upper(), m.group("rest"))
        if m := _M98.match(text):
            return self.call(i, "O" + str(int(m.group("p"))), int(m.group("l") or 1), "fanuc")
        if _M99.match(text):
            return self.back(i, "fanuc")
        if m := _CALL_LBL.match(text):
            label = "LBL" + m.group("label").upper()
            if m.group("rep") is not None:
                return self.repeat_section(i, label, int(m.group("rep")))
            return self.call(i, label, 1, "heidenhain")
        if m := _LBL.match(text):
            if m.group("label") == "0":
                return self.back(i, "heidenhain")
            return i + 1
        if _PROGRAM_NUMBER.match(text):
            return i + 1 if not self.calls else None
        return None

    def value(self, i, text) -> float:
        return evaluate(self.p.source, i + 1, text, 1, self.p.variables)

    def call(self, i, label, times, kind):
        if label not in self.subs:
            self.p.fail(i + 1, f"{label[3:] if kind == 'heidenhain' else label} is called but not defined in "
                        "this file (a call of another file is not understood by pmcam)")
        if len(self.calls) >= MOST_DEPTH:
            self.p.fail(i + 1, f"subprogram calls nest deeper than {MOST_DEPTH}")
        if times < 1:
            return i + 1
        self.calls.append([i + 1, None, kind, times - 1, self.subs[label]])
        return self.subs[label] + 1

    def back(self, i, kind):
        if not self.calls:
            return "end"                     # M99 in the main program: its end
        frame = self.calls[-1]
        if frame[3] > 0:                     # M98 .. L n: the subprogram again
            frame[3] -= 1
            return frame[4] + 1
        self.calls.pop()
        if frame[1] is not None:
            values = self.p.variables.values
            for key in [k for k in values if _local(k)]:
                del values[key]
            values.update(frame[1])
        return frame[0]

    def repeat_section(self, i, label, rep):
        key = ("rep", i)
        left = next((loop for loop in self.loops if loop[0] == key), None)
        if left is None:
            if label not in self.subs:
                self.p.fail(i + 1, f"CALL LBL {label[3:]}: no such label before the call")
            left = [key, self.subs[label], "rep", rep]
            self.loops.append(left)
        if left[3] > 0:
            left[3] -= 1
            return left[1] + 1
        self.loops.remove(left)
        return i + 1

    def o_word(self, i, label, kw, rest):
        handlers = {"SUB": self.o_sub, "ENDSUB": self.o_return, "RETURN": self.o_return, "CALL": self.o_call,
                    "IF": self.o_if, "ELSEIF": self.o_skip_to_endif, "ELSE": self.o_skip_to_endif, "ENDIF": self.o_next,
                    "WHILE": self.o_while, "ENDWHILE": self.o_endwhile, "DO": self.o_next, "REPEAT": self.o_repeat,
                    "ENDREPEAT": self.o_endrepeat, "BREAK": self.o_break, "CONTINUE": self.o_continue}
        if kw not in handlers:
            self.p.fail(i + 1, f"o-word {kw.lower()} is not understood by pmcam")
        return handlers[kw](i, label, rest)

    def o_next(self, i, label, rest):
        return i + 1

    def o_sub(self, i, label, rest):
        return self.find(i, label, ("ENDSUB",)) + 1          # a definition is skipped where it stands

    def o_return(self, i, label, rest):
        if not self.calls:
            self.p.fail(i + 1, f"{label} {'endsub' if 'END' in rest.upper() else 'return'} outside a call")
        self.calls[-1][3] = 0
        return self.back(i, "ngc")

    def o_call(self, i, label, rest):
        if label not in self.subs:
            self.p.fail(i + 1, f"{label} call: the subprogram is not defined in this file (a call of another "
                        "file is not understood by pmcam)")
        args = [self.value(i, a) for a in re.findall(r"\[[^\[\]]*(?:\[[^\[\]]*\][^\[\]]*)*\]", rest)]
        values = self.p.variables.values
        saved = {f"#{n}": values.get(f"#{n}", 0.0) for n in range(1, 31)}
        saved |= {k: v for k, v in values.items() if _local(k)}      # named without _: local to a call
        target = self.call(i, label, 1, "ngc")
        self.calls[-1][1] = saved
        for key in [k for k in values if _local(k)]:
            del values[key]
        for n in range(1, 31):
            values[f"#{n}"] = args[n - 1] if n <= len(args) else 0.0
        return target

    def condition(self, i, rest) -> bool:
        if not rest.strip():
            self.p.fail(i + 1, "a condition in brackets is missing")
        return self.value(i, rest) != 0.0

    def o_if(self, i, label, rest):
        j = i
        while True:
            if self.condition(j, _O_WORD.match(_comment_free(self.lines[j])).group("rest")):
                return j + 1
            j = self.find(j, label, ("ELSEIF", "ELSE", "ENDIF"))
            kw = _O_WORD.match(_comment_free(self.lines[j])).group("kw").upper()
            if kw != "ELSEIF":
                return j + 1

    def o_skip_to_endif(self, i, label, rest):
        return self.find(i, label, ("ENDIF",)) + 1

    def o_while(self, i, label, rest):
        end = self.find(i, label, ("ENDWHILE",), also_do=True)
        if end is not None and _O_WORD.match(_comment_free(self.lines[end])).group("kw").upper() == "ENDWHILE":
            return i + 1 if self.condition(i, rest) else end + 1
        start = self.back_find(i, label, "DO")              # the while of a do .. while
        return start + 1 if self.condition(i, rest) else i + 1

    def o_endwhile(self, i, label, rest):
        return self.back_find(i, label, "WHILE")

    def o_repeat(self, i, label, rest):
        key = ("o", i)
        loop = next((lp for lp in self.loops if lp[0] == key), None)
        if loop is None:
            count = self.value(i, rest)
            loop = [key, i, "repeat", int(count)]
            self.loops.append(loop)
        if loop[3] > 0:
            loop[3] -= 1
            return i + 1
        self.loops.remove(loop)
        return self.find(i, label, ("ENDREPEAT",)) + 1

    def o_endrepeat(self, i, label, rest):
        return self.back_find(i, label, "REPEAT")

    def o_break(self, i, label, rest):
        end = self.find(i, label, ("ENDWHILE", "ENDREPEAT", "WHILE"))
        self.loops = [lp for lp in self.loops if not (lp[0][0] == "o" and lp[1] < i < end + 1)]
        return end + 1

    def o_continue(self, i, label, rest):
        return self.back_find(i, label, "WHILE", "REPEAT", "DO")

    def find(self, i, label, kws, also_do=False):
        """The index of the next line ``label KW`` for KW in ``kws``."""
        for j in range(i + 1, len(self.lines)):
            m = _O_WORD.match(_comment_free(self.lines[j]))
            if m and "o" + m.group("label").lower() == label and (m.group("kw") or "").upper() in kws:
                return j
        if also_do:
            return None
        self.p.fail(i + 1, f"{label} has no {' or '.join(k.lower() for k in kws)}")

    def back_find(self, i, label, *kws):
        for j in range(i - 1, -1, -1):
            m = _O_WORD.match(_comment_free(self.lines[j]))
            if m and "o" + m.group("label").lower() == label and (m.group("kw") or "").upper() in kws:
                return j
        self.p.fail(i + 1, f"{label} has no {' or '.join(k.lower() for k in kws)} before it")
