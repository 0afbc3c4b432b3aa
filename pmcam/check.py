"""``pmcam check``: every pose of a toolpath against every workspace constraint.

A pose is feasible when some centre-limb angle (and, for five-axis input, some torsion
within the limit) satisfies every constraint. The path is resolved (without baselines)
and the rows its choice fails get a full-grid search; with ``all_rows`` every row does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .inputs import InputOptions
from .io import write_json
from .report import check_report
from .resolve import ResolutionSettings, StateSpace, resolve, search_rows


@dataclass(frozen=True)
class CheckOptions:
    inputs: InputOptions = field(default_factory=InputOptions)
    resolution: ResolutionSettings = field(default_factory=ResolutionSettings)
    all_rows: bool = False                 # report every row, not only infeasible ones
    json: str | None = None                # write the report here


@dataclass
class CheckOutcome:
    report: dict
    machine: object
    toolpath: object

    @property
    def infeasible(self) -> int:
        return self.report["poses"] - self.report["feasible"]


def run_check(toolpath_path, options: CheckOptions) -> CheckOutcome:
    """Check one toolpath; unusable input raises :class:`pmcam.errors.InputError`."""
    machine, toolpath = options.inputs.load(toolpath_path)
    resolution = resolve(machine, toolpath, options.resolution, compare=False)
    if options.all_rows:
        settings = options.resolution
        rows = search_rows(StateSpace(machine, resolution.path, settings), np.arange(len(toolpath)),
                           StateSpace(machine, resolution.path, settings.finest(machine.geometry.r)))
    else:
        rows = resolution.infeasible
    report = check_report(machine, toolpath, rows, all_rows=options.all_rows)
    if options.json:
        write_json(options.json, report)
    return CheckOutcome(report, machine, toolpath)
