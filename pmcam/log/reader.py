"""Reading pmcam's MCAP logs back: a summary, one topic's messages, flat columns, and the
scene as a viewer shows it at a time (lengths in metres, as logged)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pmcam.errors import LogFileError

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


def _transform(translation: dict, rotation: dict) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    out = np.eye(4)
    out[:3, :3] = Rotation.from_quat([rotation[k] for k in "xyzw"]).as_matrix()
    out[:3, 3] = [translation[k] for k in "xyz"]
    return out


def pose_matrix(pose: dict) -> np.ndarray:
    """A foxglove.Pose as a (4, 4) transform."""
    return _transform(pose["position"], pose["orientation"])


@dataclass
class SceneState:
    """The scene as a viewer shows it at log time ``ns``: every entity last sent at or before
    then, by id, each with its frame's transform to ``base`` ((4, 4), metres) at that time."""
    ns: int
    entities: dict          # id -> entity message
    frames: dict            # frame id -> (4, 4) frame in base


def scene_at(path, ns: int | None = None) -> SceneState:
    """The scene of a log at log time ``ns`` (default: the log's last message)."""
    ns = read_log(path).end_ns if ns is None else ns
    entities = {}
    for t, update in iter_messages(path, "/scene"):
        if t > ns:
            break
        for gone in update["deletions"]:
            entities.pop(gone["id"], None)
        entities.update({e["id"]: e for e in update["entities"]})
    links = {}
    for t, tf in iter_messages(path, "/tf"):
        if t > ns:
            break
        links[tf["child_frame_id"]] = (tf["parent_frame_id"], _transform(tf["translation"], tf["rotation"]))

    def in_base(frame, depth=0):
        if frame == "base" or frame not in links or depth > 8:
            return np.eye(4)
        parent, transform = links[frame]
        return in_base(parent, depth + 1) @ transform
    return SceneState(ns, entities, {f: in_base(f) for f in {"base", *links}})
