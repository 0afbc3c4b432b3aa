"""``pmcam convert``: a toolpath as pmcam understood it, written as pmcam's CSV, so that a user
can set it beside their CAM system's view: x, y, z, the tool axis i, j, k (or the tool frame's
ZYZ angles phi, theta, psi in degrees), the torsion where a row pins it, the feed, ``motion``
(cut or rapid) and the ``line`` of the source each row comes from, in the program's own length
unit (feeds in that unit per minute). Numbers are written with every digit of their float, so
that converting the CSV again gives the same file."""

from __future__ import annotations

import math

import numpy as np

from pmcam.files.atomic import atomic_output
from pmcam.jobs.inputs import InputOptions
from pmcam.machine import load_machine
from pmcam.toolpath import Toolpath, read_toolpath
from pmcam.toolpath.csv_reader import csv_columns
from pmcam.toolpath.model import unit_scale


def _cell(value: float) -> str:
    return "" if math.isnan(value) else repr(float(value))


def run_convert(source, output, inputs: InputOptions = InputOptions()) -> Toolpath:
    """Read ``source`` as ``pmcam check`` and ``plan`` read it and write it at ``output``
    (module docstring); returns the toolpath read."""
    machine = load_machine(inputs.machine)
    toolpath = read_toolpath(source, machine, inputs.units, None, inputs.fmt, gcode=inputs.gcode())
    scale = unit_scale(toolpath.unit, machine)
    names, values = csv_columns(toolpath, scale, partial=True)
    rapid, lines = np.asarray(toolpath.rapid, dtype=bool), np.asarray(toolpath.lines)
    with atomic_output(output) as handle:
        handle.write(",".join(names + ["motion", "line"]) + "\n")
        for row, r, line in zip(values, rapid, lines):
            handle.write(",".join([_cell(v) for v in row] + ["rapid" if r else "cut", str(int(line))]) + "\n")
    return toolpath
