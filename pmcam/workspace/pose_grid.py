"""Workspace and dexterity analysis of a machine (the paper's section 3, measured).

The pose space is sampled on a grid: positions x, y, z (machine length unit) and
orientations given by tilt azimuth phi, tilt theta and torsion tau (degrees), with
``R = Rz(phi) Ry(theta) Rz(tau - phi)``; a level orientation (tilt 0) is sampled once,
not once per azimuth. Each pose is checked against every constraint of
:mod:`pmcam.machine.constraints` at every centre-limb angle of a grid of ``alpha_step_deg``.

Three workspaces are compared (the paper's headline claim):

- adaptive: some alpha satisfies every constraint (the adaptive centre limb);
- fixed alpha: the best single alpha for the whole sampled set satisfies them all;
- peripheral: only the five peripheral limbs are considered (real solution, strokes
  and passive joints of limbs 1-5, |det J_theta'|, tilt and torsion), alpha ignored.

Volumes: the fraction of sampled 6-D poses; the feasible volume, that fraction of the
sampled box's volume (each position cell weighted by the share of its sampled
orientations that are feasible); and the position cells with at least one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmcam.machine.constraints import (ALPHA_FREE, CONSTRAINTS, alpha_free_values, evaluate_constraints,
                          normalised_free, worst_free_margin)
from pmcam.machine.dexterity import dexterity_indices
from pmcam.machine.model import Machine

#: The alpha-free constraints that involve only the five peripheral limbs.
PERIPHERAL = tuple(j for j, k in enumerate(ALPHA_FREE) if CONSTRAINTS[k].name in {
    "real_L1", "real_L2", "real_L4", "det_jtheta5", "tilt", "torsion",
    *(f"stroke_{s}_L{i}" for s in ("min", "max") for i in range(1, 6)),
    *(f"passive_{side}_limb{i}" for side in ("base", "platform") for i in range(1, 6))})


def axis_values(low: float, high: float, step: float) -> np.ndarray:
    """low, low + step, ... up to high (inclusive within rounding)."""
    if step <= 0 or high < low:
        raise ValueError(f"a range needs low <= high and step > 0, got {low}, {high}, {step}")
    count = int(math.floor((high - low) / step + 1e-9)) + 1
    return low + step * np.arange(count)


@dataclass(frozen=True)
class PoseGrid:
    """Sampled pose space: positions (length unit) and orientations (deg)."""
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    azimuth: np.ndarray
    tilt: np.ndarray
    torsion: np.ndarray
    alpha_step_deg: float = 5.0

    @classmethod
    def default(cls, machine: Machine) -> "PoseGrid":
        """Around the seed machine's working region, scaled by the machine's size."""
        size = machine.geometry.R / 1.5
        height = machine.geometry.c / 2.0
        return cls(axis_values(-0.4 * size, 0.4 * size, 0.1 * size),
                   axis_values(-0.4 * size, 0.4 * size, 0.1 * size),
                   axis_values(1.9 * height, 2.3 * height, 0.1 * height),
                   axis_values(0.0, 330.0, 30.0),
                   axis_values(0.0, math.degrees(machine.tilt_max), 10.0),
                   axis_values(-math.degrees(machine.torsion_max), math.degrees(machine.torsion_max), 10.0))

    def orientations(self) -> np.ndarray:
        """(o, 3) rotation angles (phi, theta, psi) in rad, level ones once."""
        out = []
        for theta in self.tilt:
            for phi in (self.azimuth if theta > 1e-12 else self.azimuth[:1]):
                for tau in self.torsion:
                    out.append((phi, theta, tau - phi))
        return np.radians(np.array(out, dtype=float).reshape(-1, 3))

    def positions(self) -> np.ndarray:
        """(c, 3) position cells, x fastest."""
        zz, yy, xx = np.meshgrid(self.z, self.y, self.x, indexing="ij")
        return np.column_stack([xx.ravel(), yy.ravel(), zz.ravel()])

    @property
    def cell_volume(self) -> float:
        step = [np.diff(a).min() if len(a) > 1 else 1.0 for a in (self.x, self.y, self.z)]
        return float(np.prod(step))

    @property
    def alphas(self) -> np.ndarray:
        return np.radians(np.arange(-180.0, 180.0, self.alpha_step_deg))


@dataclass
class WorkspaceResult:
    grid: PoseGrid
    positions: np.ndarray          # (c, 3)
    orientations: np.ndarray       # (o, 3) rad
    adaptive: np.ndarray           # (c, o) bool
    peripheral: np.ndarray         # (c, o) bool
    fixed: np.ndarray              # (c, o) bool at the best fixed alpha
    fixed_alpha_deg: float
    per_alpha_counts: np.ndarray   # (m,) feasible poses at each fixed alpha

    def summary(self) -> dict:
        total = self.adaptive.size
        cell = self.grid.cell_volume

        box = self.positions.shape[0] * cell

        def entry(mask):
            return {"poses": int(mask.sum()), "fraction": float(mask.sum() / total),
                    "position_cells": int(mask.any(axis=1).sum()),
                    "volume": float(mask.sum() / total * box)}
        return {"sampled_poses": int(total), "position_cells": int(self.positions.shape[0]),
                "box_volume": float(box),
                "orientations": int(self.orientations.shape[0]),
                "alpha_step_deg": self.grid.alpha_step_deg,
                "adaptive": entry(self.adaptive),
                "fixed_alpha": {**entry(self.fixed), "alpha_deg": self.fixed_alpha_deg},
                "peripheral_only": entry(self.peripheral)}


def analyse(machine: Machine, grid: PoseGrid, progress=None, chunk_poses: int = 20000) -> WorkspaceResult:
    """Evaluate every sampled pose at every alpha (module docstring). ``progress`` is
    called with (done, total) pose counts."""
    positions = grid.positions()
    orientations = grid.orientations()
    alphas = grid.alphas
    c, o, m = positions.shape[0], orientations.shape[0], alphas.shape[0]
    total = c * o
    adaptive = np.zeros(total, dtype=bool)
    peripheral = np.zeros(total, dtype=bool)
    bits = np.zeros((total, (m + 7) // 8), dtype=np.uint8)     # feasible at each alpha
    cells_per_chunk = max(1, chunk_poses // o)
    for start in range(0, c, cells_per_chunk):
        stop = min(start + cells_per_chunk, c)
        poses = np.column_stack([np.repeat(positions[start:stop], o, axis=0),
                                 np.tile(orientations, (stop - start, 1))])
        lo, hi = start * o, stop * o
        norm = normalised_free(machine, alpha_free_values(machine, poses))
        peripheral[lo:hi] = np.all(norm[:, list(PERIPHERAL)] >= 0, axis=1)
        candidates = np.flatnonzero(worst_free_margin(norm) >= 0)
        if candidates.size:
            # the paper's workspace: feasible states of either working mode
            feasible = evaluate_constraints(machine, poses[candidates], alphas).worst_either_mode >= 0
            adaptive[lo + candidates] = feasible.any(axis=1)
            bits[lo + candidates] = np.packbits(feasible, axis=1)
        if progress is not None:
            progress(hi, total)
    per_alpha = np.unpackbits(bits, axis=1, count=m).sum(axis=0)
    best = int(np.argmax(per_alpha))
    fixed = np.unpackbits(bits, axis=1, count=m)[:, best].astype(bool)
    return WorkspaceResult(grid, positions, orientations, adaptive.reshape(c, o),
                           peripheral.reshape(c, o), fixed.reshape(c, o),
                           float(np.degrees(alphas[best])), per_alpha)


@dataclass
class DexterityMap:
    """Maximum kappa_v and kappa_w over the sampled orientations and alphas on an x, y grid
    at height z (the paper's Figure 3), each (ny, nx); 0 where no state has a real solution."""
    z: float
    x: np.ndarray
    y: np.ndarray
    kappa_v: np.ndarray
    kappa_w: np.ndarray


def dexterity_map(machine: Machine, grid: PoseGrid, z: float, x=None, y=None,
                  chunk_poses: int = 20000) -> DexterityMap:
    """Figure 3 at height z over x, y (default [-0.4, 0.4] in steps of 0.05, scaled)."""
    size = machine.geometry.R / 1.5
    x = axis_values(-0.4 * size, 0.4 * size, 0.05 * size) if x is None else np.asarray(x, float)
    y = axis_values(-0.4 * size, 0.4 * size, 0.05 * size) if y is None else np.asarray(y, float)
    orientations = grid.orientations()
    o = orientations.shape[0]
    yy, xx = np.meshgrid(y, x, indexing="ij")
    cells = np.column_stack([xx.ravel(), yy.ravel(), np.full(xx.size, z)])
    kv = np.zeros(cells.shape[0])
    kw = np.zeros(cells.shape[0])
    per = max(1, chunk_poses // o)
    for start in range(0, cells.shape[0], per):
        stop = min(start + per, cells.shape[0])
        poses = np.column_stack([np.repeat(cells[start:stop], o, axis=0), np.tile(orientations, (stop - start, 1))])
        dex = dexterity_indices(machine.geometry, poses, grid.alphas)
        kv[start:stop] = dex.kappa_v.max(axis=1).reshape(stop - start, o).max(axis=1)
        kw[start:stop] = dex.kappa_w.max(axis=1).reshape(stop - start, o).max(axis=1)
    return DexterityMap(z, x, y, kv.reshape(yy.shape), kw.reshape(yy.shape))
