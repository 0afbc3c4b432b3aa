"""A setup's machine file (``pmcam setup``, ``pmcam plan --setup auto``): a machine file that
inherits from the machine the search ran on and sets ``[workpiece]`` (origin in the machine
unit, ZYZ angles in degrees) to a placement's workpiece frame (:class:`pmcam.placement.search.Placement`),
written whole or not at all (:func:`pmcam.files.atomic.atomic_output`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pmcam.machine.frames import transforms_to_poses
from pmcam.files.atomic import atomic_output
from pmcam.placement.search import Placement, find_placement


def setup_file(machine_ref: str, name: str, placement: Placement, note: str = "") -> str:
    """The TOML of a machine file that inherits from ``machine_ref`` and sets the workpiece
    frame of ``placement``."""
    pose = transforms_to_poses(placement.workpiece_in_base[None])[0]
    # every digit (repr): the file loads the machine the setup was checked on
    # (Machine.with_workpiece), where a back-off may pass a limit by 1e-9
    origin = ", ".join(repr(float(v)) for v in pose[:3])
    zyz = ", ".join(repr(float(v)) for v in np.degrees(pose[3:]))
    q = placement.q
    lines = [f"# written by pmcam setup{': ' + note if note else ''}",
             f"# placement: toolpath centre at ({q[0]:.6g}, {q[1]:.6g}, {q[2]:.6g}), yaw {q[3]:.4g} deg, "
             f"tilt ({q[4]:.4g}, {q[5]:.4g}) deg; {int(placement.feasible.sum())} of {len(placement.feasible)} "
             "rows feasible",
             f'inherits = "{machine_ref}"', f'name = "{name}"', "", "[workpiece]",
             f"origin = [{origin}]", f"zyz_deg = [{zyz}]", ""]
    return "\n".join(lines)


def machine_reference(machine: str) -> str:
    """How a setup file names the machine it inherits from: a bundled name, or the file's
    absolute path (so the setup file may live anywhere)."""
    from pmcam.machine.model import BUNDLED
    return machine if machine in BUNDLED else str(Path(machine).resolve())


def write_setup_file(target, machine: str, name: str, placement: Placement, note: str = "") -> None:
    """:func:`setup_file` at ``target``, inheriting from ``machine`` (a bundled name or a path)."""
    with atomic_output(target) as handle:
        handle.write(setup_file(machine_reference(machine), name, placement, note))


def place_and_write(machine_ref: str, toolpath_path, target, *, units=None, fmt: str = "auto", gcode=None,
                    **search) -> Placement:
    """The best single placement for a toolpath file, written as a machine file at ``target``
    that inherits from ``machine_ref`` (``pmcam plan --setup auto``); ``gcode``: the G-code
    reader's options (:class:`pmcam.toolpath.gcode.GcodeOptions`)."""
    from pmcam.machine.rest import load_machine
    from pmcam.toolpath import read_toolpath
    machine = load_machine(machine_ref)
    toolpath = read_toolpath(toolpath_path, machine, units, None, fmt, gcode=gcode)
    placement = find_placement(machine, toolpath, **search)
    write_setup_file(target, machine_ref, f"{machine.name}-{Path(toolpath_path).stem}-setup", placement,
                     f"{Path(toolpath_path).name}, for pmcam plan --setup auto")
    return placement
