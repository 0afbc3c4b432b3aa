"""The G-code reader: programs as the controls that run them interpret them (ISO/Fanuc,
LinuxCNC RS274/NGC, Sinumerik, Heidenhain), into tool poses in the workpiece frame. See
:mod:`pmcam.toolpath.gcode.reader` for the way through the package."""

from pmcam.toolpath.gcode.dialects import DIALECTS, detect_dialect
from pmcam.toolpath.gcode.reader import ARC_CENTRES, GcodeOptions, read_gcode
from pmcam.toolpath.gcode.rotary import PRESETS, SourceKinematics, load_source_kinematics

__all__ = ["ARC_CENTRES", "DIALECTS", "GcodeOptions", "detect_dialect", "PRESETS", "SourceKinematics", "load_source_kinematics",
           "read_gcode"]
