"""Toolpaths: tool (TCP) poses in the workpiece frame, read from CSV, APT CLDATA or
G-code: see :mod:`pmcam.toolpath.reading` for the readers and :mod:`pmcam.toolpath.model` for
the :class:`Toolpath`.
"""

from pmcam.toolpath.reading import FORMATS, as_written, beyond_reach, detect_format, read_toolpath
from pmcam.toolpath.csv_reader import write_csv
from pmcam.toolpath.model import Toolpath

__all__ = ["FORMATS", "Toolpath", "as_written", "beyond_reach", "detect_format", "read_toolpath", "write_csv"]
