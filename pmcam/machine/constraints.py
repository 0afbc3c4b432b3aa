"""Workspace constraints of docs/model.md, each with its value, limit and margin.

For n poses at m centre-limb angles, :func:`evaluate_constraints` returns the value of
every constraint, shape (n, m, K), with K = len(CONSTRAINTS). Each constraint holds when
``value <= limit`` (sense ``"<="``) or ``value >= limit`` (sense ``">="``). Its margin is
``limit - value`` or ``value - limit`` in the constraint's own unit; the normalised margin
divides that by a scale of the constraint (the stroke range, the angle limit, the Table 1
threshold), so that margins of different units can be compared and the binding
constraint named. Angles are reported in degrees, lengths in the machine unit.

Constraints (spec "Workspace constraints"):

1. ``real_L1``, ``real_L2``, ``real_L4``: horizontal distance |N_i - A_i|_xy <= a;
   ``real_L6L7``: |Z_N6| <= c (the square root arguments are >= 0).
2. ``stroke_min_Li`` / ``stroke_max_Li``: each L_i within its stroke.
3. ``passive_base_limbK`` / ``passive_platform_limbK``: link to mounting axis angle.
4. ``det_jtheta5``, ``sigma_min_jtheta``, ``sigma_min_ja``, ``kappa_v``, ``kappa_w`` (Table 1).
5. ``tilt`` (theta) and ``torsion`` (|phi + psi|).
6. ``working_mode``: det(J_a) keeps the sign it has at the machine's rest configuration
   (value: the normalised det(J_a) of :mod:`pmcam.machine.dexterity` times that sign, limit 0).
   Every feasible state has sigma_min(J_a) >= t > 0, so det(J_a) cannot change sign along
   a feasible motion: the feasible set falls into two working modes, and a machine that
   starts at rest only ever reaches the states of its rest's mode.
7. ``clearance``: the least distance between two limb bodies that can meet, less their
   radii (:mod:`pmcam.machine.bodies`), at least the machine's clearance; ``pair`` (n, m)
   names the pair that gives it.

Where a pose has no real solution the values that need one are NaN; the ``real_*``
constraints still say by how much it misses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pmcam.machine.bodies import PAIR_NAMES, clearances, pair_names
from pmcam.machine.dexterity import Dexterity, dexterity_indices
from pmcam.machine.frames import torsion
from pmcam.machine.kinematics import inverse_kinematics, jacobian_theta_diagonal, platform_geometry
from pmcam.machine.model import ACTUATOR_NAMES, Machine


@dataclass(frozen=True)
class Constraint:
    name: str
    sense: str      # "<=" or ">="
    unit: str       # "length", "deg" or "" (dimensionless)


def _build_list() -> tuple[Constraint, ...]:
    out = [Constraint(f"real_L{i}", "<=", "length") for i in (1, 2, 4)]
    out.append(Constraint("real_L6L7", "<=", "length"))
    for name in ACTUATOR_NAMES:
        out.append(Constraint(f"stroke_min_{name}", ">=", "length"))
        out.append(Constraint(f"stroke_max_{name}", "<=", "length"))
    for side in ("base", "platform"):
        out.extend(Constraint(f"passive_{side}_limb{k}", "<=", "deg") for k in range(1, 7))
    out.extend(Constraint(name, ">=", "") for name in
               ("det_jtheta5", "sigma_min_jtheta", "sigma_min_ja", "kappa_v", "kappa_w"))
    out.append(Constraint("tilt", "<=", "deg"))
    out.append(Constraint("torsion", "<=", "deg"))
    out.append(Constraint("working_mode", ">=", ""))
    out.append(Constraint("clearance", ">=", "length"))
    return tuple(out)


CONSTRAINTS = _build_list()
CONSTRAINT_INDEX = {c.name: k for k, c in enumerate(CONSTRAINTS)}
_SIGN = np.array([1.0 if c.sense == "<=" else -1.0 for c in CONSTRAINTS])
#: The constraints that depend on the centre-limb angle; every other one is alpha-free.
ALPHA_DEPENDENT = tuple(CONSTRAINT_INDEX[k] for k in (
    "stroke_min_L6", "stroke_max_L6", "stroke_min_L7", "stroke_max_L7",
    "passive_platform_limb6", "sigma_min_ja", "kappa_v", "kappa_w", "working_mode", "clearance"))
#: The working-mode constraint's index in CONSTRAINTS.
WORKING_MODE = CONSTRAINT_INDEX["working_mode"]
CLEARANCE = CONSTRAINT_INDEX["clearance"]
ALPHA_FREE = tuple(k for k in range(len(CONSTRAINTS)) if k not in ALPHA_DEPENDENT)


def constraint_limits(machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """Limits (K,) and normalising scales (K,) of every constraint for ``machine``."""
    g, act, sing = machine.geometry, machine.actuators, machine.singularity
    limits, scales = [], []
    for _ in (1, 2, 4):
        limits.append(g.a)
        scales.append(g.a)
    limits.append(g.c)
    scales.append(g.c)
    for i in range(7):
        span = float(act.stroke_max[i] - act.stroke_min[i])
        limits += [float(act.stroke_min[i]), float(act.stroke_max[i])]
        scales += [span, span]
    passive = _degrees(machine.passive_max_angle)
    limits += [passive] * 12
    scales += [passive] * 12
    for t in (sing.det_jtheta5_min, sing.sigma_min_jtheta_min, sing.sigma_min_ja_min,
              sing.kappa_v_min, sing.kappa_w_min):
        limits.append(t)
        scales.append(t if t > 0 else 1.0)
    for limit in (machine.tilt_max, machine.torsion_max):
        limits.append(_degrees(limit))
        scales.append(_degrees(limit))
    limits.append(0.0)                  # working_mode: the normalised det(J_a), in [-1, 1]
    scales.append(1.0)
    limits.append(machine.bodies.clearance if machine.bodies else 0.0)   # clearance, on the scale of r
    scales.append(g.r)
    return np.array(limits), np.array(scales)


def machine_mode(machine: Machine) -> float:
    """The machine's working mode: the sign (+1 or -1) of det(J_a) at its rest
    configuration (+1 where the rest is singular, which the rest check refuses)."""
    return _rest_mode(machine.geometry, tuple(machine.rest_pose), float(machine.rest_alpha))


@lru_cache(maxsize=64)
def _rest_mode(geometry, rest_pose: tuple, rest_alpha: float) -> float:
    det = dexterity_indices(geometry, np.array([rest_pose]), [rest_alpha]).det_ja[0, 0]
    return -1.0 if det < 0 else 1.0


@dataclass(frozen=True)
class ConstraintValues:
    """Constraint values of n poses at m centre-limb angles, with their limits.

    - free : (n, len(ALPHA_FREE)) values of the alpha-free constraints.
    - dependent : (len(ALPHA_DEPENDENT), n, m) values of the others (constraint-major, so
      that each is a contiguous (n, m) block).

    ``values`` assembles both as (n, m, K) in the order of CONSTRAINTS. ``margins`` is the
    signed distance inside the limit (positive holds) in the constraint's unit;
    ``normalised`` divides by the constraint's scale. NaN values (no real solution)
    count as violated.
    """
    free: np.ndarray
    dependent: np.ndarray
    limits: np.ndarray
    scales: np.ndarray
    alphas: np.ndarray
    dexterity: Dexterity
    pair: np.ndarray | None = None     # (n, m) the clearance's pair (an index of pair_names)
    pair_names: tuple = PAIR_NAMES

    @property
    def values(self) -> np.ndarray:
        n, m = self.alphas.shape
        out = np.empty((n, m, len(CONSTRAINTS)))
        out[:, :, ALPHA_FREE] = self.free[:, None, :]
        out[:, :, ALPHA_DEPENDENT] = np.moveaxis(self.dependent, 0, -1)
        return out

    def _normalise(self, values, index):
        return _normalised(values, list(index), self.limits, self.scales)

    @property
    def margins(self) -> np.ndarray:
        return _SIGN * (self.limits - self.values)

    @property
    def normalised(self) -> np.ndarray:
        out = self.margins / self.scales
        return np.where(np.isnan(out), -np.inf, out)

    @property
    def worst_free(self) -> np.ndarray:
        """(n,) smallest normalised margin of the alpha-free constraints (see
        :func:`worst_free_margin`)."""
        return worst_free_margin(self._normalise(self.free, ALPHA_FREE))

    def _worst(self, skip=()) -> np.ndarray:
        worst = np.broadcast_to(self.worst_free[:, None], self.alphas.shape)
        for j, k in enumerate(ALPHA_DEPENDENT):
            if k in skip:
                continue
            norm = _SIGN[k] * (self.limits[k] - self.dependent[j]) / self.scales[k]
            worst = np.fmin(worst, norm)   # NaN (no real solution): worst_free ranks the miss
        return worst

    @property
    def worst(self) -> np.ndarray:
        """(n, m) smallest normalised margin: >= 0 exactly where every constraint holds."""
        return self._worst()

    @property
    def feasible(self) -> np.ndarray:
        """(n, m) every constraint holds."""
        return self.worst >= 0

    @property
    def worst_either_mode(self) -> np.ndarray:
        """(n, m) smallest normalised margin of every constraint but the working mode."""
        return self._worst(skip=(WORKING_MODE,))

    @property
    def mode(self) -> np.ndarray:
        """(n, m) working mode of each state: the sign of det(J_a) (0 where undefined)."""
        return np.sign(self.dexterity.det_ja)

    def violations(self, pose: int, angle: int) -> list[dict]:
        """The constraints violated at one (pose, angle): ``{constraint, value, limit}``,
        most violated (normalised) first. Constraints without a value there (no real
        solution) are left out; the ``real_*`` ones then say why."""
        values = np.empty(len(CONSTRAINTS))
        values[list(ALPHA_FREE)] = self.free[pose]
        values[list(ALPHA_DEPENDENT)] = self.dependent[:, pose, angle]
        norm = self._normalise(values, range(len(CONSTRAINTS)))
        out = []
        for k in np.argsort(norm, kind="stable"):
            if norm[k] >= 0:
                break
            if not np.isnan(values[k]):
                out.append({"constraint": CONSTRAINTS[k].name, "value": float(values[k]),
                            "limit": float(self.limits[k])})
                if k == CLEARANCE and self.pair is not None and self.pair[pose, angle] >= 0:
                    out[-1]["pair"] = self.pair_names[int(self.pair[pose, angle])]
        return out


def worst_free_margin(norm: np.ndarray) -> np.ndarray:
    """(n,) smallest of normalised alpha-free margins (n, len(ALPHA_FREE)). Without a real
    solution it is below -1 and ranks poses by how far they miss."""
    reach = norm[:, :4].min(axis=1)            # the four real_* constraints come first
    return np.where(reach >= 0, norm.min(axis=1), np.minimum(reach, -1.0) + reach)


def alpha_free_values(machine: Machine, poses, platform=None) -> np.ndarray:
    """Values (n, len(ALPHA_FREE)) of the constraints that do not depend on alpha, without
    any dexterity work beyond J_theta's diagonal: a cheap first filter of poses."""
    g = machine.geometry
    poses = np.asarray(poses, dtype=float)
    if platform is None:
        platform = platform_geometry(g, poses)
    fixed = platform.fixed_actuators
    links = platform.fixed_links
    z_axis = platform.rotation[:, :, 2]
    d = jacobian_theta_diagonal(platform)
    real = platform.real
    with np.errstate(invalid="ignore"):
        length = np.linalg.norm(links, axis=-1)
        base_angle = np.degrees(np.arccos(np.clip(links[..., 2] / length, -1, 1)))
        plat_angle = np.degrees(np.arccos(np.clip(
            np.einsum("nkj,nj->nk", links, z_axis) / length, -1, 1)))
        z6 = platform.joints[:, 5, 2]
        base6 = np.degrees(np.arccos(np.clip(z6 / g.c, -1, 1)))
    free = np.column_stack([
        np.sqrt(np.clip(g.a ** 2 - platform.pus_sq, 0.0, None)),          # real_L1, L2, L4
        np.abs(z6),                                                        # real_L6L7
        np.repeat(fixed, 2, axis=1),                                       # strokes L1..L5
        base_angle, base6, plat_angle,                                     # passive (limb6 platform is alpha-dependent)
        np.abs(np.prod(d[:, :5], axis=1)), np.min(np.abs(d), axis=1),      # det_jtheta5, sigma_min_jtheta
        # tilt and torsion in degrees to 1e-10, as the limits are: a torsion set at its
        # limit comes back from the platform pose's ZYZ angles 1e-14 deg beyond it
        np.round(np.degrees(poses[:, 4]), 10), np.round(np.degrees(np.abs(torsion(poses[:, 3], poses[:, 5]))), 10),
    ])
    needs_real = [j for j, k in enumerate(ALPHA_FREE)
                  if not CONSTRAINTS[k].name.startswith("real_")
                  and CONSTRAINTS[k].name not in ("tilt", "torsion")]
    free[np.ix_(~real, needs_real)] = np.nan
    return free


def normalised_free(machine: Machine, free: np.ndarray) -> np.ndarray:
    """Normalised margins (n, len(ALPHA_FREE)) of alpha-free values; -inf where undefined."""
    return _normalised(free, list(ALPHA_FREE), *constraint_limits(machine))


def _normalised(values, index, limits, scales):
    """Normalised margins of ``values`` (..., len(index)) of the constraints ``index``:
    positive inside the limit, in units of each constraint's scale; -inf where undefined."""
    out = _SIGN[index] * (limits[index] - values) / scales[index]
    return np.where(np.isnan(out), -np.inf, out)


def evaluate_constraints(machine: Machine, poses, alphas) -> ConstraintValues:
    """Every constraint of ``poses`` (n, 6; length unit, rad) at ``alphas`` ((m,) or
    (n, m), rad) on ``machine``."""
    g = machine.geometry
    poses = np.asarray(poses, dtype=float)
    solution = inverse_kinematics(g, poses, alphas)
    platform = solution.platform
    real = platform.real
    dex = dexterity_indices(g, poses, solution.alphas, platform=platform)
    free = alpha_free_values(machine, poses, platform)
    z_axis = platform.rotation[:, :, 2]
    z6 = platform.joints[:, 5, 2]
    # n_6 . z' / c with n_6 = (-rho cos alpha, -rho sin alpha, Z_N6)
    rho = platform.rho[:, None]
    along = (z6 * z_axis[:, 2])[:, None] - rho * (np.cos(solution.alphas) * z_axis[:, 0, None]
                                                  + np.sin(solution.alphas) * z_axis[:, 1, None])
    with np.errstate(invalid="ignore"):
        plat6 = np.degrees(np.arccos(np.clip(along / g.c, -1, 1)))
    if machine.bodies is not None:
        clear, pair = clearances(machine, platform, solution.L6, solution.L7)
    else:
        clear, pair = np.full(solution.L6.shape, np.inf), None
    dependent = np.stack([solution.L6, solution.L6, solution.L7, solution.L7, plat6,
                          dex.sigma_min_ja, dex.kappa_v, dex.kappa_w,
                          machine_mode(machine) * dex.det_ja, clear], axis=0)
    dependent[:, ~real] = np.nan
    limits, scales = constraint_limits(machine)
    return ConstraintValues(free, dependent, limits, scales, solution.alphas, dex, pair, pair_names(machine))


def _degrees(angle: float) -> float:
    """Degrees of a limit read from a file in degrees, without the rad round trip's 1e-14."""
    return round(math.degrees(angle), 10)

