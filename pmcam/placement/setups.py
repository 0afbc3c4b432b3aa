"""Several setups (``pmcam setup --setups``): a toolpath's cut rows shared among setups,
each its own placement (:mod:`pmcam.placement.search`), when one placement cannot hold them all.

:func:`find_setups` places one setup at a time for the cut rows still open (greedy: each
the best for those rows). Each setup keeps the rows one continuous choice reaches on it
(:func:`pmcam.placement.continuity.plannable_rows`): its toolpath, the rows in runs entered and left backed off along
the tool axis (:meth:`pmcam.toolpath.Toolpath.linked`), is resolved as ``pmcam plan`` will
resolve it, and what the resolution cannot follow goes back to the open rows. Rows are
0-based rows of the whole toolpath; lengths in the machine unit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pmcam.machine.model import Machine
from pmcam.placement.continuity import plannable_rows
from pmcam.resolve import ResolutionSettings
from pmcam.placement.frame import Bounds, cut_rows
from pmcam.placement.search import Placement, find_placement
from pmcam.toolpath import Toolpath


@dataclass
class Setup:
    """One setup: its placement and the rows (of the whole toolpath) it cuts."""
    placement: Placement
    rows: np.ndarray

    def linked(self, toolpath: Toolpath, retract: float) -> Toolpath:
        """The setup's toolpath: its rows of ``toolpath`` in runs of consecutive rows,
        entered and left backed off ``retract`` along the tool axis."""
        return toolpath.linked(self.rows, retract)[0]


@dataclass
class SetupPlan:
    setups: list
    unreachable: np.ndarray          # cut rows no setup could reach
    seconds: float
    last: Placement | None = None    # the last search's placement (its reports cover ``unreachable``)
    cut_off: dict = field(default_factory=dict)   # row -> RowReport: feasible, but no plan reached it


#: Searches in a row whose feasible rows no continuous choice reaches before the setups stop:
#: those rows are left out of the next search (another placement may reach the others).
EMPTY_SEARCHES = 2


def find_setups(machine: Machine, toolpath: Toolpath, count: int | None = None, bounds: Bounds | None = None,
                settings: ResolutionSettings = ResolutionSettings(), *, min_rows: int = 1, progress=None,
                **search) -> SetupPlan:
    """Setups one at a time, each placed for the cut rows still open and cutting those of the
    rows it makes feasible that one continuous choice reaches (:func:`plannable_rows`; the
    rest stay open), until every row is covered, ``count`` setups are made, a search makes
    fewer than ``min_rows`` rows feasible (the rest the machine cannot reach), or
    EMPTY_SEARCHES searches in a row keep fewer than ``min_rows``: the rows such a search
    made feasible stay open but out of the next searches, which place the part for the
    others."""
    started = time.perf_counter()
    open_rows = cut_rows(toolpath)
    setups, placement, cut_off, aside, empty = [], None, {}, np.array([], dtype=int), 0
    while count is None or len(setups) < count:
        rows = np.setdiff1d(open_rows, aside)
        if not len(rows):
            break
        placement = find_placement(machine, toolpath, rows, bounds, settings, progress=progress, **search)
        covered = rows[placement.feasible]
        if len(covered) < min_rows:
            break
        covered, dropped = plannable_rows(machine.with_workpiece(placement.workpiece_in_base), toolpath,
                                          covered, settings)
        cut_off.update((r.row, r) for r in dropped)
        if len(covered) < min_rows:
            aside, empty = np.union1d(aside, rows[placement.feasible]), empty + 1
            if empty == EMPTY_SEARCHES:
                break
            continue
        setups.append(Setup(placement, covered))
        open_rows, empty = np.setdiff1d(open_rows, covered), 0
    still_open = set(open_rows.tolist())
    return SetupPlan(setups, open_rows, time.perf_counter() - started, placement,
                     {row: r for row, r in cut_off.items() if row in still_open})
