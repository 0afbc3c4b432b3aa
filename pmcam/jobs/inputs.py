"""A job's inputs: the machine, loaded for use with the work offset applied, and the
toolpath read in the given unit. Shared by ``plan``, ``check`` and ``batch``."""

from __future__ import annotations

from dataclasses import dataclass

from pmcam.machine.model import Machine
from pmcam.machine.rest import load_machine
from pmcam.toolpath import Toolpath, beyond_reach, read_toolpath


@dataclass(frozen=True)
class InputOptions:
    machine: str = "seed"                      # a machine file or a bundled machine's name
    work_offset: tuple | None = None           # workpiece origin X, Y, Z in the base frame, machine unit
    units: str | None = None                   # the toolpath's length unit (None: the machine's)
    retract: float | None = None               # the tool's back-off to reconfigure (None: the machine file's)
    fmt: str = "auto"                          # the toolpath's format (pmcam.toolpath.FORMATS)
    tool_axis: tuple | None = None             # three-axis G-code's fixed tool axis (None: +z)
    tolerance: float = 1e-3                    # G-code arcs' chord error, machine unit
    source_kinematics: str | None = None       # the five-axis machine a G-code program was posted for
    arc_centres: str = "auto"                  # G-code arcs' I J K where the file does not say
    part: str | None = None                    # the part's mesh (STL, workpiece frame, the toolpath's unit)
    fixture: str | None = None                 # the fixture's mesh (likewise)

    def gcode(self):
        """The G-code reader's options (:class:`pmcam.toolpath.gcode.GcodeOptions`)."""
        from pmcam.toolpath.gcode import GcodeOptions, load_source_kinematics
        kinematics = load_source_kinematics(self.source_kinematics) if self.source_kinematics else None
        return GcodeOptions(self.tool_axis or (0.0, 0.0, 1.0), self.tolerance, kinematics=kinematics,
                            arc_centres=self.arc_centres)

    def load(self, toolpath_path, progress=None) -> tuple[Machine, Toolpath]:
        """The machine and the toolpath, or an :class:`pmcam.errors.InputError` (a
        :class:`pmcam.errors.RefusedError` where rows lie far beyond the machine's reach).
        ``progress(fraction)`` hears the reading."""
        machine = load_machine(self.machine)
        if self.work_offset is not None:
            machine = machine.with_work_offset(self.work_offset)
        if self.retract is not None:
            machine = machine.with_retract(self.retract)
        toolpath = read_toolpath(toolpath_path, machine, self.units, progress, self.fmt, gcode=self.gcode())
        machine = self.with_meshes(machine)
        far = beyond_reach(machine, toolpath)
        if far is not None:
            raise far
        return machine, toolpath

    def meshes(self) -> dict:
        """{"part": path, "fixture": path} of the meshes given."""
        return {name: path for name, path in (("part", self.part), ("fixture", self.fixture)) if path}

    def with_meshes(self, machine: Machine) -> Machine:
        """The machine with the part and fixture meshes as obstacles, in its unit."""
        if not self.meshes():
            return machine
        from pmcam.machine.model import LENGTH_UNITS_M
        from pmcam.machine.obstacles import read_stl
        scale = LENGTH_UNITS_M[self.units or machine.length_unit] / LENGTH_UNITS_M[machine.length_unit]
        return machine.with_obstacles([read_stl(path, name, scale) for name, path in self.meshes().items()])

    def record(self) -> dict:
        """The options as the log's settings record keeps them."""
        return {"machine": self.machine, "work_offset": None if self.work_offset is None else list(self.work_offset),
                "units": self.units, "retract": self.retract, "format": self.fmt,
                "tool_axis": None if self.tool_axis is None else list(self.tool_axis),
                # (the G-code reader's own options, where given: a log without them is as before)
                **({"source_kinematics": self.source_kinematics} if self.source_kinematics else {}),
                **({"arc_centres": self.arc_centres} if self.arc_centres != "auto" else {}),
                **({"part": self.part} if self.part else {}), **({"fixture": self.fixture} if self.fixture else {})}
