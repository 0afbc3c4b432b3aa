"""MCAP logs of plans, replayable in Foxglove (spec/interfaces.md, "Logs").

Encoding: JSON messages on channels with JSON Schema schemas named after Foxglove's
well-known schemas (``foxglove.JointStates``, ``foxglove.FrameTransform``,
``foxglove.PoseInFrame``, ``foxglove.SceneUpdate``, ``foxglove.Log``) and pmcam's own
``pmcam.Metrics``. No message holds NaN or infinity.

Time: one fixed time base per plan (the plan's start, in nanoseconds since the Unix
epoch); a sample at plan time t (s) is logged at ``base + round(t * 1e9)`` and carries that
same time as its own timestamp. Messages of all topics are merged in time order, so log
times never decrease across the file. Lengths in the log are in metres (Foxglove's
unit), converted from the machine unit; angles in messages are radians except where a
field name ends in ``_deg``.

The file is written to a temporary name beside the target and renamed when complete.
"""

from __future__ import annotations

import heapq
import json
import math
import struct
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, store
from .dexterity import dexterity_indices
from .errors import LogFileError
from .frames import poses_to_transforms, wrap_angle
from .kinematics import forward_kinematics, platform_geometry
from .machine import ACTUATOR_NAMES, LENGTH_UNITS_M, Machine
from .report import atomic_output
from .timing import Samples

TOPICS = {"/joints": "foxglove.JointStates", "/tf": "foxglove.FrameTransform",
          "/tcp": "foxglove.PoseInFrame", "/scene": "foxglove.SceneUpdate",
          "/metrics": "pmcam.Metrics", "/log": "foxglove.Log"}

_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
SCHEMAS = {
    "foxglove.JointStates": {"title": "foxglove.JointStates", "type": "object", "properties": {
        "timestamp": _TIME, "joints": {"type": "array", "items": {"type": "object", "properties": {
            "name": {"type": "string"}, "position": {"type": "number"}, "velocity": {"type": "number"},
            "acceleration": {"type": "number"}, "effort": {"type": "number"}}}}}},
    "foxglove.FrameTransform": {"title": "foxglove.FrameTransform", "type": "object", "properties": {
        "timestamp": _TIME, "parent_frame_id": {"type": "string"}, "child_frame_id": {"type": "string"},
        "translation": _VEC3, "rotation": _QUAT}},
    "foxglove.PoseInFrame": {"title": "foxglove.PoseInFrame", "type": "object", "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}},
    "foxglove.SceneUpdate": {"title": "foxglove.SceneUpdate", "type": "object", "properties": {
        "deletions": {"type": "array"}, "entities": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": _TIME, "frame_locked": {"type": "boolean"},
            "lines": {"type": "array", "items": {"type": "object", "properties": {
                "type": {"type": "integer"}, "pose": _POSE, "thickness": {"type": "number"},
                "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": _VEC3},
                "color": _COLOR}}}}}}}},
    "foxglove.Log": {"title": "foxglove.Log", "type": "object", "properties": {
        "timestamp": _TIME, "level": {"type": "integer"}, "message": {"type": "string"},
        "name": {"type": "string"}, "file": {"type": "string"}, "line": {"type": "integer"}}},
    "pmcam.Metrics": {"title": "pmcam.Metrics", "type": "object", "properties": {
        "timestamp": _TIME, "s": {"type": "number"}, "row": {"type": "integer"},
        "kappa_v": {"type": "number"}, "kappa_w": {"type": "number"}, "sigma_min_ja": {"type": "number"},
        "alpha_deg": {"type": "number"}, "torsion_deg": {"type": "number"}, "feed": {"type": "number"},
        "tcp_speed": {"type": "number"}, "cutting": {"type": "boolean"}}},
}

LOG_WARNING = 3                  # foxglove.Log level


@dataclass(frozen=True)
class LogSettings:
    log_rate: float = 20.0       # Hz: /joints, /tf, /tcp, /metrics (an hour-long plan stays small)
    scene_rate: float = 10.0     # Hz: /scene, a viewer's frame rate
    path_points: int = 20_000    # the most toolpath points the /scene line shows


def _stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


def _finite(x: float) -> float:
    x = float(x)
    return x if math.isfinite(x) else 0.0


def _quat(rotation: np.ndarray) -> dict:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def _vec(p, scale) -> dict:
    return {"x": _finite(p[0] * scale), "y": _finite(p[1] * scale), "z": _finite(p[2] * scale)}


def sample_poses(machine: Machine, samples, resolution, times_index) -> tuple[np.ndarray, np.ndarray]:
    """Platform poses (k, 6) and centre-limb angles (k,) at the logged samples, by forward
    kinematics of the actuator values, warm-started from the resolved pose of the row being
    cut or from the previous logged sample."""
    idx = np.asarray(times_index)
    poses = np.empty((len(idx), 6))
    alphas = np.empty(len(idx))
    previous = machine.rest_pose
    rows = samples.row[idx]
    cutting = np.isfinite(rows)
    cut = np.flatnonzero(cutting)
    for a, b in store.chunks(0, len(cut)):         # (Newton's transients run to KB a sample)
        at = cut[a:b]
        guess = resolution.poses[np.clip(np.round(rows[at]).astype(int), 0, len(resolution.poses) - 1)]
        fk = forward_kinematics(machine.geometry, samples.position[idx[at]], guess)
        poses[at], alphas[at] = fk.poses, fk.alphas
    for j in np.flatnonzero(~cutting):
        if j > 0:
            previous = poses[j - 1]
        fk = forward_kinematics(machine.geometry, samples.position[idx[j]:idx[j] + 1], previous)
        poses[j], alphas[j] = fk.poses[0], fk.alphas[0]
    return poses, alphas


def write_plan_log(path, machine: Machine, toolpath, resolution, timing, *, command: str,
                   settings: dict, toolpath_file, warnings: list[str],
                   log: LogSettings | None = None) -> dict:
    """Write the MCAP log of a plan to ``path`` (atomically). Returns message counts."""
    from mcap.writer import CompressionType, IndexType, Writer

    log = log or LogSettings()
    samples = timing.samples
    rate = 1.0 / float(np.median(np.diff(samples.t[:store.LIMITS.chunk_rows]))) if len(samples.t) > 1 else 1.0
    base = int(time.time()) * 1_000_000_000
    scale = LENGTH_UNITS_M[machine.length_unit]          # machine unit to metres
    step = max(1, int(round(rate / log.log_rate)))
    logged = np.unique(np.append(np.arange(0, len(samples.t), step), len(samples.t) - 1))
    # the logged samples alone, gathered a chunk at a time (the trajectory may be on disk)
    samples = Samples(*(store.take(getattr(samples, f), logged)
                        for f in ("t", "position", "velocity", "acceleration", "row")))
    logged = np.arange(len(logged))
    poses, alphas = sample_poses(machine, samples, resolution, logged)
    platform_in_base = poses_to_transforms(poses)
    tool_in_base = platform_in_base @ machine.tool_in_platform
    dex = dexterity_indices(machine.geometry, poses, alphas[:, None])
    scene_step = max(1, int(round(log.log_rate / log.scene_rate)))
    counts = {t: 0 for t in TOPICS}

    def ns(i):
        return base + int(round(float(samples.t[i]) * 1e9))

    def joints():
        for i in logged:
            stamp = ns(i)
            yield stamp, "/joints", {"timestamp": _stamp(stamp), "joints": [
                {"name": name, "position": _finite(samples.position[i, k] * scale),
                 "velocity": _finite(samples.velocity[i, k] * scale),
                 "acceleration": _finite(samples.acceleration[i, k] * scale)}
                for k, name in enumerate(ACTUATOR_NAMES)]}

    tool_rot = _quat(machine.tool_in_platform[:3, :3])
    tool_pos = _vec(machine.tool_in_platform[:3, 3], scale)

    def frames():
        for j, i in enumerate(logged):
            stamp = ns(i)
            yield stamp, "/tf", {"timestamp": _stamp(stamp), "parent_frame_id": "base", "child_frame_id": "platform",
                                 "translation": _vec(platform_in_base[j, :3, 3], scale),
                                 "rotation": _quat(platform_in_base[j, :3, :3])}
            yield stamp, "/tf", {"timestamp": _stamp(stamp), "parent_frame_id": "platform", "child_frame_id": "tool",
                                 "translation": tool_pos, "rotation": tool_rot}

    def tcp():
        for j, i in enumerate(logged):
            stamp = ns(i)
            yield stamp, "/tcp", {"timestamp": _stamp(stamp), "frame_id": "base", "pose": {
                "position": _vec(tool_in_base[j, :3, 3], scale), "orientation": _quat(tool_in_base[j, :3, :3])}}

    tcp_speed = np.zeros(len(logged))
    if len(logged) > 1:
        d = np.linalg.norm(np.diff(tool_in_base[:, :3, 3], axis=0), axis=1) / np.maximum(np.diff(samples.t[logged]), 1e-12)
        tcp_speed[1:] = d * 60.0                         # length unit per minute, as the feed

    def metrics():
        for j, i in enumerate(logged):
            stamp = ns(i)
            row = samples.row[i]
            cutting = bool(np.isfinite(row))
            r = int(np.clip(np.round(row), 0, len(toolpath) - 1)) if cutting else -1
            yield stamp, "/metrics", {
                "timestamp": _stamp(stamp), "s": _finite(resolution.s[r]) if cutting else 0.0, "row": r + 1 if cutting else 0,
                "kappa_v": _finite(dex.kappa_v[j, 0]), "kappa_w": _finite(dex.kappa_w[j, 0]),
                "sigma_min_ja": _finite(dex.sigma_min_ja[j, 0]),
                "alpha_deg": _finite(math.degrees(wrap_angle(alphas[j]))),
                "torsion_deg": _finite(math.degrees(wrap_angle(poses[j, 3] + poses[j, 5]))),
                "feed": _finite(_feed(toolpath, machine, r)) if cutting else 0.0, "tcp_speed": _finite(tcp_speed[j]),
                "cutting": cutting}

    g = machine.geometry
    base_pts = g.base_points

    def scene():
        for j in range(0, len(logged), scene_step):
            i = logged[j]
            stamp = ns(i)
            plat = platform_geometry(g, poses[j:j + 1])
            n_pts = plat.joints[0]
            lower = np.array(base_pts)
            lower[[0, 1, 3], 2] = samples.position[i, [0, 1, 3]]           # PUS sliders
            u6 = np.array([samples.position[i, 5], samples.position[i, 6], 0.0])
            limb_points = []
            for k in range(5):
                limb_points += [_vec(lower[k], scale), _vec(n_pts[k], scale)]
            limb_points += [_vec(u6, scale), _vec(n_pts[5], scale), _vec(n_pts[5], scale),
                            _vec(poses[j, :3], scale)]
            entities = [
                _entity(stamp, "limbs", 2, limb_points, (0.9, 0.6, 0.1, 1.0), 0.003),
                _entity(stamp, "platform", 1, [_vec(p, scale) for p in n_pts[:5]], (0.2, 0.6, 1.0, 1.0), 0.003),
            ]
            if j == 0:
                entities.append(_entity(stamp, "base", 1, [_vec(p, scale) for p in base_pts], (0.6, 0.6, 0.6, 1.0), 0.004))
                shown = preview_rows(toolpath, log.path_points)
                path_base = ((machine.workpiece_in_base[:3, :3] @ toolpath.positions[shown].T).T
                             + machine.workpiece_in_base[:3, 3])
                entities.append(_entity(stamp, "toolpath", 0, [_vec(p, scale) for p in path_base],
                                        (0.1, 0.8, 0.3, 1.0), 0.001))
            yield stamp, "/scene", {"deletions": [], "entities": entities}

    def messages():
        first = base + int(round(float(samples.t[0]) * 1e9))
        for text in warnings:
            yield first, "/log", {"timestamp": _stamp(first), "level": LOG_WARNING, "message": text,
                                  "name": "pmcam", "file": "", "line": 0}

    metadata = {"version": __version__, "machine": machine.name, "command": command,
                "time_base_ns": str(base), "cycle_time": f"{timing.cycle_time:.6f}",
                "settings": json.dumps(settings, sort_keys=True), "log_rate": str(log.log_rate),
                "length_unit": "m (converted from " + machine.length_unit + ")"}

    with atomic_output(path, "wb") as handle:
        writer = Writer(handle, compression=CompressionType.ZSTD, index_types=IndexType.ALL,
                        use_chunking=True, chunk_size=1 << 20)
        writer.start(profile="", library=f"pmcam {__version__}")
        channels = {}
        for topic, schema_name in TOPICS.items():
            sid = writer.register_schema(name=schema_name, encoding="jsonschema",
                                         data=json.dumps(SCHEMAS[schema_name]).encode())
            channels[topic] = writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for stamp, topic, message in heapq.merge(messages(), joints(), frames(), tcp(), metrics(), scene(),
                                                 key=lambda m: m[0]):
            writer.add_message(channels[topic], log_time=stamp, publish_time=stamp,
                               data=json.dumps(message, allow_nan=False, separators=(",", ":")).encode())
            counts[topic] += 1
        writer.add_metadata("pmcam", metadata)
        attach_file(writer, base, Path(toolpath.source).name, "text/plain", toolpath_file)
        writer.add_attachment(create_time=base, log_time=base, name=f"{machine.name}.toml",
                              media_type="application/toml", data=machine.to_toml().encode())
        writer.finish()
    return counts


def _feed(toolpath, machine, row):
    feed = float(toolpath.feed[row])
    return machine.feed_default if math.isnan(feed) else feed


def attach_file(writer, stamp: int, name: str, media_type: str, path, block: int = 1 << 20):
    """Attach a file to an MCAP being written, copied a block at a time: the toolpath of
    a million-pose job runs to a hundred MB, and ``Writer.add_attachment`` holds two or
    three copies of its data in memory. The record is the one ``add_attachment`` writes
    (opcode, length, log and create time, name, media type, data, CRC-32 of the fields),
    entered in the writer's attachment index and statistics. A writer without those
    internals (another mcap release) gets the file through ``add_attachment``."""
    from mcap.opcode import Opcode
    from mcap.records import AttachmentIndex

    path = Path(path)
    parts = [getattr(writer, "_Writer__" + k, None) for k in ("stream", "attachment_indexes", "statistics")]
    if any(p is None for p in parts) or getattr(writer, "_Writer__enable_data_crcs", True):
        writer.add_attachment(create_time=stamp, log_time=stamp, name=name, media_type=media_type,
                              data=path.read_bytes())
        return
    stream, indexes, statistics = parts
    writer._Writer__flush()
    size = path.stat().st_size
    fields = (struct.pack("<QQ", stamp, stamp) + _prefixed(name) + _prefixed(media_type)
              + struct.pack("<Q", size))
    offset = stream.tell()
    stream.write(struct.pack("<BQ", Opcode.ATTACHMENT, len(fields) + size + 4) + fields)
    crc = zlib.crc32(fields)
    with open(path, "rb") as f:
        copied = 0
        while chunk := f.read(block):
            stream.write(chunk)
            crc = zlib.crc32(chunk, crc)
            copied += len(chunk)
    if copied != size:
        raise OSError(f"{path} changed while it was attached to the log")
    stream.write(struct.pack("<I", crc))
    statistics.attachment_count += 1
    indexes.append(AttachmentIndex(offset=offset, length=stream.tell() - offset, create_time=stamp,
                                   log_time=stamp, data_size=size, name=name, media_type=media_type))


def _prefixed(text: str) -> bytes:
    data = text.encode()
    return struct.pack("<I", len(data)) + data


def preview_rows(toolpath, most: int) -> np.ndarray:
    """Rows of the toolpath that the /scene line shows: all of them up to ``most``, else
    ``most`` spread evenly along the rows, with every rapid row and the last one (a
    million-pose finishing path would otherwise put a million points in one message)."""
    n = len(toolpath.positions)
    if n <= most:
        return np.arange(n)
    return np.unique(np.concatenate([np.linspace(0, n - 1, most).round().astype(int),
                                     np.flatnonzero(toolpath.rapid), [n - 1]]))


def _entity(stamp, ident, line_type, points, color, thickness):
    return {"timestamp": _stamp(stamp), "frame_id": "base", "id": ident, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [], "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
            "triangles": [], "texts": [], "models": [],
            "lines": [{"type": line_type, "pose": {"position": {"x": 0, "y": 0, "z": 0},
                                                   "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                       "thickness": thickness, "scale_invariant": False, "points": points,
                       "color": dict(zip("rgba", color)), "colors": [], "indices": []}]}


# --- reading ---------------------------------------------------------------------------------

@dataclass
class LogContents:
    topics: dict            # topic -> (schema name, message count)
    start_ns: int
    end_ns: int
    metadata: dict
    attachments: list       # names


def read_log(path) -> LogContents:
    """Summary of a log, or a :class:`LogFileError` for a file that is not a complete MCAP."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(8)
            if head[:5] != b"\x89MCAP":
                raise LogFileError(path, "not an MCAP file (bad magic)" if head else "empty file, not an MCAP log")
            f.seek(0)
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise LogFileError(path, "truncated MCAP file: no summary section (was the plan interrupted?)")
            stats = summary.statistics
            topics = {}
            for cid, ch in summary.channels.items():
                schema = summary.schemas.get(ch.schema_id)
                topics[ch.topic] = (schema.name if schema else "", int(stats.channel_message_counts.get(cid, 0)))
            metadata = {}
            for meta in reader.iter_metadata():
                metadata[meta.name] = dict(meta.metadata)
            attachments = [a.name for a in reader.iter_attachments()]
            return LogContents(topics, stats.message_start_time, stats.message_end_time, metadata, attachments)
    except OSError as exc:
        raise LogFileError(path, f"cannot read: {exc.strerror}") from None
    except (McapError, ValueError, KeyError, EOFError) as exc:
        raise LogFileError(path, f"truncated or corrupt MCAP file ({type(exc).__name__}: {exc})") from None


def iter_messages(path, topic: str):
    """(log time ns, decoded JSON message) of one topic."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    try:
        with open(path, "rb") as f:
            for _, _, message in make_reader(f).iter_messages(topics=[topic]):
                yield message.log_time, json.loads(message.data)
    except (McapError, ValueError, EOFError) as exc:
        raise LogFileError(path, f"truncated or corrupt MCAP file ({type(exc).__name__}: {exc})") from None


def flatten(message, prefix="") -> dict:
    """Nested JSON as flat columns: ``a.b``, lists of named items as ``name.field``."""
    out = {}
    if isinstance(message, dict):
        for k, v in message.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(message, list):
        for i, v in enumerate(message):
            key = v.get("name") if isinstance(v, dict) and "name" in v else str(i)
            item = {k: x for k, x in v.items() if k != "name"} if isinstance(v, dict) and "name" in v else v
            out.update(flatten(item, f"{prefix}{key}."))
    else:
        out[prefix[:-1]] = message
    return out
