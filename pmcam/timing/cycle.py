"""Time parameterisation: the seven actuators follow the resolved path within their
velocity, acceleration and jerk limits and the commanded feed.

Units: seconds; actuator positions in the machine length unit, velocities per second,
accelerations per second squared, jerks per second cubed; feeds in length units per
minute (the CAM convention) and converted to per second inside.

The way through the package:

- :mod:`~pmcam.timing.cutting`: a cutting segment's actuator spline, densified where the
  TCP or the tool axis strays from the path, with its feed;
- :mod:`~pmcam.timing.blend`: its corners rounded within the tolerances, or stops;
- :mod:`~pmcam.timing.path_timing`: a path timed from rest to rest between its stops;
- :mod:`~pmcam.timing.topp`: TOPP-RA's velocity- and acceleration-limited optimum;
- :mod:`~pmcam.timing.filtered`: the jerk-limited profile as the optimum's moving average in time;
- :mod:`~pmcam.timing.jerk`: the jerk-limited profile below it as a linear program, where the average does not serve;
- :mod:`~pmcam.timing.profile_samples`: the profile sampled at the output rate, limits checked;
- :mod:`~pmcam.timing.positioning`: moves from rest, between segments and back;
- :mod:`~pmcam.timing.reconfigure`: a stop within a cut to change branch (back off, move, come back);
- :mod:`~pmcam.timing.feed`: where the feed was not held and why;
- :mod:`~pmcam.timing.results`: settings and result types.

:func:`time_plan` times a whole plan, rest to rest.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.files import arrays as store
from pmcam.errors import RefusedError
from pmcam.machine.frames import wrap_angle
from pmcam.machine.model import Machine
from pmcam.resolve import Resolution
from pmcam.machine.rest import rest_configuration
from pmcam.toolpath import Toolpath
from pmcam.timing.cutting import time_cut
from pmcam.timing.feed import feed_report, merge_reductions
from pmcam.timing.positioning import check_move, positioning, ruckig_move
from pmcam.timing.reconfigure import reconfiguration
from pmcam.timing.results import MoveReport, Samples, Timed, TimingResult, TimingSettings
from pmcam.timing.path_timing import corners, time_path

__all__ = ["time_plan", "TimingSettings", "TimingResult", "Timed", "Samples", "MoveReport", "time_path",
           "ruckig_move", "check_move", "corners"]


class _Plan:
    """The parts of a plan as they are timed, one after the other."""

    def __init__(self, machine: Machine, settings: TimingSettings, resolution: Resolution):
        self.machine, self.settings, self.resolution = machine, settings, resolution
        self.parts: list[Samples] = []
        self.moves: list[MoveReport] = []
        self.warnings: list[str] = []
        self.cut_time = self.cut_opt = self.at_feed_time = self.max_dev = self.max_ang = 0.0
        self.reductions = []
        self.densified = self.blends = self.stops = 0
        self.notices: list[tuple[float, str]] = []     # (seconds from the start, text)

    def position(self, start, from_row, end, to_row):
        """A positioning move between configurations (actuators, pose, alpha) at rows
        from_row and to_row (0-based; None: rest)."""
        source = "the rest configuration" if from_row is None else f"row {from_row + 1}"
        target = "rest" if to_row is None else f"row {to_row + 1}"
        label = f"the positioning move from {source} to {target}"
        move, replaced, optimum = positioning(self.machine, *start, *end, self.settings,
                                              self.resolution.settings, label)
        self.notices.append((self.elapsed(), f"{label} ({move.t[-1]:.3f} s" + (
            ", through feasible poses: straight in joint space it would leave the workspace)" if replaced else
            ", straight in joint space)")))
        self.parts.append(move)
        self.moves.append(MoveReport("positioning", from_row, to_row, float(move.t[-1]), optimum, replaced))
        if replaced:
            self.warnings.append(f"{label} would leave the workspace in joint space; it follows a path "
                                 "through feasible poses instead")

    def reconfigure(self, arrive, entry, row: int):
        """The cut stops at ``row``, backs off, changes branch to ``entry`` and comes back."""
        label = f"the reconfiguration at row {row + 1}"
        leave = (entry.actuators, entry.pose, entry.alpha)
        samples, replaced, optimum = reconfiguration(self.machine, arrive, leave, self.settings,
                                                     self.resolution.settings, label)
        self.notices.append((self.elapsed(), f"{label}: the cut stops, the tool backs off "
                             f"{self.machine.retract:g} {self.machine.length_unit} along its axis, the centre limb "
                             f"goes from {math.degrees(wrap_angle(arrive[2])):.1f} to "
                             f"{math.degrees(wrap_angle(entry.alpha)):.1f} deg" + (
                                 f" and the torsion from {math.degrees(self.resolution.tau[row]):.1f} to "
                                 f"{math.degrees(entry.tau):.1f} deg" if self.resolution.path.five_axis else "")
                             + f", and the tool comes back ({samples.t[-1]:.3f} s)"))
        self.parts.append(samples)
        self.moves.append(MoveReport("reconfiguration", row, row, float(samples.t[-1]), optimum, replaced))

    def elapsed(self) -> float:
        """Seconds from the plan's start to the end of the parts so far."""
        return float(sum(part.t[-1] for part in self.parts))

    def cut(self, toolpath: Toolpath, lo: int, hi: int, entry=None):
        cut = time_cut(self.machine, toolpath, self.resolution, lo, hi, self.settings, entry)
        store.release()
        timed = cut.timed
        self.max_dev = max(self.max_dev, cut.tcp_deviation)
        self.max_ang = max(self.max_ang, cut.axis_deviation)
        self.densified += cut.inserted
        self.blends += cut.blends
        self.stops += cut.stops
        self.parts.append(timed.samples)
        self.cut_time += timed.duration
        self.cut_opt += timed.optimum
        self.moves.append(MoveReport("cut", lo, hi - 1, timed.duration, timed.optimum))
        share, reds = feed_report(timed)
        self.at_feed_time += share * timed.duration
        self.reductions.extend(reds)
        start = self.elapsed() - float(timed.samples.t[-1])
        rows = timed.samples.row
        for red in merge_reductions(reds):           # each where its first row is cut
            at = min(int(np.searchsorted(rows, red["first_row"], side="left")), len(rows) - 1)
            self.notices.append((start + float(timed.samples.t[at]), f"rows {red['first_row'] + 1}-{red['last_row'] + 1}: "
                                 f"the feed is reduced ({red['limit']})"))

    def at(self, row: int):
        return self.resolution.configuration(row)


def time_plan(machine: Machine, toolpath: Toolpath, resolution: Resolution,
              settings: TimingSettings | None = None, progress=None) -> TimingResult:
    """Every cutting segment and every positioning move, rest to rest.
    ``progress(fraction)`` hears the share of rows timed, after each segment."""
    settings = settings or TimingSettings()
    if not resolution.ok:
        raise RefusedError("the path was not resolved feasibly; nothing to time")
    rest = rest_configuration(machine)
    plan = _Plan(machine, settings, resolution)
    current, current_row = rest, None
    for seg in resolution.segments:
        lo, hi = seg.lo, seg.hi
        if seg.entry is None:
            plan.position(current, current_row, plan.at(lo), lo)
        else:
            plan.reconfigure(current, seg.entry, lo)
        if hi - lo >= 2:
            plan.cut(toolpath, lo, hi, seg.entry)
        current, current_row = plan.at(hi - 1), hi - 1
        if progress:
            progress(hi / len(toolpath))
    plan.position(current, current_row, rest, None)
    samples = Samples.concatenate(plan.parts)
    if plan.max_dev > settings.tolerance:
        raise RefusedError(f"the TCP leaves the programmed path by {plan.max_dev:.3g} "
                           f"(tolerance {settings.tolerance:g}) even after densifying the path")
    if plan.max_ang > settings.angle_tolerance:
        raise RefusedError(f"the tool axis leaves the programmed one by {plan.max_ang:.3g} deg "
                           f"(--angle-tolerance {settings.angle_tolerance:g}) even after densifying the path")
    return TimingResult(samples, plan.moves, float(samples.t[-1]), plan.cut_time, plan.cut_opt,
                        plan.at_feed_time / plan.cut_time if plan.cut_time > 0 else 1.0,
                        merge_reductions(plan.reductions), plan.max_dev, densified=plan.densified,
                        warnings=plan.warnings, notices=plan.notices, max_axis_deviation=plan.max_ang,
                        blends=plan.blends, stops=plan.stops)
