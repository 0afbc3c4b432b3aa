"""The stages of a resolved path that ``pmcam plan`` would refuse, found as it finds them,
without timing the cuts: each change of branch within the cut (a reconfiguration:
:mod:`~pmcam.timing.reconfigure`) and each positioning move from rest, between the path's
runs and back to rest (:mod:`~pmcam.timing.positioning`), planned with the default timing.
What a placement asks of a setup (:mod:`pmcam.placement.continuity`). Samples are those of
the resolution (0-based); a run is the segments between two positioning moves, joined by
reconfigurations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pmcam.errors import RefusedError
from pmcam.machine.model import Machine
from pmcam.machine.rest import rest_configuration
from pmcam.resolve import Resolution, ResolutionSettings
from pmcam.timing import positioning as moves
from pmcam.timing import reconfigure
from pmcam.timing.results import TimingSettings


@dataclass
class RefusedStages:
    """``switches``: (the first sample of the segment after a change of branch, what the tool
    cannot do there: "back off" or "come back", or None where no move joins the branches);
    ``moves``: the positioning moves refused, k = 0 from rest to run 0, k between runs k - 1
    and k, len(runs) back to rest; ``runs``: (lo, hi) samples of each run."""
    switches: list = field(default_factory=list)
    moves: list = field(default_factory=list)
    runs: list = field(default_factory=list)

    @property
    def plannable(self) -> bool:
        return not self.switches and not self.moves


def runs_of(resolution: Resolution) -> list[tuple[int, int]]:
    bounds = [seg.lo for seg in resolution.segments if seg.entry is None] + [len(resolution.poses)]
    return list(zip(bounds[:-1], bounds[1:]))


def refused_stages(machine: Machine, resolution: Resolution, settings: ResolutionSettings) -> RefusedStages:
    """The reconfigurations ``pmcam plan`` would refuse; where there are none, the positioning
    moves it would (module docstring)."""
    out = RefusedStages(runs=runs_of(resolution))
    for seg in resolution.segments:
        if seg.entry is None:
            continue
        arrive = resolution.configuration(seg.lo)
        leave = (seg.entry.actuators, seg.entry.pose, seg.entry.alpha)
        try:
            reconfigure.reconfiguration(machine, arrive, leave, TimingSettings(), settings, "")
        except RefusedError:
            out.switches.append((seg.lo, reconfigure.legs(machine, arrive, leave, TimingSettings(), settings)[-1]))
    if out.switches:
        return out
    rest, at, runs = rest_configuration(machine), resolution.configuration, out.runs
    for k in range(len(runs) + 1):
        start = rest if k == 0 else at(runs[k - 1][1] - 1)
        end = rest if k == len(runs) else at(runs[k][0])
        try:
            moves.positioning(machine, *start, *end, TimingSettings(), settings)
        except RefusedError:
            out.moves.append(k)
    return out
