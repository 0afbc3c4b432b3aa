"""What ``pmcam workspace`` writes besides its summary: the surveyed lattice (points CSV and
boundary meshes per kind and flag) and the dexterity maps at given heights. Lengths in the
machine unit; ``out`` a directory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pmcam.files.atomic import write_csv
from pmcam.machine.model import Machine
from pmcam.workspace import PoseGrid, axis_values, dexterity_map
from pmcam.workspace.kinds import FLAGS
from pmcam.workspace.mesh import boundary_mesh, write_ply


def write_lattice(out: Path, result, m: Machine) -> list[str]:
    """``workspace_points.csv`` (every lattice point in some region, each kind's flags) and
    ``mesh/KIND_FLAG.ply``; the meshes' file names."""
    lat = result.lattice
    # the sampled points: every lattice point in some region, with each kind's flags
    keep = lat.flags.reshape(-1, lat.flags.shape[-1]).any(axis=1)
    points = lat.points()[keep]
    columns = [f"{k.name}_{f}" for k in result.kinds for f in FLAGS]
    flags = lat.flags.reshape(-1, lat.flags.shape[-1])[keep].astype(int)
    write_csv(out / "workspace_points.csv", ["x", "y", "z", "evaluated", *columns],
              [points[:, 0], points[:, 1], points[:, 2], lat.evaluated.reshape(-1)[keep].astype(int),
               *flags.T], ["%.10g"] * 3 + ["%d"] * (1 + len(columns)))
    (out / "mesh").mkdir(exist_ok=True)
    meshes = []
    for i, kind in enumerate(result.kinds):
        for name in FLAGS:
            vertices, faces = boundary_mesh(lat, result.flag(i, name))
            if len(faces):
                target = out / "mesh" / f"{kind.name}_{name}.ply"
                write_ply(target, vertices, faces, f"pmcam workspace: {m.name}, {kind.label}, {name}\\n"
                                                   f"lattice {lat.h:g} {m.length_unit}")
                meshes.append(target.name)
    return meshes


def write_dexterity_maps(out: Path, m: Machine, heights, map_step, alpha_step: float) -> list:
    """Figure 3's maps at ``heights``, each as ``dexterity_zH.csv``; the maps."""
    size = m.geometry.R / 1.5
    grid = PoseGrid(*(axis_values(-0.4 * size, 0.4 * size, 0.1 * size),) * 2, axis_values(2.0, 2.0, 1.0),
                    axis_values(0.0, 300.0, 60.0), axis_values(0.0, np.degrees(m.tilt_max), 30.0),
                    axis_values(-np.degrees(m.torsion_max), np.degrees(m.torsion_max), 30.0), alpha_step_deg=alpha_step)
    square = axis_values(-0.4 * size, 0.4 * size, map_step or 0.02 * size)
    maps = [dexterity_map(m, grid, h, square, square) for h in heights]
    for dmap in maps:
        yy, xx = np.meshgrid(dmap.y, dmap.x, indexing="ij")
        write_csv(out / f"dexterity_z{dmap.z:g}.csv", ["x", "y", "z", "kappa_v_max", "kappa_w_max"],
                  [xx.ravel(), yy.ravel(), np.full(xx.size, dmap.z), dmap.kappa_v.ravel(), dmap.kappa_w.ravel()])
    return maps
