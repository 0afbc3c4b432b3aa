"""Time parameterisation of a plan within the actuators' velocity, acceleration and jerk
limits and the commanded feed: see :mod:`pmcam.timing.cycle` for the way through the package.
"""

from pmcam.timing.cycle import time_plan
from pmcam.timing.results import Samples, TimingSettings
from pmcam.timing.positioning import check_move, ruckig_move
from pmcam.timing.path_timing import corners, time_path
from pmcam.timing.stages import RefusedStages, refused_stages

__all__ = ["RefusedStages", "Samples", "TimingSettings", "check_move", "corners", "ruckig_move", "refused_stages", "time_path", "time_plan"]
