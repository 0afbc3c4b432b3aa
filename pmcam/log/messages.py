"""The log's messages, built from arrays at the logged samples; nothing is written here.

Each builder yields ``(log time ns, topic, message)`` in time order. Lengths in messages
are metres (Foxglove's unit), converted from the machine unit by ``scale``; angles are
radians except where a field name ends in ``_deg``. No message holds NaN or infinity.
k logged samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmcam.machine.frames import torsion, wrap_angle
from pmcam.machine.model import ACTUATOR_NAMES, Machine
from pmcam.log.schemas import LOG_INFO, LOG_WARNING


@dataclass
class LoggedPlan:
    """A plan at its logged samples (k of them), in the machine's unit.

    stamps (k,) int log times ns; position, velocity, acceleration (k, 7) actuators;
    poses (k, 6) platform poses and alphas (k,) by forward kinematics; platform_in_base,
    tool_in_base (k, 4, 4); kappa_v, kappa_w, sigma_min_ja (k,); cutting (k,) bool;
    row (k,) 0-based row being cut (-1 where positioning), s (k,) its path parameter and
    feed (k,) its commanded feed (length units per minute); tcp_speed (k,) per minute.
    ``path_in_base`` (p, 3): the toolpath points the scene shows; ``clearance`` and
    ``clearance_pair`` (k,) the least clearance between the limbs' bodies and its pair
    (None for a machine without bodies).
    """
    stamps: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    poses: np.ndarray
    alphas: np.ndarray
    platform_in_base: np.ndarray
    tool_in_base: np.ndarray
    kappa_v: np.ndarray
    kappa_w: np.ndarray
    sigma_min_ja: np.ndarray
    cutting: np.ndarray
    row: np.ndarray
    s: np.ndarray
    feed: np.ndarray
    tcp_speed: np.ndarray
    path_in_base: np.ndarray
    clearance: np.ndarray | None = None       # (k,) least clearance between the bodies, length unit
    clearance_pair: np.ndarray | None = None  # (k,) its pair (pmcam.machine.bodies.PAIR_NAMES)


def stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


def finite(x: float) -> float:
    x = float(x)
    return x if math.isfinite(x) else 0.0


def quaternions(rotations: np.ndarray) -> list[dict]:
    """Rotation matrices (k, 3, 3) as k foxglove.Quaternion dicts (one conversion for all)."""
    from scipy.spatial.transform import Rotation
    if len(rotations) == 0:
        return []
    return [{"x": x, "y": y, "z": z, "w": w} for x, y, z, w in Rotation.from_matrix(rotations).as_quat().tolist()]


def quaternion(rotation: np.ndarray) -> dict:
    return quaternions(np.asarray(rotation)[None])[0]


def vector(p, scale) -> dict:
    return {"x": finite(p[0] * scale), "y": finite(p[1] * scale), "z": finite(p[2] * scale)}


def joints(plan: LoggedPlan, scale: float):
    for j, ns in enumerate(plan.stamps):
        yield ns, "/joints", {"timestamp": stamp(ns), "joints": [
            {"name": name, "position": finite(plan.position[j, k] * scale),
             "velocity": finite(plan.velocity[j, k] * scale),
             "acceleration": finite(plan.acceleration[j, k] * scale)}
            for k, name in enumerate(ACTUATOR_NAMES)]}


def frames(plan: LoggedPlan, machine: Machine, scale: float):
    tool_rot = quaternion(machine.tool_in_platform[:3, :3])
    tool_pos = vector(machine.tool_in_platform[:3, 3], scale)
    rotations = quaternions(plan.platform_in_base[:, :3, :3])
    for j, ns in enumerate(plan.stamps):
        yield ns, "/tf", {"timestamp": stamp(ns), "parent_frame_id": "base", "child_frame_id": "platform",
                          "translation": vector(plan.platform_in_base[j, :3, 3], scale),
                          "rotation": rotations[j]}
        yield ns, "/tf", {"timestamp": stamp(ns), "parent_frame_id": "platform", "child_frame_id": "tool",
                          "translation": tool_pos, "rotation": tool_rot}


def tcp(plan: LoggedPlan, scale: float):
    rotations = quaternions(plan.tool_in_base[:, :3, :3])
    for j, ns in enumerate(plan.stamps):
        yield ns, "/tcp", {"timestamp": stamp(ns), "frame_id": "base", "pose": {
            "position": vector(plan.tool_in_base[j, :3, 3], scale),
            "orientation": rotations[j]}}


def _shares(values: np.ndarray) -> list:
    return [round(finite(v), 6) for v in values]


def metrics(plan: LoggedPlan, machine: Machine):
    act, limits = machine.actuators, machine.singularity
    stroke = (plan.position - act.stroke_min) / (act.stroke_max - act.stroke_min)
    speed = np.abs(plan.velocity) / act.velocity_max
    accel = np.abs(plan.acceleration) / act.acceleration_max
    for j, ns in enumerate(plan.stamps):
        cutting = bool(plan.cutting[j])
        yield ns, "/metrics", {
            "timestamp": stamp(ns), "s": finite(plan.s[j]) if cutting else 0.0,
            "row": int(plan.row[j]) + 1 if cutting else 0,
            "kappa_v": finite(plan.kappa_v[j]), "kappa_w": finite(plan.kappa_w[j]),
            "sigma_min_ja": finite(plan.sigma_min_ja[j]),
            "kappa_v_min": limits.kappa_v_min, "kappa_w_min": limits.kappa_w_min,
            "sigma_min_ja_min": limits.sigma_min_ja_min,
            "alpha_deg": finite(math.degrees(wrap_angle(plan.alphas[j]))),
            "torsion_deg": finite(math.degrees(torsion(plan.poses[j, 3], plan.poses[j, 5]))),
            "feed": finite(plan.feed[j]) if cutting else 0.0, "tcp_speed": finite(plan.tcp_speed[j]),
            "cutting": cutting, "stroke_use": _shares(stroke[j]), "velocity_use": _shares(speed[j]),
            "acceleration_use": _shares(accel[j]),
            **({"clearance": finite(plan.clearance[j])} if plan.clearance is not None else {})}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[a, b) runs of True in a (n,) bool array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def scene(plan: LoggedPlan, machine: Machine, scale: float, step: int):
    """The mechanism every ``step``-th logged sample (:mod:`.scene`); the base, rails,
    toolpath and tool once; a piece of trail for what was cut since the previous frame."""
    from pmcam.log import scene as drawing

    frames = np.unique(np.append(np.arange(0, len(plan.stamps), step), len(plan.stamps) - 1))
    mech = drawing.mechanism(machine, plan.poses[frames], plan.position[frames])
    feasible = drawing.circle_feasibility(machine, plan.poses[frames])
    ratio = drawing.dexterity_ratio(machine, plan.kappa_v[frames], plan.kappa_w[frames], plan.sigma_min_ja[frames])
    tcp = plan.tool_in_base[:, :3, 3]
    previous = 0
    for f, j in enumerate(frames):
        ns = plan.stamps[j]
        when = stamp(ns)
        entities = drawing.static_entities(machine, when, scale, plan.path_in_base) if f == 0 else []
        entities += drawing.frame_entities(machine, when, scale, mech, f, float(ratio[f]), feasible[f])
        lines = [drawing.line(tcp[previous + a:previous + b], (1.0, 0.35, 0.1, 1.0), 3.0, scale)
                 for a, b in _runs(plan.cutting[previous:j + 1]) if b - a >= 2]
        if lines:
            entities.append(drawing.entity(when, f"trail/{f}", lines=lines))
        previous = j
        yield ns, "/scene", {"deletions": [], "entities": entities}


def notices(first_ns: int, warnings: list[str], timed: list[tuple[float, str]] = ()):
    """The warnings at the start, then each timed notice ((seconds from the start, text),
    in time order) at its time."""
    entries = [(first_ns, LOG_WARNING, text) for text in warnings]
    entries += [(first_ns + int(round(t * 1e9)), LOG_INFO, text) for t, text in timed]
    for ns, level, text in entries:
        yield ns, "/log", {"timestamp": stamp(ns), "level": level, "message": text,
                           "name": "pmcam", "file": "", "line": 0}
