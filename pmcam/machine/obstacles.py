"""The part and its fixture as obstacles: triangle meshes in the workpiece frame that no
body but the cutting tool may come within the machine's clearance of.

Meshes are read from STL (binary or ASCII), in the toolpath's unit, and held in the
workpiece frame (so that a placement moves them with the part); distances are FCL's
(python-fcl; a body is an FCL capsule, the mesh an FCL bounding-volume hierarchy placed
by the workpiece frame). A vectorised bound decides first: the distance from each body's
segment to the mesh's axis-aligned box in the base frame (a convex function along the
segment, minimised by golden-section steps), less its radius; FCL is asked only where
that bound is below the clearance, so a body far from the part costs a few array
operations. Where the bound decides, the value is the bound (at or above the clearance).

Shapes: n poses, m centre-limb angles; segments (n, B, 3) as :mod:`pmcam.machine.bodies`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pmcam.errors import InputError

#: Golden-section steps of the segment-to-box distance (the bracket shrinks 0.618 a step).
BOX_STEPS = 40


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A mesh: ``name`` ("part", "fixture"), vertices (v, 3) in the workpiece frame
    (machine unit) and faces (f, 3) vertex indices."""
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    _fcl: list = field(default_factory=list, repr=False)

    def model(self):
        """FCL's bounding-volume hierarchy of the mesh (built once)."""
        if not self._fcl:
            import fcl
            bvh = fcl.BVHModel()
            bvh.beginModel(len(self.vertices), len(self.faces))
            bvh.addSubModel(self.vertices, self.faces)
            bvh.endModel()
            self._fcl.append(bvh)
        return self._fcl[0]


def read_stl(path, name: str, scale: float = 1.0) -> Obstacle:
    """An STL file (binary or ASCII) as an obstacle, its lengths times ``scale``."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    if data[:5].lower() == b"solid" and b"facet" in data[:4096] or (len(data) < 84):
        triangles = _ascii_triangles(path, data)
    else:
        count = struct.unpack("<I", data[80:84])[0]
        if len(data) != 84 + 50 * count:
            raise InputError(f"{path}: a binary STL of {count} triangles is {84 + 50 * count} bytes, this one {len(data)}")
        records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=count, offset=84)
        triangles = records["v"].astype(float)
    if not len(triangles):
        raise InputError(f"{path}: no triangles")
    if not np.isfinite(triangles).all():
        raise InputError(f"{path}: a vertex that is not a finite number")
    vertices, faces = np.unique(triangles.reshape(-1, 3), axis=0, return_inverse=True)
    return Obstacle(name, vertices * scale, faces.reshape(-1, 3).astype(np.int64))


def _ascii_triangles(path: Path, data: bytes) -> np.ndarray:
    out = []
    for number, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
        words = line.split()
        if words[:1] == ["vertex"]:
            try:
                if len(words) != 4:
                    raise ValueError
                out.append([float(w) for w in words[1:]])
            except ValueError:
                column = line.index("vertex") + 1
                raise InputError(f"{path}:{number}:{column}: a vertex needs three numbers, got {line.strip()!r}") from None
    if len(out) % 3:
        raise InputError(f"{path}: {len(out)} vertices, not three to every facet")
    return np.array(out, dtype=float).reshape(-1, 3, 3)


def placed_box(obstacle: Obstacle, workpiece_in_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's axis-aligned box in the base frame: lowest and highest corners (3,)."""
    v = obstacle.vertices @ workpiece_in_base[:3, :3].T + workpiece_in_base[:3, 3]
    return v.min(axis=0), v.max(axis=0)


def segment_box_distance(starts, ends, lo, hi) -> np.ndarray:
    """Least distance (...,) from segments (..., 3) to the box [lo, hi] (golden section:
    the distance from a point moving along a segment to a convex set is convex)."""
    def at(t):
        p = starts + t[..., None] * (ends - starts)
        return np.linalg.norm(p - np.clip(p, lo, hi), axis=-1)
    a, b = np.zeros(starts.shape[:-1]), np.ones(starts.shape[:-1])
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = at(c), at(d)
    for _ in range(BOX_STEPS):
        left = fc < fd                      # the least lies in [a, d]; else in [c, b]
        a, b = np.where(left, a, c), np.where(left, d, b)
        c_new = np.where(left, b - g * (b - a), d)
        d_new = np.where(left, c, a + g * (b - a))
        fc, fd = np.where(left, at(c_new), fd), np.where(left, fc, at(d_new))
        c, d = c_new, d_new
    # (a bound: the bracket's value can stand above the least by its width's worth)
    slack = 1e-9 * np.linalg.norm(ends - starts, axis=-1)
    return np.maximum(np.minimum.reduce([fc, fd, at(np.zeros_like(a)), at(np.ones_like(a))]) - slack, 0.0)


def _fcl_distances(obstacle: Obstacle, workpiece_in_base, starts, ends, radii) -> np.ndarray:
    """FCL's distance (k,) from capsules (segments (k, 3) and radii (k,)) to the mesh."""
    import fcl
    mesh = fcl.CollisionObject(obstacle.model(), fcl.Transform(workpiece_in_base[:3, :3], workpiece_in_base[:3, 3]))
    out = np.empty(len(starts))
    request = fcl.DistanceRequest()
    for k in range(len(starts)):
        axis = ends[k] - starts[k]
        length = float(np.linalg.norm(axis))
        rotation = _z_to(axis / length if length > 0 else np.array([0.0, 0.0, 1.0]))
        capsule = fcl.CollisionObject(fcl.Capsule(float(radii[k]), length),
                                      fcl.Transform(rotation, (starts[k] + ends[k]) / 2))
        out[k] = fcl.distance(capsule, mesh, request, fcl.DistanceResult())   # (negative: they meet)
    return out


def _z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation taking +z to ``direction`` (unit)."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, direction), float(direction @ z)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


def obstacle_clearances(obstacles, workpiece_in_base, starts, ends, radii, clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Least clearance (...,) of capsules (segments (..., B, 3), radii (B,)) from every
    obstacle, and the body and obstacle that give it ((...,) as ``body * len(obstacles) + k``)."""
    shape = starts.shape[:-2]
    best = np.full(shape, np.inf)
    which = np.full(shape, -1, dtype=np.int64)
    for k, obstacle in enumerate(obstacles):
        lo, hi = placed_box(obstacle, workpiece_in_base)
        bound = segment_box_distance(starts, ends, lo, hi) - radii
        values = bound.copy()
        near = np.argwhere(np.isfinite(bound) & (bound < clearance))
        if len(near):
            index = tuple(near.T)
            values[index] = _fcl_distances(obstacle, workpiece_in_base, starts[index], ends[index],
                                           radii[near[:, -1]])
        body = np.argmin(np.where(np.isnan(values), np.inf, values), axis=-1)
        least = np.take_along_axis(values, body[..., None], axis=-1)[..., 0]
        better = least < best
        best = np.where(better, least, best)
        which = np.where(better, body * len(obstacles) + k, which)
    return best, which
