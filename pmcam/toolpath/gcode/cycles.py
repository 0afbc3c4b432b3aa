"""Drilling cycles expanded into the moves the control makes, along the program's Z (in a
tilted plane: the plane's normal, the tool axis).

One hole at (x, y), from the tool at height ``z_now``:

1. rapid in X Y at the height it stands at (first up to the clearance plane ``r`` if below it);
2. rapid down to ``r``;
3. feed to the bottom, in pecks of ``peck`` where given: after each, back to ``r`` at rapid and
   rapid down to ``rapid_gap`` above the depth reached (``full_retract``), or a short rapid
   retract by ``chip_break`` (chip breaking);
4. rapid up to ``retract``.

The dialects' cycles as this reads them (file units):

- ISO (LinuxCNC, Fanuc): ``G81``/``G82`` (a dwell is no move), ``G83`` (pecks, full retract),
  ``G73`` (pecks, chip breaking), with ``R`` the clearance plane, ``Z`` the bottom, ``Q`` the
  peck, ``G98`` back to the height before the cycle (at least ``R``) or ``G99`` to ``R`` (the default, as
  LinuxCNC's rs274); a
  rapid re-entry and a chip-breaking retract of 0.010 inch (0.254 mm), as LinuxCNC;
- Sinumerik ``CYCLE81``/``CYCLE82(RTP, RFP, SDIS, DP, DPR, ..)`` and ``CYCLE83(RTP, RFP, SDIS,
  DP, DPR, FDEP, FDPR, DAM, DTB, DTS, FRF, VARI)``: the clearance plane RFP + SDIS, the bottom
  RFP - DPR where DPR is given, else DP; back to RTP; pecks from the first depth (FDEP, or
  RFP - FDPR), each DAM less than the last, but not less than DAM; VARI 1 back to the
  clearance plane between pecks, else a chip-breaking retract of 1 mm;
- Heidenhain ``CYCL DEF 200 DRILLING``: the clearance plane Q203 + Q200, the bottom Q203 +
  Q201, pecks of Q202 counted from the surface Q203 with a full retract, back to
  Q203 + max(Q200, Q204), fed at Q206.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Drill:
    """One drilling cycle's moves along Z (module docstring), file units."""
    r: float                        # the clearance plane
    bottom: float
    retract: float                  # where the tool goes after the hole
    peck: float | None = None       # the first infeed (None: one feed to the bottom)
    full_retract: bool = True       # back to r between pecks, else a chip-breaking retract
    chip_break: float = 0.0
    rapid_gap: float = 0.0          # how far above the depth reached a rapid re-entry stops
    degression: float = 0.0         # how much less each peck is than the last (Sinumerik DAM)
    start: float | None = None      # the level the pecks count from (None: r; Heidenhain: the surface)

    def moves(self, x: float, y: float, z_now: float) -> list[tuple[tuple, bool]]:
        """The moves of one hole at (x, y) from the height ``z_now`` (at least ``r``: the
        reader rises to ``r`` before the first hole): (point (3,), rapid) each."""
        out = [((x, y, z_now), True)]
        if z_now != self.r:
            out.append(((x, y, self.r), True))
        out += self._down(x, y)
        out.append(((x, y, self.retract), True))
        return out

    def _down(self, x, y) -> list:
        level = self.r if self.start is None else self.start
        if self.peck is None or self.peck <= 0 or level - self.peck <= self.bottom:
            return [((x, y, self.bottom), False)]
        out, reached, target, peck = [], self.r, level, self.peck
        while reached > self.bottom:
            if self.full_retract and reached < self.r:       # back down, short of the depth reached
                out.append(((x, y, min(reached + self.rapid_gap, self.r)), True))
            target = max(target - peck, self.bottom)
            out.append(((x, y, target), False))
            reached = target
            if reached <= self.bottom:
                break
            out.append(((x, y, self.r if self.full_retract else reached + self.chip_break), True))
            if self.degression > 0:
                peck = max(peck - self.degression, self.degression)
        return out
