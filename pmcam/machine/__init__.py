"""The machine: its file, its model (geometry, limits, rest), the kinematics, the
dexterity indices and the workspace constraints. :func:`load_machine` reads a machine
file or a bundled machine and returns it checked.
"""

from pmcam.machine.model import ACTUATOR_NAMES, BUNDLED, LENGTH_UNITS_M, Machine, read_machine
from pmcam.machine.rest import load_machine, rest_actuators, rest_configuration
from pmcam.machine.constraints import CONSTRAINTS, evaluate_constraints

__all__ = ["ACTUATOR_NAMES", "BUNDLED", "CONSTRAINTS", "LENGTH_UNITS_M", "Machine", "evaluate_constraints", "load_machine", "read_machine", "rest_actuators", "rest_configuration"]
