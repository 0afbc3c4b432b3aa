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

from ..frames import torsion, wrap_angle
from ..kinematics import platform_geometry
from ..machine import ACTUATOR_NAMES, Machine
from .schemas import LOG_INFO, LOG_WARNING


@dataclass
class LoggedPlan:
    """A plan at its logged samples (k of them), in the machine's unit.

    stamps (k,) int log times ns; position, velocity, acceleration (k, 7) actuators;
    poses (k, 6) platform poses and alphas (k,) by forward kinematics; platform_in_base,
    tool_in_base (k, 4, 4); kappa_v, kappa_w, sigma_min_ja (k,); cutting (k,) bool;
    row (k,) 0-based row being cut (-1 where positioning), s (k,) its path parameter and
    feed (k,) its commanded feed (length units per minute); tcp_speed (k,) per minute.
    ``path_in_base`` (p, 3): the toolpath points the scene shows.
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


def stamp(ns: int) -> dict:
    return {"sec": int(ns // 1_000_000_000), "nsec": int(ns % 1_000_000_000)}


def finite(x: float) -> float:
    x = float(x)
    return x if math.isfinite(x) else 0.0


def quaternion(rotation: np.ndarray) -> dict:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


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
    for j, ns in enumerate(plan.stamps):
        yield ns, "/tf", {"timestamp": stamp(ns), "parent_frame_id": "base", "child_frame_id": "platform",
                          "translation": vector(plan.platform_in_base[j, :3, 3], scale),
                          "rotation": quaternion(plan.platform_in_base[j, :3, :3])}
        yield ns, "/tf", {"timestamp": stamp(ns), "parent_frame_id": "platform", "child_frame_id": "tool",
                          "translation": tool_pos, "rotation": tool_rot}


def tcp(plan: LoggedPlan, scale: float):
    for j, ns in enumerate(plan.stamps):
        yield ns, "/tcp", {"timestamp": stamp(ns), "frame_id": "base", "pose": {
            "position": vector(plan.tool_in_base[j, :3, 3], scale),
            "orientation": quaternion(plan.tool_in_base[j, :3, :3])}}


def metrics(plan: LoggedPlan):
    for j, ns in enumerate(plan.stamps):
        cutting = bool(plan.cutting[j])
        yield ns, "/metrics", {
            "timestamp": stamp(ns), "s": finite(plan.s[j]) if cutting else 0.0,
            "row": int(plan.row[j]) + 1 if cutting else 0,
            "kappa_v": finite(plan.kappa_v[j]), "kappa_w": finite(plan.kappa_w[j]),
            "sigma_min_ja": finite(plan.sigma_min_ja[j]),
            "alpha_deg": finite(math.degrees(wrap_angle(plan.alphas[j]))),
            "torsion_deg": finite(math.degrees(torsion(plan.poses[j, 3], plan.poses[j, 5]))),
            "feed": finite(plan.feed[j]) if cutting else 0.0, "tcp_speed": finite(plan.tcp_speed[j]),
            "cutting": cutting}


def _entity(ns, ident, line_type, points, color, thickness):
    return {"timestamp": stamp(ns), "frame_id": "base", "id": ident, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [], "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
            "triangles": [], "texts": [], "models": [],
            "lines": [{"type": line_type, "pose": {"position": {"x": 0, "y": 0, "z": 0},
                                                   "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                       "thickness": thickness, "scale_invariant": False, "points": points,
                       "color": dict(zip("rgba", color)), "colors": [], "indices": []}]}


def scene(plan: LoggedPlan, machine: Machine, scale: float, step: int):
    """The mechanism every ``step``-th logged sample; the base and toolpath once."""
    g = machine.geometry
    base_pts = g.base_points
    for j in range(0, len(plan.stamps), step):
        ns = plan.stamps[j]
        n_pts = platform_geometry(g, plan.poses[j:j + 1]).joints[0]
        lower = np.array(base_pts)
        lower[[0, 1, 3], 2] = plan.position[j, [0, 1, 3]]           # PUS sliders
        u6 = np.array([plan.position[j, 5], plan.position[j, 6], 0.0])
        limb_points = []
        for k in range(5):
            limb_points += [vector(lower[k], scale), vector(n_pts[k], scale)]
        limb_points += [vector(u6, scale), vector(n_pts[5], scale), vector(n_pts[5], scale),
                        vector(plan.poses[j, :3], scale)]
        entities = [
            _entity(ns, "limbs", 2, limb_points, (0.9, 0.6, 0.1, 1.0), 0.003),
            _entity(ns, "platform", 1, [vector(p, scale) for p in n_pts[:5]], (0.2, 0.6, 1.0, 1.0), 0.003),
        ]
        if j == 0:
            entities.append(_entity(ns, "base", 1, [vector(p, scale) for p in base_pts], (0.6, 0.6, 0.6, 1.0), 0.004))
            entities.append(_entity(ns, "toolpath", 0, [vector(p, scale) for p in plan.path_in_base],
                                    (0.1, 0.8, 0.3, 1.0), 0.001))
        yield ns, "/scene", {"deletions": [], "entities": entities}


def notices(first_ns: int, warnings: list[str], timed: list[tuple[float, str]] = ()):
    """The warnings at the start, then each timed notice ((seconds from the start, text),
    in time order) at its time."""
    entries = [(first_ns, LOG_WARNING, text) for text in warnings]
    entries += [(first_ns + int(round(t * 1e9)), LOG_INFO, text) for t, text in timed]
    for ns, level, text in entries:
        yield ns, "/log", {"timestamp": stamp(ns), "level": level, "message": text,
                           "name": "pmcam", "file": "", "line": 0}
