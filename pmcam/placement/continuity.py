"""The rows of a setup that one continuous choice reaches (:func:`plannable_rows`): the
setup's toolpath, its rows in runs entered and left backed off along the tool axis
(:meth:`pmcam.toolpath.Toolpath.linked`), resolved as ``pmcam plan`` will resolve it and
its moves planned as it will plan them, round by round, each round dropping what the last
could not follow. Used by :mod:`pmcam.placement.setups` for each setup's rows and by
:mod:`pmcam.placement.search` to rank placements that hold every row. Rows are 0-based rows of the
toolpath; lengths in the machine unit.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pmcam.machine.model import Machine
from pmcam.resolve import PathPoses, ResolutionSettings, StateSpace
from pmcam.resolve.diagnostics import check_rows
from pmcam.resolve.results import RowReport
from pmcam.timing import RefusedStages, refused_stages
from pmcam.toolpath import Toolpath, as_written


#: Resolutions of a setup's rows, each dropping what the last one could not follow. The
#: straight LinuxCNC impeller's third setup needs 7 (passages closed, then changes of
#: branch the tool cannot back off from, each drop splitting a run anew); with 4 it kept
#: none of its 914 rows and the setups stopped there, at 67 % of the rows (97.5 % now).
PLAN_ROUNDS = 8


def plannable_rows(machine: Machine, toolpath: Toolpath, rows, settings: ResolutionSettings = ResolutionSettings()):
    """The rows of ``rows`` (of ``toolpath``, on the placed ``machine``) that one continuous
    choice reaches: the setup's toolpath (:meth:`Toolpath.linked`: runs of consecutive rows,
    each entered and left backed off the machine's retract along the tool axis) resolved as
    ``pmcam plan`` resolves it (from the file ``pmcam setup`` writes:
    :func:`pmcam.toolpath.as_written`), round by round (up to PLAN_ROUNDS drops, each resolved
    again: rows still failing after the last go back whole), each round dropping from
    ``rows`` what the last could not follow: the rows of each passage shown closed (the cut
    then backs off before it and comes back after it, and both sides may plan), else the
    rows the choice fails (a back-off the choice fails drops the row it backs off from);
    where the choice goes through, the rows where it changes branch and the plan's
    reconfiguration is refused, else the shorter run at each positioning move that ``pmcam
    plan`` refuses (both found by :func:`pmcam.timing.refused_stages`); before each
    round, the run ends the tool cannot back off from at all (:func:`_backing_off`).
    Returns the rows kept and the RowReports of the rows dropped (rows of ``toolpath``)."""
    from pmcam.resolve import resolve
    rows = np.asarray(rows, dtype=int)
    dropped = {}
    for _ in range(PLAN_ROUNDS + 1):
        rows, sub, origin = _backing_off(machine, toolpath, rows, settings, dropped)
        if not len(rows):
            break
        resolution = resolve(machine, sub, settings, compare=False)
        if resolution.ok:
            stages = refused_stages(machine, resolution, settings)
            bad, reports = _stuck_switches(stages) if stages.switches else _refused_moves(stages, origin)
        else:
            reports = {int(r.row): r for r in resolution.infeasible}
            closed = [np.arange(c["first_row"], c["last_row"] + 1) for c in resolution.closed if "first_row" in c]
            bad = np.unique(np.concatenate(closed)) if closed else np.array(sorted(reports), dtype=int)
        if not len(bad):
            break
        for i in bad:
            row = int(origin[i])
            dropped[row] = (dataclasses.replace(reports[i], row=row) if i in reports else
                            RowReport(row, True, 0.0, 0.0, 0.0, 0.0, []))
        rows = np.setdiff1d(rows, origin[bad])
    else:
        # the last round's drops were not resolved again: what is left is not shown plannable
        for row in rows.tolist():
            dropped[row] = RowReport(row, True, 0.0, 0.0, 0.0, 0.0, [
                {"constraint": f"no continuous choice shown in {PLAN_ROUNDS} rounds", "value": None, "limit": None}])
        rows = rows[:0]
    return rows, [dropped[r] for r in sorted(dropped)]


def _stuck_switches(stages: RefusedStages):
    """The rows (of the resolved path) where it changes branch and ``pmcam plan`` refuses the
    reconfiguration (:func:`pmcam.timing.refused_stages`): the tool cannot back off or come
    back along its axis, or no move joins the branches beyond the retract plane; and their
    RowReports (the row is feasible; "reconfiguration: the tool cannot back off", "... come
    back" or "reconfiguration: no move joins the branches"): dropped, the run splits there,
    and the split's own back-offs, rows of the linked path, are resolved like any."""
    bad = [lo for lo, _ in stages.switches]
    reports = {lo: RowReport(lo, True, 0.0, 0.0, 0.0, 0.0, [{
        "constraint": f"reconfiguration: the tool cannot {stuck}" if stuck else
        "reconfiguration: no move joins the branches", "value": None, "limit": None}]) for lo, stuck in stages.switches}
    return np.array(bad, dtype=int), reports


def _refused_moves(stages: RefusedStages, origin):
    """At each positioning move ``pmcam plan`` refuses (:func:`pmcam.timing.refused_stages`),
    the rows (of the resolved path) of the shorter run beside it, and their RowReports
    (feasible; "positioning move from row a to row b: ...", rows of the toolpath, 1-based),
    so that the move goes to the run after it or from the one before."""
    runs, bad, reports = stages.runs, [], {}
    for k in stages.moves:
        beside = [runs[j] for j in (k - 1, k) if 0 <= j < len(runs)]
        lo, hi = min(beside, key=lambda run: run[1] - run[0])
        source = "rest" if k == 0 else f"row {origin[runs[k - 1][1] - 1] + 1}"
        target = "rest" if k == len(runs) else f"row {origin[runs[k][0]] + 1}"
        for row in range(lo, hi):
            bad.append(row)
            reports[row] = RowReport(row, True, 0.0, 0.0, 0.0, 0.0, [{
                "constraint": f"positioning move from {source} to {target}: no path through feasible states",
                "value": None, "limit": None}])
    return np.unique(np.array(bad, dtype=int)), reports


def _backing_off(machine: Machine, toolpath: Toolpath, rows, settings: ResolutionSettings, dropped: dict):
    """``rows`` less the ends of runs the tool cannot back off from (the backed-off pose
    infeasible on its own), run by run inwards until every back-off is feasible; each row
    dropped goes to ``dropped`` (row -> the RowReport of its back-off, constraints named
    "back-off: ..."). Returns those rows, their linked toolpath as written
    (:func:`pmcam.toolpath.as_written`) and its rows' origin (:meth:`Toolpath.linked`; both
    None where no row is left)."""
    while len(rows):
        sub, origin, backed = toolpath.linked(rows, machine.retract)
        sub = as_written(sub, machine)
        at = np.flatnonzero(backed)
        reports = check_rows(StateSpace(machine, PathPoses(machine, sub), settings), settings, at)
        failed = [r for r in reports if not r.feasible]
        if not failed:
            return rows, sub, origin
        for r in failed:                # (the row is feasible: its back-off is not)
            dropped[int(origin[r.row])] = dataclasses.replace(
                r, row=int(origin[r.row]), feasible=True,
                violations=[{**v, "constraint": f"back-off: {v['constraint']}"} for v in r.violations])
        rows = np.setdiff1d(rows, [origin[r.row] for r in failed])
    return rows, None, None
