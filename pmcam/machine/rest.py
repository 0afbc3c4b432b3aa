"""The rest configuration: where every plan starts and ends.

A machine file is parsed without any check of the rest configuration
(:func:`pmcam.machine.model.read_machine`, pure); :func:`load_machine` loads a machine for use
and checks there that its rest configuration satisfies every constraint. Units: the
machine length unit and rad; actuators L1..L7.
"""

from __future__ import annotations

import os

import numpy as np

from pmcam.machine.constraints import evaluate_constraints
from pmcam.errors import MachineFileError
from pmcam.machine.kinematics import inverse_kinematics
from pmcam.machine.model import Machine, read_machine


def check_rest_configuration(machine: Machine) -> None:
    """Raise :class:`MachineFileError` naming ``rest.pose`` unless the rest configuration
    satisfies every constraint."""
    result = evaluate_constraints(machine, machine.rest_pose[None, :], [machine.rest_alpha])
    if bool(result.feasible[0, 0]):
        return
    details = "; ".join(
        f"{v['constraint']} = {_fmt(v['value'])} (limit {v['limit']:g})"
        for v in result.violations(0, 0)[:4])
    raise MachineFileError(machine.source, "rest.pose",
                           f"the rest configuration is outside the workspace: {details}")


def _fmt(value) -> str:
    return "undefined" if value is None else f"{value:.4g}"


def load_machine(name_or_path: str | os.PathLike | None = None) -> Machine:
    """A bundled machine by name (``seed``, ``seed-dm``) or a machine file by path, with its
    rest configuration checked."""
    machine = read_machine(name_or_path)
    check_rest_configuration(machine)
    return machine


def rest_actuators(machine: Machine) -> np.ndarray:
    """L1..L7 (7,) at the rest configuration."""
    return inverse_kinematics(machine.geometry, machine.rest_pose[None, :], [machine.rest_alpha]).actuators[0, 0]


def rest_configuration(machine: Machine) -> tuple:
    """The rest configuration as plans start and end in it: actuators (7,), pose (6,), alpha."""
    return rest_actuators(machine), machine.rest_pose, machine.rest_alpha
