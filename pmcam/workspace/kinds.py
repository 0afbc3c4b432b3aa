"""The workspace kinds a parallel-robot designer compares (Merlet's terms), as predicates on
positions for :func:`pmcam.workspace.boundary.search`.

- maximal: positions with some feasible orientation of a sampled set within the machine's
  tilt and torsion limits;
- constant orientation: positions where one given orientation is feasible;
- total orientation: positions where every orientation of a set is feasible (each with its
  own centre-limb angle).

Orientations are (tilt, azimuth, torsion) in degrees, the platform's R = Rz(azimuth)
Ry(tilt) Rz(torsion - azimuth); positions (p, 3) in the machine unit, base frame. A pose
counts as feasible with some alpha of the alpha grid satisfying every constraint of
:mod:`pmcam.machine.constraints`. Each kind is measured with seven flags (:data:`FLAGS`): with the
adaptive centre limb and with the best fixed alpha, each in either working mode, in the rest
configuration's and in the other; and with the peripheral limbs only (alpha ignored, so not
split by mode). The maximal kind's set holds every other kind's orientations, so that the
kinds nest: total within constant within maximal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmcam.machine.constraints import (alpha_free_values, evaluate_constraints, machine_mode, normalised_free,
                           worst_free_margin)
from pmcam.machine.model import Machine
from pmcam.workspace.pose_grid import PERIPHERAL, axis_values

FLAGS = ("adaptive", "adaptive_rest_mode", "adaptive_other_mode",
         "fixed_alpha", "fixed_alpha_rest_mode", "fixed_alpha_other_mode", "peripheral_only")
_CHUNK = 24                  # orientations per round (a position stops once decided)
_POSES = 16_384              # poses per evaluation


def orientation_angles(tilt_azimuth_torsion_deg) -> np.ndarray:
    """(o, 3) ZYZ angles (phi, theta, psi) in rad of (o, 3) (tilt, azimuth, torsion) in deg."""
    t = np.radians(np.asarray(tilt_azimuth_torsion_deg, dtype=float).reshape(-1, 3))
    return np.column_stack([t[:, 1], t[:, 0], t[:, 2] - t[:, 1]])


def orientation_set(tilt, azimuth, torsion) -> np.ndarray:
    """(o, 3) (tilt, azimuth, torsion) deg of every combination; a level tilt once per torsion."""
    out = [(th, az, tau) for th in tilt for az in (azimuth if th > 1e-9 else azimuth[:1]) for tau in torsion]
    return np.array(out, dtype=float).reshape(-1, 3)


@dataclass(frozen=True)
class Kind:
    """A workspace kind: its orientations (o, 3) (tilt, azimuth, torsion) deg, and whether
    every one of them must be feasible (total orientation) or some one (maximal, constant)."""
    name: str
    label: str
    orientations: np.ndarray
    every: bool = False


def default_kinds(machine: Machine, step_deg: float = 30.0, constant=None, total=None) -> list[Kind]:
    """The maximal workspace on a grid of ``step_deg`` in tilt and torsion (and twice that in
    azimuth) within the machine's limits; the constant-orientation workspace of each of
    ``constant`` ((c, 3) tilt, azimuth, torsion deg; default three in the region of the rest
    configuration, one in the other mode's); the total-orientation workspace of the set
    ``total`` (default tilt 40 deg at every azimuth by 45 deg, torsion 40 and 50 deg on the
    side of the rest's torsion: a cone of tool axes that seed holds in one working mode)."""
    tilt_max, torsion_max = math.degrees(machine.tilt_max), math.degrees(machine.torsion_max)
    rest_torsion = math.degrees(machine.rest_pose[3] + machine.rest_pose[5])
    side = -1.0 if rest_torsion < 0 else 1.0
    if constant is None:
        constant = [(30.0, 0.0, 45.0 * side), (30.0, 90.0, 45.0 * side), (40.0, 0.0, -40.0 * side)]
    if total is None:
        total = orientation_set([40.0], axis_values(0.0, 315.0, 45.0), np.sort(side * axis_values(40.0, 50.0, 10.0)))
    constant = np.asarray(constant, dtype=float).reshape(-1, 3)
    total = np.asarray(total, dtype=float).reshape(-1, 3)
    grid = orientation_set(axis_values(0.0, tilt_max, step_deg), axis_values(0.0, 360.0 - 2 * step_deg, 2 * step_deg),
                           axis_values(-torsion_max, torsion_max, step_deg))
    every = np.unique(np.vstack([grid, constant, total]), axis=0)
    kinds = [Kind("maximal", f"maximal (tilt 0-{tilt_max:g}, torsion +-{torsion_max:g} deg, every {step_deg:g} deg; "
                             f"{len(every)} orientations)", every)]
    kinds += [Kind(f"constant_{i + 1}", f"constant orientation tilt {o[0]:g}, azimuth {o[1]:g}, torsion {o[2]:g} deg",
                   o[None, :]) for i, o in enumerate(constant)]
    kinds.append(Kind("total", f"total orientation ({len(total)} orientations: tilt {total[:, 0].min():g} to "
                               f"{total[:, 0].max():g}, torsion {total[:, 2].min():g} to {total[:, 2].max():g} deg, "
                               f"azimuths {', '.join(f'{a:g}' for a in np.unique(total[:, 1]))})",
                      total, every=True))
    return kinds


def _pose_flags(machine: Machine, poses: np.ndarray, alphas, fixed: int, mode: float) -> np.ndarray:
    """(n, 7) :data:`FLAGS` of each pose (n, 6) at ``alphas`` (m,) rad, ``fixed`` the index
    of the fixed alpha among them; with ``alphas`` None, only the alpha-free peripheral flag."""
    norm = normalised_free(machine, alpha_free_values(machine, poses))
    out = np.zeros((len(poses), len(FLAGS)), dtype=bool)
    out[:, 6] = np.all(norm[:, list(PERIPHERAL)] >= 0, axis=1)
    candidates = np.flatnonzero(worst_free_margin(norm) >= 0) if alphas is not None else []
    if len(candidates):
        values = evaluate_constraints(machine, poses[candidates], alphas)
        either = values.worst_either_mode >= 0
        rest = either & (values.mode == mode)
        other = either & (values.mode == -mode)
        for column, states in zip((0, 1, 2), (either, rest, other)):
            out[candidates, column] = states.any(axis=1)
            out[candidates, column + 3] = states[:, fixed]
    return out


_ADAPTIVE, _FIXED, _PERIPHERAL = [0, 1, 2], [3, 4, 5], [6]


def kind_flags(machine: Machine, kind: Kind, positions, alphas, fixed: int) -> np.ndarray:
    """(p, 7) :data:`FLAGS` of ``kind`` at positions (p, 3); ``alphas`` (m,) rad, ``fixed``
    the index of the fixed alpha among them. Orientations are taken a few at a time in a
    fixed shuffled order, and each position is evaluated only for the flags it still has open
    (a flag of the maximal or constant kind is open until it holds, of the total kind until it
    fails): every alpha while an adaptive flag is open, the fixed alpha alone while only a
    fixed-alpha flag is, the alpha-free constraints alone while only the peripheral one is."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    angles = orientation_angles(kind.orientations)
    order = np.random.default_rng(0).permutation(len(angles))
    mode = machine_mode(machine)
    out = np.full((len(positions), len(FLAGS)), kind.every, dtype=bool)
    active = np.arange(len(positions))
    for start in range(0, len(order), _CHUNK):
        chunk = angles[order[start:start + _CHUNK]]
        per = max(1, _POSES // len(chunk))
        open_ = out[active] == kind.every
        full = open_[:, _ADAPTIVE].any(axis=1)
        narrow = ~full & open_[:, _FIXED].any(axis=1)
        free = ~full & ~narrow & open_[:, _PERIPHERAL].any(axis=1)
        for group, grid, index, measured in ((active[full], alphas, fixed, slice(None)),
                                             (active[narrow], alphas[fixed:fixed + 1], 0, _FIXED + _PERIPHERAL),
                                             (active[free], None, 0, _PERIPHERAL)):
            for a in range(0, len(group), per):
                at = group[a:a + per]
                poses = np.column_stack([np.repeat(positions[at], len(chunk), axis=0), np.tile(chunk, (len(at), 1))])
                found = _pose_flags(machine, poses, grid, index, mode).reshape(len(at), len(chunk), -1)
                found = found.all(axis=1) if kind.every else found.any(axis=1)
                rows = out[at]
                rows[:, measured] = (rows[:, measured] & found[:, measured]) if kind.every \
                    else (rows[:, measured] | found[:, measured])
                out[at] = rows
        active = active[(out[active] == kind.every).any(axis=1)]
        if not len(active):
            break
    return out


def best_fixed_alpha(machine: Machine, kind: Kind, positions, alphas) -> int:
    """Index of the alpha at which ``kind`` holds (either mode) at the most of ``positions``
    (p, 3), a pilot sample; ties go to the alpha feasible for the most (position,
    orientation) pairs, then to the first."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    angles = orientation_angles(kind.orientations)
    o = len(angles)
    poses = np.column_stack([np.repeat(positions, o, axis=0), np.tile(angles, (len(positions), 1))])
    states = np.zeros((len(poses), len(alphas)), dtype=bool)
    for a in range(0, len(poses), _POSES):
        norm = normalised_free(machine, alpha_free_values(machine, poses[a:a + _POSES]))
        candidates = a + np.flatnonzero(worst_free_margin(norm) >= 0)
        if candidates.size:
            states[candidates] = evaluate_constraints(machine, poses[candidates], alphas).worst_either_mode >= 0
    states = states.reshape(len(positions), o, len(alphas))
    holds = states.all(axis=1) if kind.every else states.any(axis=1)
    return int(np.argmax(holds.sum(axis=0) * (states.shape[0] * o + 1) + states.sum(axis=(0, 1))))
