"""The log's ``/scene``: the mechanism as solid primitives (``foxglove.SceneUpdate``).

What a machinist sees replaying a plan: each PUS limb as its vertical rail, the carriage at
L1/L2/L4 and the link to the platform; each SPU limb as housing and rod; the centre limb's two
base slides (L6 along x, carrying the L7 slide along y), its universal joint and link; spheres
at the joints; base and platform as plates; the tool as a cylinder along the tool axis. Each
limb is coloured by how much of its stroke is used (red near a stroke end, :func:`stroke_colour`),
the platform by the dexterity against the machine's thresholds (:func:`dexterity_colour`). The
centre limb's circle of possible base points at the current pose is drawn (green where that
alpha is feasible in the plan's working mode, red where not), with the chosen point on it. The
programmed toolpath is drawn once; the part already cut grows as a trail, one piece per scene
frame (ids ``trail/N``), so that the scene's size grows with the cycle, not with its square.

Frames: entities are in frame ``base`` except the platform plate (frame-locked to
``platform``) and the tool (frame-locked to ``tool``, sent once). The tool axis (the tool
frame's +z) points from the tool tip to the holder, as in CAM. Lengths in metres (``scale``
from the machine unit); arrays over k scene frames.

Entity ids are stable: ``base``, ``rails``, ``toolpath``, ``tool`` once; ``limb1`` .. ``limb5``,
``centre``, ``platform`` and ``alpha_circle`` replaced at every frame.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from pmcam.machine.constraints import evaluate_constraints
from pmcam.machine.kinematics import PUS, SPU, platform_geometry
from pmcam.machine.model import Machine

#: Stroke left to the nearer end (share of the stroke) below which a limb is drawn red.
NEAR_END = 0.05
#: Points on the drawn alpha circle.
CIRCLE_POINTS = 36
_RED, _ORANGE, _GREEN, _BLUE = (0.9, 0.1, 0.1), (1.0, 0.6, 0.0), (0.2, 0.75, 0.3), (0.2, 0.5, 1.0)
_GREY, _DARK = (0.6, 0.6, 0.62), (0.35, 0.35, 0.38)
_PRECISION = 1e-6    # the scene's resolution, in machine units


def _lerp(a, b, f):
    return tuple(float(x + (y - x) * f) for x, y in zip(a, b))


def stroke_colour(use) -> tuple:
    """RGBA of a limb from the share of its stroke in use, ``(L - min) / (max - min)``:
    red within :data:`NEAR_END` of either end, else from orange (near an end) to green
    (mid-stroke) by the stroke left to the nearer end. A limb with two actuators (the centre
    limb) takes the nearer end of either."""
    left = float(np.min(np.minimum(use, 1.0 - np.asarray(use))))
    if left < NEAR_END:
        return (*_RED, 1.0)
    return (*_lerp(_ORANGE, _GREEN, min(1.0, (left - NEAR_END) / (0.5 - NEAR_END))), 1.0)


def dexterity_colour(ratio: float) -> tuple:
    """RGBA of the platform from ``ratio``, the smallest of kappa_v, kappa_w and
    sigma_min(J_a) each over its threshold: red below 1 (past a threshold), orange at 1 to
    green at 2, green to blue at 3 and beyond."""
    if not ratio >= 1.0:
        return (*_RED, 1.0)
    if ratio < 2.0:
        return (*_lerp(_ORANGE, _GREEN, ratio - 1.0), 1.0)
    return (*_lerp(_GREEN, _BLUE, min(1.0, ratio - 2.0)), 1.0)


@dataclass(frozen=True)
class Mechanism:
    """The mechanism at k samples, machine unit, base frame.

    lower (k, 6, 3): each limb's lower joint: PUS carriage (X_Ai, Y_Ai, L_i), SPU base joint
    A_i, centre U6 = (L6, L7, 0); upper (k, 6, 3): the platform joints N_1..N_6;
    stroke_use (k, 7): (L - stroke_min) / (stroke_max - stroke_min); circle_centre (k, 3):
    (X_N6, Y_N6, 0); rho (k,): the alpha circle's radius.
    """
    lower: np.ndarray
    upper: np.ndarray
    stroke_use: np.ndarray
    circle_centre: np.ndarray
    rho: np.ndarray


def mechanism(machine: Machine, poses, position) -> Mechanism:
    """Joint positions of the mechanism at platform poses (k, 6) and actuator values (k, 7)."""
    g = machine.geometry
    position = np.asarray(position, dtype=float)
    platform = platform_geometry(g, poses)
    k = position.shape[0]
    lower = np.empty((k, 6, 3))
    lower[:, :5] = g.base_points
    lower[:, PUS, 2] = position[:, PUS]
    lower[:, 5] = np.column_stack([position[:, 5], position[:, 6], np.zeros(k)])
    act = machine.actuators
    use = (position - act.stroke_min) / (act.stroke_max - act.stroke_min)
    centre = platform.joints[:, 5].copy()
    centre[:, 2] = 0.0
    return Mechanism(lower, platform.joints, use, centre, np.nan_to_num(platform.rho))


@functools.lru_cache(maxsize=None)
def _digits(scale: float) -> int:
    """Decimal digits of a length in metres to :data:`_PRECISION` (machine unit)."""
    return int(math.ceil(-math.log10(_PRECISION * scale)))


def _vs(points, scale) -> list[dict]:
    """Points (k, 3) in the machine unit as foxglove.Vector3 dicts in metres, to :data:`_PRECISION`."""
    d = _digits(scale)
    return [{"x": round(x, d), "y": round(y, d), "z": round(z, d)}
            for x, y, z in (np.asarray(points, dtype=float).reshape(-1, 3) * scale).tolist()]


def _v(p, scale) -> dict:
    """A point in the machine unit as a foxglove.Vector3 in metres, to :data:`_PRECISION`."""
    return _vs(p, scale)[0]


def _rgba(colour) -> dict:
    """An RGB or RGBA tuple as a foxglove.Color (opaque where no alpha is given)."""
    return dict(zip("rgba", (round(float(c), 4) for c in (*colour, 1.0)[:4])))


def _rgbas(colours) -> list[dict]:
    """:func:`_rgba` of each colour, each distinct colour converted once."""
    seen = {}
    out = []
    for c in colours:
        key = tuple(c)
        if key not in seen:
            seen[key] = _rgba(c)
        out.append(seen[key])
    return out


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _towards(direction) -> dict:
    """The quaternion that turns +z onto ``direction``."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    if d[2] < -1.0 + 1e-12:
        return {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0}
    q = np.array([-d[1], d[0], 0.0, 1.0 + d[2]])         # axis z x d, half angle
    q /= np.linalg.norm(q)
    return {"x": round(float(q[0]), 9), "y": round(float(q[1]), 9), "z": round(float(q[2]), 9),
            "w": round(float(q[3]), 9)}


def rod(a, b, diameter, colour, scale) -> dict:
    """A cylinder from point a to point b (machine unit) of the given diameter."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    length = float(np.linalg.norm(b - a))
    return {"pose": {"position": _v((a + b) / 2, scale), "orientation": _towards(b - a if length > 0 else (0, 0, 1))},
            "size": _v((diameter, diameter, length), scale), "bottom_scale": 1.0, "top_scale": 1.0,
            "color": _rgba(colour)}


def box(centre, size, colour, scale) -> dict:
    return {"pose": {"position": _v(centre, scale), "orientation": _IDENTITY}, "size": _v(size, scale),
            "color": _rgba(colour)}


def ball(centre, diameter, colour, scale) -> dict:
    return {"pose": {"position": _v(centre, scale), "orientation": _IDENTITY},
            "size": _v((diameter,) * 3, scale), "color": _rgba(colour)}


#: The most triangles of a part or fixture the scene draws (every n-th beyond).
MESH_TRIANGLES = 200_000


def mesh(obstacle, workpiece_in_base, scale) -> dict:
    """A part's or fixture's triangles where they sit (base frame), an indexed list."""
    faces = obstacle.faces[::max(1, -(-len(obstacle.faces) // MESH_TRIANGLES))]
    vertices = obstacle.vertices @ workpiece_in_base[:3, :3].T + workpiece_in_base[:3, 3]
    return {"pose": {"position": _v((0, 0, 0), scale), "orientation": _IDENTITY}, "points": _vs(vertices, scale),
            "color": _rgba((0.75, 0.55, 0.3, 0.6)), "colors": [], "indices": faces.ravel().tolist()}


def entity(stamp: dict, ident: str, frame: str = "base", locked: bool = False, **primitives) -> dict:
    out = {"timestamp": stamp, "frame_id": frame, "id": ident, "lifetime": {"sec": 0, "nsec": 0},
           "frame_locked": locked, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[kind] = primitives.get(kind, [])
    return out


def line(points, colour, thickness, scale, loop=False, colours=None) -> dict:
    return {"type": 1 if loop else 0, "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": _IDENTITY},
            "thickness": thickness, "scale_invariant": True, "points": _vs(points, scale),
            "color": _rgba(colour), "colors": _rgbas(colours) if colours is not None else [],
            "indices": []}


@dataclass(frozen=True)
class Sizes:
    """Drawing sizes, machine unit, from the machine's platform radius r."""
    joint: float
    link: float
    rod: float
    housing: float
    carriage: float
    rail: float
    plate: float
    centre: float
    spindle: tuple = ()          # (from, to, diameter) along the tool axis, where the machine has bodies

    @classmethod
    def of(cls, machine: Machine) -> "Sizes":
        """The bodies at their true size where the machine file gives them (diameters twice
        its radii; a strut's housing and rod both its capsule), else sizes from r."""
        r, b = machine.geometry.r, machine.bodies
        if b is not None and min(b.link, b.strut, b.centre, b.rail) > 0:
            return cls(joint=max(0.12 * r, 2.2 * max(b.link, b.strut)), link=2 * b.link, rod=2 * b.strut,
                       housing=2 * b.strut, carriage=max(0.2 * r, 2.4 * b.rail), rail=2 * b.rail, plate=0.06 * r,
                       centre=2 * b.centre, spindle=(b.spindle_from, b.spindle_to, 2 * b.spindle))
        return cls(joint=0.12 * r, link=0.06 * r, rod=0.07 * r, housing=0.14 * r, carriage=0.2 * r,
                   rail=0.08 * r, plate=0.06 * r, centre=0.06 * r)


def static_entities(machine: Machine, stamp: dict, scale: float, path_in_base) -> list[dict]:
    """What does not move: the base plate with the SPU base joints, the PUS rails and the
    centre limb's x slide; the toolpath; the tool, frame-locked to ``tool``."""
    g, act, s = machine.geometry, machine.actuators, Sizes.of(machine)
    base = g.base_points
    rails = [box((base[i, 0], base[i, 1], (act.stroke_min[i] + act.stroke_max[i]) / 2),
                 (s.rail, s.rail, act.stroke_max[i] - act.stroke_min[i] + s.carriage), _DARK, scale) for i in PUS]
    rails.append(box(((act.stroke_min[5] + act.stroke_max[5]) / 2, 0.0, -s.rail),
                     (act.stroke_max[5] - act.stroke_min[5] + s.carriage, s.rail, s.rail), _DARK, scale))
    plate = rod((0, 0, -s.plate - s.rail * 1.5), (0, 0, -s.rail * 1.5), 2.2 * g.R, _GREY, scale)
    plate["color"] = _rgba((*_GREY, 0.35))
    tool_length = max(0.5 * g.r, float(np.linalg.norm(machine.tool_in_platform[:3, 3])))
    tool = [rod((0, 0, 0), (0, 0, tool_length), 0.1 * g.r, (0.85, 0.85, 0.9), scale)]
    if s.spindle:
        tool.append(rod((0, 0, s.spindle[0]), (0, 0, s.spindle[1]), s.spindle[2], (0.6, 0.6, 0.65, 0.9), scale))
    meshes = [entity(stamp, o.name, triangles=[mesh(o, machine.workpiece_in_base, scale)]) for o in machine.obstacles]
    return meshes + [entity(stamp, "base", cylinders=[plate], spheres=[ball(base[i], s.joint, _GREY, scale) for i in SPU]),
            entity(stamp, "rails", cubes=rails),
            entity(stamp, "toolpath", lines=[line(path_in_base, (0.1, 0.8, 0.3, 0.6), 1.5, scale)]),
            entity(stamp, "tool", frame="tool", locked=True, cylinders=tool,
                   spheres=[ball((0, 0, 0), 0.12 * g.r, _RED, scale)])]


def frame_entities(machine: Machine, stamp: dict, scale: float, mech: Mechanism, j: int,
                   ratio: float, circle_feasible) -> list[dict]:
    """The moving mechanism at scene frame j: the limbs, the platform plate (coloured by the
    dexterity ``ratio``) and the alpha circle (``circle_feasible`` (CIRCLE_POINTS,) bool)."""
    g, act, s = machine.geometry, machine.actuators, Sizes.of(machine)
    lo, up, use = mech.lower[j], mech.upper[j], mech.stroke_use[j]
    out = []
    for i in range(5):
        colour = stroke_colour(use[i])
        joints = [ball(lo[i], s.joint, _GREY, scale), ball(up[i], s.joint, _GREY, scale)]
        if i in PUS:
            out.append(entity(stamp, f"limb{i + 1}", cubes=[box(lo[i], (s.carriage, s.carriage, s.carriage), colour, scale)],
                              cylinders=[rod(lo[i], up[i], s.link, colour, scale)], spheres=joints))
        else:
            length = float(np.linalg.norm(up[i] - lo[i]))
            end = lo[i] + (up[i] - lo[i]) * min(1.0, act.stroke_min[i] / length) if length > 0 else lo[i]
            out.append(entity(stamp, f"limb{i + 1}", cylinders=[rod(lo[i], end, s.housing, colour, scale),
                                                                  rod(end, up[i], s.rod, colour, scale)], spheres=joints))
    colour = stroke_colour(use[5:7])
    u6 = lo[5]
    out.append(entity(stamp, "centre", cubes=[
        box((u6[0], 0.0, -s.rail), (s.carriage, s.carriage, s.rail), colour, scale),
        box((u6[0], (act.stroke_min[6] + act.stroke_max[6]) / 2, -s.rail / 2),
            (s.rail, act.stroke_max[6] - act.stroke_min[6] + s.carriage, s.rail / 2), _DARK, scale),
        box((u6[0], u6[1], -s.rail / 4), (s.carriage, s.carriage, s.rail / 2), colour, scale)],
        cylinders=[rod(u6, up[5], s.centre, colour, scale)],
        spheres=[ball(u6, s.joint, _GREY, scale), ball(up[5], s.joint, _GREY, scale)]))
    out.append(entity(stamp, "platform", frame="platform", locked=True, cylinders=[
        rod((0, 0, -s.plate / 2), (0, 0, s.plate / 2), 2.1 * g.r, (*dexterity_colour(ratio)[:3], 0.8), scale)]))
    angles = 2 * np.pi * np.arange(CIRCLE_POINTS) / CIRCLE_POINTS
    c, rho = mech.circle_centre[j], mech.rho[j]
    points = c + rho * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(CIRCLE_POINTS)])
    colours = [(*(_GREEN if f else _RED), 1.0) for f in circle_feasible]
    out.append(entity(stamp, "alpha_circle", lines=[line(points, _GREEN, 3.0, scale, loop=True, colours=colours)],
                      spheres=[ball(u6, 1.6 * s.joint, (1.0, 1.0, 1.0, 1.0), scale)]))
    return out


def circle_feasibility(machine: Machine, poses) -> np.ndarray:
    """(k, CIRCLE_POINTS) whether each alpha of the drawn circle is feasible at each pose,
    in the plan's working mode."""
    alphas = 2 * np.pi * np.arange(CIRCLE_POINTS) / CIRCLE_POINTS
    out = np.zeros((len(poses), CIRCLE_POINTS), dtype=bool)
    for a in range(0, len(poses), 256):
        out[a:a + 256] = evaluate_constraints(machine, poses[a:a + 256], alphas).worst >= 0
    return out


def dexterity_ratio(machine: Machine, kappa_v, kappa_w, sigma_min_ja) -> np.ndarray:
    """(k,) the smallest of kappa_v, kappa_w, sigma_min(J_a), each over its threshold."""
    t = machine.singularity
    return np.minimum.reduce([np.asarray(kappa_v) / t.kappa_v_min, np.asarray(kappa_w) / t.kappa_w_min,
                              np.asarray(sigma_min_ja) / t.sigma_min_ja_min])
