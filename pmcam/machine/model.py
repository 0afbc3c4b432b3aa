"""The machine model: geometry, actuator limits, thresholds, tool and workpiece frames.

A machine file is TOML (docs/machine-file.md). A user's file may set any
subset of keys and inherits the rest from the bundled ``seed`` machine, or from the machine
its ``inherits`` key names. Every length is
in the machine's ``length_unit``; velocities are per second, accelerations per second
squared, jerks per second cubed; angles in files are degrees and in this module's
attributes radians unless the name ends in ``_deg``. Feeds are length units per minute.

Frames: ``base`` (O-xyz of the spec), ``platform`` (O'-x'y'z'), ``tool`` (TCP, +z the
tool axis, fixed in the platform frame) and ``workpiece`` (fixed in the base frame).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from pmcam.errors import MachineFileError
from pmcam.machine.file import angle, dump_toml, load_toml, merge, number, read_text, vector
from pmcam.machine.frames import invert_transforms, poses_to_transforms, transforms_to_poses

#: Length units accepted in machine files and by ``--units``, in metres.
LENGTH_UNITS_M = {"mm": 1e-3, "cm": 1e-2, "dm": 1e-1, "m": 1.0, "in": 0.0254}

N_ACTUATORS = 7
ACTUATOR_NAMES = tuple(f"L{i}" for i in range(1, N_ACTUATORS + 1))


@dataclass(frozen=True)
class Geometry:
    """Dimension set (R, r, a, b, c) of docs/model.md, machine length unit."""
    R: float
    r: float
    a: float
    b: float
    c: float

    @property
    def base_points(self) -> np.ndarray:
        """A_1..A_5 in the base frame, (5, 3)."""
        beta = 2.0 * np.pi * np.arange(5) / 5.0
        return np.stack([self.R * np.cos(beta), self.R * np.sin(beta), np.zeros(5)], axis=1)

    @property
    def platform_points(self) -> np.ndarray:
        """p_1..p_6 = O'N_i in the platform frame, (6, 3); N6 lies a distance b below O'."""
        beta = 2.0 * np.pi * np.arange(5) / 5.0
        ring = np.stack([self.r * np.cos(beta), self.r * np.sin(beta), np.zeros(5)], axis=1)
        return np.vstack([ring, [0.0, 0.0, -self.b]])


@dataclass(frozen=True)
class Actuators:
    """Limits of L1..L7, each a (7,) array: strokes in length units, rates per second."""
    stroke_min: np.ndarray
    stroke_max: np.ndarray
    velocity_max: np.ndarray
    acceleration_max: np.ndarray
    jerk_max: np.ndarray


@dataclass(frozen=True)
class SetupBounds:
    """Where ``pmcam setup`` may place a workpiece: its toolpath's bounding-box centre within
    ``centre_min``..``centre_max`` (3,) (base frame, length unit), turned about the base z
    axis within ``yaw_deg`` (2,) and tilted by at most ``tilt_max_deg``."""
    centre_min: np.ndarray
    centre_max: np.ndarray
    yaw_deg: np.ndarray
    tilt_max_deg: float


@dataclass(frozen=True)
class Singularity:
    """Paper Table 1 thresholds."""
    det_jtheta5_min: float
    sigma_min_jtheta_min: float
    sigma_min_ja_min: float
    kappa_v_min: float
    kappa_w_min: float


@dataclass(frozen=True)
class Bodies:
    """The limbs as capsules (:mod:`pmcam.machine.bodies`), in the length unit: radii of the
    PUS links, the SPU struts, the centre link, the PUS rails and the spindle; the
    spindle's extent along the tool axis from the TCP; the clearance two bodies keep."""
    link: float
    strut: float
    centre: float
    rail: float
    spindle: float
    spindle_from: float
    spindle_to: float
    clearance: float


@dataclass(frozen=True)
class Machine:
    """A whole machine; parse it with :func:`read_machine` or :meth:`Machine.from_toml`, load it for
    use with :func:`pmcam.machine.rest.load_machine`."""
    name: str
    length_unit: str
    geometry: Geometry
    actuators: Actuators
    passive_max_angle: float          # rad, link to mounting axis
    singularity: Singularity
    tilt_max: float                   # rad
    torsion_max: float                # rad
    tool_in_platform: np.ndarray      # (4, 4)
    feed_default: float               # length units per minute
    retract: float                    # length unit: how far the tool backs off along its axis to reconfigure
    workpiece_in_base: np.ndarray     # (4, 4)
    rest_pose: np.ndarray             # (6,) platform pose, length unit and rad
    rest_alpha: float                 # rad
    bodies: Bodies | None = None      # None: limbs as lines (no clearance constraint)
    obstacles: tuple = ()             # the part and fixture meshes (pmcam.machine.obstacles), workpiece frame
    setup: SetupBounds | None = None
    source: str = "seed"
    settings: dict = field(default_factory=dict, repr=False)   # the merged TOML tree

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> "Machine":
        """Parse a machine file, inheriting every key it leaves out from ``seed``. Pure: the
        rest configuration is checked where a machine is loaded for use
        (:func:`pmcam.machine.rest.load_machine`)."""
        path = Path(path)
        return cls.from_toml_text(read_text(path), source=str(path))

    @classmethod
    def from_toml_text(cls, text: str, *, source: str = "<string>") -> "Machine":
        """Parse a machine file's text (as :meth:`from_toml`)."""
        tree = load_toml(text, source)
        return _build(merge(_parent_tree(tree, source), tree, source, prefix=""), source)

    def with_work_offset(self, origin) -> "Machine":
        """A copy whose workpiece frame origin is ``origin`` (3,), base frame, length unit."""
        origin = np.asarray(origin, dtype=float).reshape(3)
        workpiece = self.workpiece_in_base.copy()
        workpiece[:3, 3] = origin
        settings = self._settings_with("workpiece", origin=[float(v) for v in origin])
        return dataclasses.replace(self, workpiece_in_base=workpiece, settings=settings)

    def with_workpiece(self, workpiece_in_base: np.ndarray) -> "Machine":
        """A copy whose workpiece frame is ``workpiece_in_base`` (4, 4), base frame, as a
        machine file that sets its origin and ZYZ angles (deg) gives it: the frame of those
        numbers (equal to ``workpiece_in_base`` to round-off), so that a file written with
        them exactly (:mod:`pmcam.placement.setup_file`) loads the very same machine."""
        pose = transforms_to_poses(np.array(workpiece_in_base, dtype=float)[None])[0]
        settings = self._settings_with("workpiece", origin=[float(v) for v in pose[:3]],
                                       zyz_deg=[float(v) for v in np.degrees(pose[3:])])
        workpiece = _frame(settings, "workpiece", "origin", self.name)
        return dataclasses.replace(self, workpiece_in_base=workpiece, settings=settings)

    def with_obstacles(self, obstacles) -> "Machine":
        """A copy with the part and fixture meshes ``obstacles`` (workpiece frame), which the
        bodies keep their clearance from."""
        return dataclasses.replace(self, obstacles=tuple(obstacles))

    def _settings_with(self, table: str, **values) -> dict:
        """The settings with ``values`` set in ``table``: a new dict and table, the other
        tables shared (no one changes them in place; a deep copy cost a search 3 %)."""
        return {**self.settings, table: {**self.settings[table], **values}}

    def with_retract(self, retract: float) -> "Machine":
        """A copy whose tool backs off ``retract`` (length unit) to reconfigure."""
        settings = self._settings_with("tool", retract=float(retract))
        return dataclasses.replace(self, retract=float(retract), settings=settings)

    # --- frames -----------------------------------------------------------------
    def tool_poses_to_platform(self, tool_in_workpiece: np.ndarray) -> np.ndarray:
        """Platform-in-base transforms (n, 4, 4) of tool (TCP) frames in the workpiece.

        ``T_platform_in_base = T_workpiece_in_base T_tool_in_workpiece T_tool_in_platform^-1``
        """
        return self.workpiece_in_base @ tool_in_workpiece @ invert_transforms(self.tool_in_platform)

    def platform_to_tool_poses(self, platform_in_base: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`tool_poses_to_platform`: tool-in-workpiece transforms (n, 4, 4)."""
        return invert_transforms(self.workpiece_in_base) @ platform_in_base @ self.tool_in_platform

    def tool_frames(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """TCP positions (k, 3) and tool axes (k, 3), base frame, of platform poses (k, 6)."""
        tool = poses_to_transforms(poses) @ self.tool_in_platform
        return tool[:, :3, 3], tool[:, :3, 2]

    def backed_off(self, pose, distance: float) -> np.ndarray:
        """The platform pose (6,) moved ``distance`` along the tool axis, its orientation kept."""
        pose = np.array(pose, dtype=float)
        pose[:3] += distance * self.tool_frames(pose[None])[1][0]
        return pose

    def to_toml(self) -> str:
        """The machine as used, as a complete TOML file (for log attachments)."""
        return dump_toml(self.settings)


BUNDLED = ("seed", "seed-dm")


def read_machine(name_or_path: str | os.PathLike | None = None) -> Machine:
    """Parse a bundled machine by name (``seed``, ``seed-dm``) or a machine file by path
    (pure; :func:`pmcam.machine.rest.load_machine` loads one for use)."""
    if name_or_path is None:
        name_or_path = "seed"
    name = str(name_or_path)
    if name in BUNDLED:
        return Machine.from_toml_text(_bundled_text(name), source=name)
    path = Path(name)
    if not path.exists():
        raise MachineFileError(path, "", "no such machine file (bundled machines: "
                               + ", ".join(BUNDLED) + ")")
    return Machine.from_toml(path)


# --- parsing --------------------------------------------------------------------

def _bundled_text(name: str) -> str:
    return resources.files("pmcam.machine").joinpath("bundled", f"{name}.toml").read_text("utf-8")


def _seed_tree() -> dict:
    return load_toml(_bundled_text("seed"), "seed")


def _parent_tree(tree: dict, source: str, depth: int = 0) -> dict:
    """The tree a machine file inherits from: ``seed``'s, or that of the machine its
    ``inherits`` key names (a bundled machine, or a file, relative to this file's
    directory), which is taken out of ``tree``."""
    parent = tree.pop("inherits", None)
    if parent is None:
        return _seed_tree()
    if not isinstance(parent, str) or not parent:
        raise MachineFileError(source, "inherits", f"expected a machine name or file, got {parent!r}")
    if parent in BUNDLED:
        text = _bundled_text(parent)
    else:
        path = Path(parent) if Path(parent).is_absolute() or source.startswith("<") else Path(source).parent / parent
        if depth > 8 or not path.is_file():
            raise MachineFileError(source, "inherits", f"no machine file {path}" if depth <= 8
                                   else "machine files inherit from each other in a loop")
        text, source = read_text(path), str(path)
    parent_tree = load_toml(text, source)
    return merge(_parent_tree(parent_tree, source, depth + 1), parent_tree, source, prefix="")


def _geometry(tree: dict, source: str) -> Geometry:
    geometry = Geometry(**{k: number(tree, f"geometry.{k}", source, positive=True)
                           for k in ("R", "r", "a", "b", "c")})
    if geometry.a <= geometry.R - geometry.r:
        raise MachineFileError(
            source, "geometry.a",
            f"link too short to reach: a = {geometry.a:g} must exceed R - r = "
            f"{geometry.R - geometry.r:g} for the PUS limbs to reach the platform")
    if geometry.c <= geometry.b:
        raise MachineFileError(source, "geometry.c",
                               f"link too short to reach: c = {geometry.c:g} must exceed b = "
                               f"{geometry.b:g} to hold the platform above the base")
    return geometry


def _actuators(tree: dict, source: str) -> Actuators:
    limits = {k: vector(tree, f"actuators.{k}", source, N_ACTUATORS,
                         positive=k not in ("stroke_min", "stroke_max"))
              for k in ("stroke_min", "stroke_max", "velocity_max", "acceleration_max", "jerk_max")}
    for i in range(N_ACTUATORS):
        if limits["stroke_min"][i] >= limits["stroke_max"][i]:
            raise MachineFileError(
                source, f"actuators.stroke_min[{i}]",
                f"min above max for {ACTUATOR_NAMES[i]}: {limits['stroke_min'][i]:g} >= "
                f"{limits['stroke_max'][i]:g} (actuators.stroke_max[{i}])")
    for i in (2, 4):   # SPU struts: lengths
        if limits["stroke_min"][i] < 0:
            raise MachineFileError(source, f"actuators.stroke_min[{i}]",
                                   f"a strut length cannot be negative, got {limits['stroke_min'][i]:g}")
    return Actuators(**limits)


def _singularity(tree: dict, source: str) -> Singularity:
    singularity = Singularity(**{
        k: number(tree, f"singularity.{k}", source, nonnegative=True)
        for k in ("det_jtheta5_min", "sigma_min_jtheta_min", "sigma_min_ja_min",
                  "kappa_v_min", "kappa_w_min")})
    for k in ("kappa_v_min", "kappa_w_min"):
        if getattr(singularity, k) > 1:
            raise MachineFileError(source, f"singularity.{k}",
                                   f"an inverse condition number is at most 1, got {getattr(singularity, k):g}")
    return singularity


def _frame(tree: dict, section: str, position_key: str, source: str) -> np.ndarray:
    """A (4, 4) frame from a section's position (3,) and ``zyz_deg`` (3,) keys."""
    return poses_to_transforms(np.concatenate([
        vector(tree, f"{section}.{position_key}", source, 3),
        np.radians(vector(tree, f"{section}.zyz_deg", source, 3))]))


def _bodies(tree: dict, source: str) -> Bodies:
    keys = ("link_radius", "strut_radius", "centre_radius", "rail_radius", "spindle_radius")
    radii = [number(tree, f"bodies.{k}", source, nonnegative=True) for k in keys]
    spindle = [number(tree, f"bodies.spindle_{k}", source) for k in ("from", "to")]
    if spindle[0] > spindle[1]:
        raise MachineFileError(source, "bodies.spindle_from", "beyond bodies.spindle_to")
    return Bodies(*radii, *spindle, number(tree, "bodies.clearance", source, nonnegative=True))


def _build(tree: dict, source: str) -> Machine:
    name = tree["name"]
    if not isinstance(name, str) or not name:
        raise MachineFileError(source, "name", f"expected a non-empty string, got {name!r}")
    unit = tree["length_unit"]
    if unit not in LENGTH_UNITS_M:
        raise MachineFileError(source, "length_unit",
                               f"expected one of {', '.join(LENGTH_UNITS_M)}, got {unit!r}")
    geometry = _geometry(tree, source)
    actuators = _actuators(tree, source)
    singularity = _singularity(tree, source)
    tool = _frame(tree, "tool", "tcp_offset", source)
    workpiece = _frame(tree, "workpiece", "origin", source)
    setup = SetupBounds(vector(tree, "setup.centre_min", source, 3), vector(tree, "setup.centre_max", source, 3),
                        vector(tree, "setup.yaw_deg", source, 2),
                        number(tree, "setup.tilt_max_deg", source, nonnegative=True))
    for key, low, high in [*((f"centre_min[{i}]", setup.centre_min[i], setup.centre_max[i]) for i in range(3)),
                           ("yaw_deg", *setup.yaw_deg)]:
        if low > high:
            raise MachineFileError(source, f"setup.{key}", "min above max" + (" (setup.centre_max)" if "[" in key else ""))
    rest = vector(tree, "rest.pose", source, 6).copy()
    rest[3:] = np.radians(rest[3:])
    rest.setflags(write=False)
    return Machine(
        name=name, length_unit=unit, geometry=geometry, actuators=actuators,
        passive_max_angle=angle(tree, "passive_joints.max_angle_deg", source),
        singularity=singularity,
        tilt_max=angle(tree, "orientation.tilt_max_deg", source),
        torsion_max=angle(tree, "orientation.torsion_max_deg", source),
        tool_in_platform=tool,
        feed_default=number(tree, "tool.feed_default", source, positive=True),
        retract=number(tree, "tool.retract", source, positive=True),
        workpiece_in_base=workpiece, rest_pose=rest,
        rest_alpha=math.radians(number(tree, "rest.alpha_deg", source)), setup=setup, bodies=_bodies(tree, source),
        source=source, settings=tree)


