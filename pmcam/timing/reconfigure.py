"""Reconfiguration moves: where the resolution changes branch within a cut, the cut stops
at the switch row, the tool backs off along its axis, the machine changes branch (the
centre-limb angle and, in five-axis work, the torsion), and the tool comes back to the
same row, where the cut goes on.

The back-off and the approach are straight lines of the whole platform along the tool
axis, the centre-limb angle resolved along them like a toolpath from the angle the cut
stops in (to the one it goes on in), timed as paths (jerk-limited, rest to rest). The
change of branch between them is a positioning move
(:func:`pmcam.timing.positioning.positioning`: ruckig's straight joint move where that
stays feasible, else OMPL) during which the TCP keeps to the far side of the retract
plane (through the backed-off TCP, normal to the tool axis), so that the tool never comes
back closer to the part than the retract before its approach. Every sample is checked by
forward kinematics like any positioning move. Units: the machine length unit, seconds,
rad; poses (6,) platform poses in the base frame.
"""

from __future__ import annotations

import numpy as np

from pmcam.errors import RefusedError
from pmcam.machine.model import Machine
from pmcam.resolve import ResolutionSettings
from pmcam.timing.positioning import check_move, pose_path_move, positioning
from pmcam.timing.results import Samples, TimingSettings

#: Share of the retract that the change of branch may give back to round-off.
PLANE_SLACK = 1e-6


class RetractPlane:
    """Which platform poses keep the TCP at least ``distance`` from ``tcp`` (3,) along
    ``axis`` (3,) (base frame): called with poses (k, 6), returns (k,) bool."""

    def __init__(self, machine: Machine, tcp, axis, distance: float):
        self.machine, self.tcp, self.axis = machine, np.asarray(tcp), np.asarray(axis)
        self.distance = distance * (1 - PLANE_SLACK)

    def __call__(self, poses: np.ndarray) -> np.ndarray:
        return (self.machine.tool_frames(poses)[0] - self.tcp) @ self.axis >= self.distance


def legs(machine: Machine, arrive, leave, settings: TimingSettings, resolution_settings: ResolutionSettings):
    """The back-off from ``arrive`` and the come-back to ``leave`` (each (actuators (7,),
    pose (6,), alpha)) of a reconfiguration, straight along the tool axis by the machine's
    retract, each checked by forward kinematics: (off, on, the backed-off poses (up_a,
    up_b), None), or with "back off" or "come back" last, naming the first leg that leaves
    the workspace."""
    step = max(1, int(round(settings.check_step * settings.rate)))
    (_, pose_a, alpha_a), (_, pose_b, alpha_b) = arrive, leave
    pose_a, pose_b = np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float)
    up_a, up_b = machine.backed_off(pose_a, machine.retract), machine.backed_off(pose_b, machine.retract)
    off = pose_path_move(machine, pose_a, alpha_a, up_a, None, settings, resolution_settings)
    on = pose_path_move(machine, up_b, None, pose_b, alpha_b, settings, resolution_settings)
    for leg, what, ends in ((off, "back off", (pose_a, up_a)), (on, "come back", (up_b, pose_b))):
        if leg is None or not check_move(machine, leg.samples, *ends, step)[0]:
            return off, on, (up_a, up_b), what
    return off, on, (up_a, up_b), None


def reconfiguration(machine: Machine, arrive, leave, settings: TimingSettings,
                    resolution_settings: ResolutionSettings, label: str) -> tuple[Samples, bool, float]:
    """The move from configuration ``arrive`` to ``leave`` (each (actuators (7,), pose
    (6,), alpha)) at one toolpath row: back off, change branch, approach. Returns its
    samples, whether the change of branch left the straight joint move, and its velocity-
    and acceleration-limited duration (s). Refused, naming ``label``, where the tool
    cannot back off or approach within the workspace or no move joins the branches."""
    retract = machine.retract
    off, on, (up_a, up_b), stuck = legs(machine, arrive, leave, settings, resolution_settings)
    if stuck:
        raise RefusedError(f"{label}: the tool cannot {stuck} {retract:g} along its axis within the "
                           "workspace (a smaller retract, --retract, may)")
    tcp, axis = machine.tool_frames(np.asarray(arrive[1], dtype=float)[None])
    plane = RetractPlane(machine, tcp[0], axis[0], retract)
    alpha_a, alpha_b = off.alpha_ends[1], on.alpha_ends[0]
    q_a, q_b = off.samples.position[-1], on.samples.position[0]
    move, replaced, optimum = positioning(machine, q_a, up_a, alpha_a, q_b, up_b, alpha_b, settings,
                                          resolution_settings, label, keep=plane)
    return Samples.concatenate([off.samples, move, on.samples]), replaced, off.optimum + optimum + on.optimum
