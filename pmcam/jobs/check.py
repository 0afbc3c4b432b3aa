"""``pmcam check``: every pose of a toolpath against every workspace constraint.

A pose is feasible when some centre-limb angle (and, for five-axis input, some torsion
within the limit) satisfies every constraint in the machine's working mode. By default
each row is searched on its own (the coarse grid, then the finest for rows that miss
by a little): the answer per row, at the kernel's speed. With ``path`` the path is also
resolved (without baselines), which adds the continuity question (can one continuous
choice hold every row, as ``plan`` needs) and reports the rows its choice fails.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pmcam.jobs.inputs import InputOptions
from pmcam.files.atomic import write_json
from pmcam.report.rows import check_report, plan_report, refusal_reason
from pmcam.resolve import PathPoses, ResolutionSettings, StateSpace, resolve
from pmcam.resolve.diagnostics import check_rows


@dataclass(frozen=True)
class CheckOptions:
    inputs: InputOptions = field(default_factory=InputOptions)
    resolution: ResolutionSettings = field(default_factory=ResolutionSettings)
    all_rows: bool = False                 # report every row, not only infeasible ones
    path: bool = False                     # also resolve the path (continuity, as plan does)
    json: str | None = None                # write the report here


@dataclass
class CheckOutcome:
    report: dict
    machine: object
    toolpath: object

    @property
    def infeasible(self) -> int:
        return self.report["poses"] - self.report["feasible"]


#: Shares of :func:`run_check`'s progress: reading, then (with ``path``) the resolution,
#: which searches the rows it fails itself (all the rest; with ``all_rows`` up to
#: PATH_SHARE, then the search of every row).
READ_SHARE, PATH_SHARE = 0.05, 0.5


def run_check(toolpath_path, options: CheckOptions, progress=None) -> CheckOutcome:
    """Check one toolpath; unusable input raises :class:`pmcam.errors.InputError`.
    ``progress(fraction)`` hears the reading, the resolution (with ``path``) and the search
    of the rows go on, rising to 1."""
    hear = progress or (lambda fraction: None)
    machine, toolpath = options.inputs.load(toolpath_path, lambda f: hear(READ_SHARE * f))
    settings = options.resolution
    resolution = None
    start = READ_SHARE
    if options.path:
        start = PATH_SHARE if options.all_rows else 1.0
        resolution = resolve(machine, toolpath, settings, compare=False,
                             progress=lambda f: hear(READ_SHARE + (start - READ_SHARE) * f))
        path = resolution.path
    else:
        path = PathPoses(machine, toolpath)
    if resolution is not None and not options.all_rows:
        rows = resolution.infeasible
    else:
        # (rows shown feasible on a sparser grid need no full search, unless every row is asked for)
        rows = check_rows(StateSpace(machine, path, settings), settings, np.arange(len(toolpath)),
                          screen=not options.all_rows, progress=lambda f: hear(start + (1 - start) * f))
    hear(1.0)
    report = check_report(machine, toolpath, rows, all_rows=options.all_rows)
    if resolution is not None:
        report["path"] = {"followed": bool(resolution.ok), "reconfigurations": len(resolution.reconfigurations),
                          "reason": None if resolution.ok else
                          refusal_reason(plan_report(machine, toolpath, resolution))}
    if options.json:
        write_json(options.json, report)
    return CheckOutcome(report, machine, toolpath)
