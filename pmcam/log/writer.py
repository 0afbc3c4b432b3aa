"""Writing the MCAP log of a plan (docs/formats.md, "Logs"), with mcap's public API.

Encoding: JSON messages on channels with JSON Schema schemas (:mod:`.schemas`). Time: one
fixed time base per plan (the plan's start, in nanoseconds since the Unix epoch); a
sample at plan time t (s) is logged at ``base + round(t * 1e9)`` and carries that same
time as its own timestamp. Messages of all topics are merged in time order, so log
times never decrease across the file. The file is written to a temporary name beside
the target and renamed when complete.
"""

from __future__ import annotations

import heapq
import json
import math
import mmap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmcam import __version__
from pmcam.files import arrays as store
from pmcam.errors import InputError
from pmcam.machine.bodies import clearances, pair_names
from pmcam.machine.dexterity import dexterity_indices
from pmcam.machine.kinematics import platform_geometry
from pmcam.machine.frames import poses_to_transforms
from pmcam.files.atomic import atomic_output
from pmcam.machine.kinematics import forward_kinematics
from pmcam.machine.model import LENGTH_UNITS_M, Machine
from pmcam.timing import Samples
from pmcam.log import messages
from pmcam.log.messages import LoggedPlan
from pmcam.log.schemas import SCHEMAS, TOPICS


@dataclass(frozen=True)
class LogSettings:
    log_rate: float = 20.0       # Hz: /joints, /tf, /tcp, /metrics (an hour-long plan stays small)
    scene_rate: float = 10.0     # Hz: /scene, a viewer's frame rate
    path_points: int = 20_000    # the most toolpath points the /scene line shows
    start_time: float | None = None   # s since the epoch of the log's first stamp (None: time_base())


def time_base(start_time: float | None = None, environ=None) -> int:
    """The log's first stamp, ns since the epoch, whole seconds: ``start_time`` (s) where
    given, else the environment's SOURCE_DATE_EPOCH (the reproducible-builds convention:
    the same input and options then give the same bytes), else the current time."""
    import os
    environ = os.environ if environ is None else environ
    if start_time is not None:
        return int(start_time) * 1_000_000_000
    epoch = environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None:
        if not epoch.strip().isdigit():
            raise InputError(f"SOURCE_DATE_EPOCH must be a whole number of seconds since 1970, got {epoch!r}")
        return int(epoch) * 1_000_000_000
    return int(time.time()) * 1_000_000_000


def sample_poses(machine: Machine, samples: Samples, resolution) -> tuple[np.ndarray, np.ndarray]:
    """Platform poses (k, 6) and centre-limb angles (k,) at samples (k of them), by forward
    kinematics of the actuator values, warm-started from the resolved pose of the row being
    cut or from the previous sample."""
    k = len(samples.t)
    poses = np.empty((k, 6))
    alphas = np.empty(k)
    previous = machine.rest_pose
    cutting = np.isfinite(samples.row)
    cut = np.flatnonzero(cutting)
    for a, b in store.chunks(0, len(cut)):         # (Newton's transients run to KB a sample)
        at = cut[a:b]
        guess = resolution.poses[np.clip(np.round(samples.row[at]).astype(int), 0, len(resolution.poses) - 1)]
        fk = forward_kinematics(machine.geometry, samples.position[at], guess)
        poses[at], alphas[at] = fk.poses, fk.alphas
    for j in np.flatnonzero(~cutting):
        if j > 0:
            previous = poses[j - 1]
        fk = forward_kinematics(machine.geometry, samples.position[j:j + 1], previous)
        poses[j], alphas[j] = fk.poses[0], fk.alphas[0]
    return poses, alphas


def preview_rows(toolpath, most: int) -> np.ndarray:
    """Rows of the toolpath that the /scene line shows: all of them up to ``most``, else
    ``most`` spread evenly along the rows, with every rapid row and the last one (a
    million-pose finishing path would otherwise put a million points in one message)."""
    n = len(toolpath.positions)
    if n <= most:
        return np.arange(n)
    return np.unique(np.concatenate([np.linspace(0, n - 1, most).round().astype(int),
                                     np.flatnonzero(toolpath.rapid), [n - 1]]))


def logged_plan(machine: Machine, toolpath, resolution, samples: Samples, base: int, log: LogSettings) -> LoggedPlan:
    """The plan's arrays at the logged samples: every sample a step of the log rate apart,
    and the last."""
    rate = 1.0 / float(np.median(np.diff(samples.t[:store.LIMITS.chunk_rows]))) if len(samples.t) > 1 else 1.0
    step = max(1, int(round(rate / log.log_rate)))
    samples = samples.take(np.unique(np.append(np.arange(0, len(samples.t), step), len(samples.t) - 1)))
    poses, alphas = sample_poses(machine, samples, resolution)
    platform_in_base = poses_to_transforms(poses)
    tool_in_base = platform_in_base @ machine.tool_in_platform
    platform = platform_geometry(machine.geometry, poses)
    dex = dexterity_indices(machine.geometry, poses, alphas[:, None], platform=platform)
    cutting = np.isfinite(samples.row)
    row = np.where(cutting, np.clip(np.round(np.nan_to_num(samples.row)), 0, len(toolpath) - 1), -1).astype(int)
    feed = np.array([_feed(toolpath, machine, r) if c else 0.0 for r, c in zip(row, cutting)])
    tcp_speed = np.zeros(len(samples.t))
    if len(samples.t) > 1:
        d = np.linalg.norm(np.diff(tool_in_base[:, :3, 3], axis=0), axis=1) / np.maximum(np.diff(samples.t), 1e-12)
        tcp_speed[1:] = d * 60.0                         # length unit per minute, as the feed
    clearance = pair = None
    if machine.bodies is not None:
        clearance, pair = (x[:, 0] for x in clearances(machine, platform, samples.position[:, 5:6],
                                                          samples.position[:, 6:7]))
    shown = preview_rows(toolpath, log.path_points)
    path_in_base = ((machine.workpiece_in_base[:3, :3] @ toolpath.positions[shown].T).T
                    + machine.workpiece_in_base[:3, 3])
    return LoggedPlan(
        stamps=[base + int(round(float(t) * 1e9)) for t in samples.t], position=samples.position,
        velocity=samples.velocity, acceleration=samples.acceleration, poses=poses, alphas=alphas,
        platform_in_base=platform_in_base, tool_in_base=tool_in_base, kappa_v=dex.kappa_v[:, 0],
        kappa_w=dex.kappa_w[:, 0], sigma_min_ja=dex.sigma_min_ja[:, 0], cutting=cutting, row=row,
        s=np.where(cutting, resolution.s[np.maximum(row, 0)], 0.0), feed=feed, tcp_speed=tcp_speed,
        path_in_base=path_in_base, clearance=clearance, clearance_pair=pair)


def clearance_entry(plan: LoggedPlan, machine: Machine) -> dict | None:
    """The logged sample whose clearance is least: its value and limit (length unit), the
    pair, the row (1-based, None while positioning) and the time (s); None without bodies."""
    if plan.clearance is None or not np.isfinite(plan.clearance).any():
        return None
    j = int(np.nanargmin(plan.clearance))
    return {"least": float(plan.clearance[j]), "limit": machine.bodies.clearance,
            "pair": pair_names(machine)[int(plan.clearance_pair[j])], "row": int(plan.row[j]) + 1 if plan.row[j] >= 0 else None,
            "time": (plan.stamps[j] - plan.stamps[0]) / 1e9}


def clearance_text(entry: dict, unit: str) -> str:
    where = f"row {entry['row']}" if entry["row"] is not None else "a positioning move"
    return (f"least clearance {entry['least']:.4g} {unit} (at least {entry['limit']:g}), between the "
            f"{entry['pair']}, at {where}, t = {entry['time']:.3f} s")


def least_clearance(plan: LoggedPlan, machine: Machine) -> list[tuple[float, str]]:
    """A notice at the logged sample whose clearance is least (none without bodies)."""
    entry = clearance_entry(plan, machine)
    return [] if entry is None else [(entry["time"], clearance_text(entry, machine.length_unit))]


def _feed(toolpath, machine, row):
    feed = float(toolpath.feed[row])
    return machine.feed_default if math.isnan(feed) else feed


def attach_file(writer, stamp: int, name: str, media_type: str, path) -> None:
    """Attach a file to an MCAP being written, its bytes mapped from the file rather than
    read into a buffer of their own (``add_attachment`` copies them into its records)."""
    path = Path(path)
    with open(path, "rb") as f:
        if path.stat().st_size == 0:
            writer.add_attachment(create_time=stamp, log_time=stamp, name=name, media_type=media_type, data=b"")
            return
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
            writer.add_attachment(create_time=stamp, log_time=stamp, name=name, media_type=media_type, data=data)


def write_plan_log(path, machine: Machine, toolpath, resolution, timing, *, command: str,
                   settings: dict, toolpath_file, warnings: list[str],
                   log: LogSettings | None = None, plan: LoggedPlan | None = None, meshes=None) -> dict:
    """Write the MCAP log of a plan to ``path`` (atomically). Returns message counts.
    ``plan``: the plan at its logged samples where already made (:func:`logged_plan`
    with the same settings); ``meshes``: {"part": path, "fixture": path} of the STL files
    the plan kept clear of, attached as ``part.stl`` and ``fixture.stl``."""
    from mcap.writer import CompressionType, IndexType, Writer

    log = log or LogSettings()
    base = time_base(log.start_time)
    scale = LENGTH_UNITS_M[machine.length_unit]          # machine unit to metres
    if plan is None:
        plan = logged_plan(machine, toolpath, resolution, timing.samples, base, log)
    scene_step = max(1, int(round(log.log_rate / log.scene_rate)))
    worst = int(np.argmin(resolution.dex))
    summary = (f"plan: {toolpath.source} on machine {machine.name}: {len(toolpath)} poses, cycle time "
               f"{timing.cycle_time:.3f} s, minimum dexterity {float(resolution.dex[worst]):.4f} at row {worst + 1}")
    timed = [(0.0, summary), *timing.notices, *least_clearance(plan, machine),
             (timing.cycle_time, f"plan ends: back at rest after {timing.cycle_time:.3f} s")]
    streams = (messages.notices(plan.stamps[0], warnings, sorted(timed, key=lambda n: n[0])), messages.joints(plan, scale),
               messages.frames(plan, machine, scale), messages.tcp(plan, scale), messages.metrics(plan, machine),
               messages.scene(plan, machine, scale, scene_step))
    metadata = {"version": __version__, "machine": machine.name, "command": command,
                "time_base_ns": str(base), "cycle_time": f"{timing.cycle_time:.6f}",
                "settings": json.dumps(settings, sort_keys=True), "log_rate": str(log.log_rate),
                "length_unit": "m (converted from " + machine.length_unit + ")"}
    counts = {t: 0 for t in TOPICS}
    with atomic_output(path, "wb") as handle:
        writer = Writer(handle, compression=CompressionType.ZSTD, index_types=IndexType.ALL,
                        use_chunking=True, chunk_size=1 << 20)
        writer.start(profile="", library=f"pmcam {__version__}")
        channels = {}
        for topic, schema_name in TOPICS.items():
            sid = writer.register_schema(name=schema_name, encoding="jsonschema",
                                         data=json.dumps(SCHEMAS[schema_name]).encode())
            channels[topic] = writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for ns, topic, message in heapq.merge(*streams, key=lambda m: m[0]):
            writer.add_message(channels[topic], log_time=ns, publish_time=ns,
                               data=json.dumps(message, allow_nan=False, separators=(",", ":")).encode())
            counts[topic] += 1
        writer.add_metadata("pmcam", metadata)
        attach_file(writer, base, Path(toolpath.source).name, "text/plain", toolpath_file)
        writer.add_attachment(create_time=base, log_time=base, name=f"{machine.name}.toml",
                              media_type="application/toml", data=machine.to_toml().encode())
        for name, mesh in sorted((meshes or {}).items()):
            attach_file(writer, base, f"{name}.stl", "model/stl", mesh)
        writer.finish()
    return counts
