"""Choosing the centre-limb angle alpha (and, for five-axis input, the tool torsion)
along a whole toolpath: see :mod:`pmcam.resolve.resolver` for the way through the package.
"""

from pmcam.resolve.resolver import resolve, resolve_poses
from pmcam.resolve.results import Resolution
from pmcam.resolve.settings import OBJECTIVES, ResolutionSettings
from pmcam.resolve.path import PathPoses, bracket
from pmcam.resolve.grid import StateSpace
from pmcam.resolve.diagnostics import search_rows

__all__ = ["OBJECTIVES", "PathPoses", "Resolution", "ResolutionSettings", "StateSpace", "bracket", "resolve", "resolve_poses", "search_rows"]
