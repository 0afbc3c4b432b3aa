"""The boundary of a lattice region as a closed triangle mesh, and the files a viewer opens.

Marching cubes (scikit-image) at the level 0.5 between the region's points (1) and the rest
(0), on the lattice padded by one empty layer, so that the surface always closes. Vertices
(v, 3) in the machine unit, base frame; faces (f, 3) vertex indices, outward by the right-hand
rule.
"""

from __future__ import annotations

import numpy as np

from pmcam.files.atomic import atomic_output
from pmcam.workspace.boundary import Lattice


def boundary_mesh(lattice: Lattice, flag: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (v, 3), faces (f, 3)) of the region of ``flag``; empty arrays for an empty
    region."""
    region = lattice.flags[..., flag]
    if not region.any():
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    from skimage.measure import marching_cubes
    volume = np.pad(region.astype(np.float32), 1)
    vertices, faces, _, _ = marching_cubes(volume, level=0.5, spacing=(lattice.h,) * 3,
                                           gradient_direction="ascent", allow_degenerate=False)
    vertices = vertices.astype(float) + lattice.origin - lattice.h
    return vertices, faces.astype(np.int64)


def is_closed(faces: np.ndarray) -> bool:
    """Whether every edge of the mesh is shared by exactly two faces, once each way (a closed,
    consistently oriented surface)."""
    if len(faces) == 0:
        return True
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    unique, counts = np.unique(directed, axis=0, return_counts=True)
    if np.any(counts != 1):
        return False
    forward = {tuple(e) for e in unique.tolist()}
    return all((b, a) in forward for a, b in forward)


def enclosed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """The volume a closed, outward mesh encloses (divergence theorem)."""
    if len(faces) == 0:
        return 0.0
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def write_ply(path, vertices: np.ndarray, faces: np.ndarray, comment: str = "") -> None:
    """An ASCII PLY file (vertices and triangles), written atomically."""
    with atomic_output(path) as handle:
        handle.write("ply\nformat ascii 1.0\n")
        for line in comment.splitlines():
            handle.write(f"comment {line}\n")
        handle.write(f"element vertex {len(vertices)}\nproperty double x\nproperty double y\nproperty double z\n")
        handle.write(f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
        np.savetxt(handle, vertices, fmt="%.9g")
        np.savetxt(handle, np.column_stack([np.full(len(faces), 3), faces]), fmt="%d")
