"""``pmcam export``: a logged plan as controllers play it, at a servo period.

The log keeps its joints at the log rate (20 Hz), not at a servo period; it also keeps
what made the plan: the toolpath and the machine file as used (attachments) and the
options (metadata). The export plans again from them, checks that the plan so made is
the logged one (every logged joint position, and the cycle time), and samples the plan's
own profile at the servo period (the timing samples it at any rate; no new fit). Files,
in the machine's unit: LinuxCNC's (:mod:`pmcam.export.linuxcnc`), ROS 2's
(:mod:`pmcam.export.ros2`) and a CSV of t and L1..L7.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pmcam.errors import LogFileError, RefusedError
from pmcam.export import limiter_check, peak_shares, refuse_limited, servo_stream, write_linuxcnc, write_ros2
from pmcam.jobs.inputs import InputOptions
from pmcam.machine.model import ACTUATOR_NAMES, LENGTH_UNITS_M
from pmcam.machine.rest import rest_actuators
from pmcam.resolve import ResolutionSettings, resolve
from pmcam.timing import TimingSettings, time_plan
from pmcam.files.atomic import write_csv

FORMS = ("linuxcnc", "ros2", "csv")
#: A re-made plan's logged joint positions may differ from the log's by this much
#: (machine unit) and still be the logged plan.
REPRODUCED = 1e-9


@dataclass
class ExportOutcome:
    files: list
    samples: int
    period: float
    cycle_time: float
    velocity_share: np.ndarray           # (7,) largest finite-difference velocity / limit
    acceleration_share: np.ndarray       # (7,)
    unit: str
    warnings: list = field(default_factory=list)


def _log_parts(log_path, workdir: Path) -> tuple[dict, Path, Path]:
    """The log's pmcam metadata, and its toolpath and machine attachments written to ``workdir``."""
    from mcap.reader import make_reader
    from pmcam.log import read_log
    meta = read_log(log_path).metadata.get("pmcam")
    if not meta or "settings" not in meta:
        raise LogFileError(log_path, "no pmcam metadata record: not a log pmcam plan wrote")
    with open(log_path, "rb") as f:
        attachments = list(make_reader(f).iter_attachments())
    machine = [a for a in attachments if a.media_type == "application/toml"]
    toolpath = [a for a in attachments if a.media_type == "text/plain"]
    if not machine or not toolpath:
        raise LogFileError(log_path, "the log lacks its toolpath or machine attachment")
    paths = []
    for a in (toolpath[0], machine[0]):
        path = workdir / Path(a.name).name
        path.write_bytes(a.data)
        paths.append(path)
    meshes = {}
    for a in attachments:
        if a.media_type == "model/stl" and a.name in ("part.stl", "fixture.stl"):
            meshes[a.name[:-4]] = workdir / f"mesh-{a.name}"
            meshes[a.name[:-4]].write_bytes(a.data)
    return meta, paths[0], paths[1], meshes


def _options(settings: dict, machine_path: Path, rate: float, meshes: dict):
    """InputOptions, ResolutionSettings and TimingSettings as the plan had them."""
    axis = settings.get("tool_axis")
    inputs = InputOptions(machine=str(machine_path), units=settings.get("units"), fmt=settings.get("format", "auto"),
                          tool_axis=None if axis is None else tuple(axis), tolerance=settings["tolerance"],
                          source_kinematics=settings.get("source_kinematics"),
                          arc_centres=settings.get("arc_centres", "auto"),
                          part=_mesh(meshes, "part"), fixture=_mesh(meshes, "fixture"))
    resolution = ResolutionSettings(objective=settings["objective"], smoothness=settings["smoothness"],
                                    torsion_weight=settings["torsion_weight"],
                                    dexterity_floor=settings["dexterity_floor"], reconfigure=settings["reconfigure"],
                                    torsion_margin_deg=settings.get("torsion_margin_deg", 0.0))
    t = TimingSettings()
    timing = TimingSettings(feed=settings["feed"], tolerance=settings["tolerance"],
                            angle_tolerance=settings.get("angle_tolerance", t.angle_tolerance),
                            blend_max_deg=settings.get("blend_max_deg", t.blend_max_deg), rate=rate)
    return inputs, resolution, timing


def _mesh(meshes: dict, name: str) -> str | None:
    return str(meshes[name]) if name in meshes else None


def _logged_positions(log_path, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The log's /joints: stamps (ns, k) and positions (k, 7) in the machine unit."""
    from pmcam.log import iter_messages
    stamps, positions = [], []
    for ns, m in iter_messages(log_path, "/joints"):
        stamps.append(ns)
        positions.append([j["position"] / scale for j in m["joints"]])
    return np.array(stamps, dtype=np.int64), np.array(positions)


def _check_reproduced(log_path, meta: dict, samples, scale: float) -> None:
    """Refuse unless the plan made again is the logged one."""
    from pmcam.files import arrays as store
    stamps, logged = _logged_positions(log_path, scale)
    base = int(meta["time_base_ns"])
    ours = np.round(np.asarray(samples.t) * 1e9).astype(np.int64) + base
    at = np.searchsorted(ours, stamps)
    version = meta.get("version", "?")
    if len(stamps) == 0 or at.max() >= len(ours) or np.any(ours[np.minimum(at, len(ours) - 1)] != stamps):
        raise RefusedError(f"{log_path}: the plan made again from the log's attachments is not the logged one "
                           f"(its samples fall at other times; pmcam {version} wrote the log)")
    off = np.abs(store.take(samples.position, at) - logged).max()
    if off > REPRODUCED:
        raise RefusedError(f"{log_path}: the plan made again from the log's attachments is not the logged one "
                           f"(joint positions differ by up to {off:.3g}; pmcam {version} wrote the log)")


def replan(log_path, period: float, progress=None):
    """The machine and the timing of the logged plan, sampled at ``period`` (s)."""
    with tempfile.TemporaryDirectory(prefix="pmcam-export-") as tmp:
        meta, toolpath_path, machine_path, meshes = _log_parts(log_path, Path(tmp))
        try:
            settings = json.loads(meta["settings"])
            inputs, resolution_settings, timing = _options(settings, machine_path, settings["rate"], meshes)
        except (KeyError, TypeError, ValueError) as exc:
            raise LogFileError(log_path, f"the log's settings record is incomplete ({exc})") from None
        for name in ("part", "fixture"):
            if settings.get(name) and name not in meshes:
                raise LogFileError(log_path, f"the plan kept clear of a {name} mesh that the log does not attach")
        machine, toolpath = inputs.load(toolpath_path)
        resolution = resolve(machine, toolpath, resolution_settings, progress=progress)
        if not resolution.ok:
            raise RefusedError(f"{log_path}: the plan made again from the log's attachments is refused")
        timed = time_plan(machine, toolpath, resolution, timing)
        scale = LENGTH_UNITS_M[machine.length_unit]
        _check_reproduced(log_path, meta, timed.samples, scale)
        if abs(period * settings["rate"] - 1.0) > 1e-12:
            timed = time_plan(machine, toolpath, resolution, dataclasses.replace(timing, rate=1.0 / period))
    return machine, timed, int(meta["time_base_ns"]), Path(toolpath.source).name


def run_export(log_path, directory, period: float = 1e-3, forms=FORMS, progress=None) -> ExportOutcome:
    """Export the logged plan at ``period`` (s) in ``forms`` to ``directory`` (created);
    the files are named after the log."""
    machine, timed, base, source = replan(log_path, period, progress)
    return export_plan(machine, timed.samples, directory, Path(log_path).stem, period, forms, base, source)


def export_plan(machine, samples, directory, name: str, period: float = 1e-3, forms=FORMS, start_ns: int = 0,
                source: str = "") -> ExportOutcome:
    """Write a plan's samples (taken a servo ``period`` apart) in ``forms``, after checking
    that they start and end at rest and that no joint's limiter would change them."""
    stream = servo_stream(samples, period, rest_actuators(machine), ACTUATOR_NAMES, machine.length_unit, start_ns)
    vmax, amax = machine.actuators.velocity_max, machine.actuators.acceleration_max
    refuse_limited(stream, limiter_check(stream, vmax, amax), "the stream")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if "linuxcnc" in forms:
        files += write_linuxcnc(out, stream, vmax, amax, name, source or name)
    if "ros2" in forms:
        files.append(out / f"{name}-ros2.mcap")
        write_ros2(files[-1], stream)
    if "csv" in forms:
        files.append(out / f"{name}.csv")
        write_csv(files[-1], ["t", *ACTUATOR_NAMES], [stream.t, *stream.position.T], ["%.6f"] + ["%.17g"] * 7)
    vs, as_ = peak_shares(stream, vmax, amax)
    return ExportOutcome(files, len(stream.position), period, float(stream.t[-1]), vs, as_, machine.length_unit)
