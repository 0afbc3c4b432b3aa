"""Placing the part (what ``pmcam setup`` does): the workpiece frame of a placement, the
search for one, the rows one continuous choice reaches, and setups that share the rows.
"""

from pmcam.placement.frame import Bounds, bounding_centre, cut_rows, placement_transform
from pmcam.placement.search import Placement, find_placement, orientation_limit
from pmcam.placement.continuity import plannable_rows
from pmcam.placement.setups import find_setups
from pmcam.placement.setup_file import place_and_write, write_setup_file

__all__ = ["Bounds", "Placement", "bounding_centre", "cut_rows", "find_placement", "find_setups", "orientation_limit", "place_and_write", "placement_transform", "plannable_rows", "write_setup_file"]
