"""Inverse and forward kinematics of the 7-actuator manipulator (docs/model.md).

Frames: every vector is in the base frame O-xyz unless its name says otherwise.
Units: machine length unit; angles in rad.
Shapes: ``n`` poses, ``m`` centre-limb angles per pose.

- ``poses`` : (n, 6) array ``(x, y, z, phi, theta, psi)`` of the platform in the base frame.
- ``alphas`` : (m,) angles shared by every pose, or (n, m) one row per pose.
- Actuator values ``L1..L7`` are in that order on the last axis of length 7.

Limb order on axes of length 6 is the spec's limb index 1..6: PUS limbs 1, 2, 4 (index
0, 1, 3), SPU limbs 3, 5 (index 2, 4), centre limb 6 (index 5).
"""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass

import numpy as np

from pmcam.errors import ForwardKinematicsError
from pmcam.machine.frames import matrix_to_zyz, rotation_about_axis, zyz_to_matrix
from pmcam.machine.model import Geometry

PUS = (0, 1, 3)
SPU = (2, 4)


def as_alpha_grid(alphas, n: int) -> np.ndarray:
    """Centre-limb angles as an (n, m) array (a shared (m,) grid is broadcast, not copied)."""
    alphas = np.asarray(alphas, dtype=float)
    if alphas.ndim == 0:
        alphas = alphas.reshape(1)
    if alphas.ndim == 1:
        return np.broadcast_to(alphas, (n, alphas.shape[0]))
    if alphas.ndim == 2 and alphas.shape[0] == n:
        return alphas
    raise ValueError(f"alphas must have shape (m,) or ({n}, m), got {alphas.shape}")


def as_poses(poses) -> np.ndarray:
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6:
        raise ValueError(f"poses must have shape (n, 6), got {poses.shape}")
    return poses


@dataclass(frozen=True)
class PlatformGeometry:
    """What the inverse kinematics needs of n poses before any centre-limb angle is chosen.

    rotation : (n, 3, 3) platform orientation R.
    arms : (n, 6, 3) q_i = R p_i, moment arms from O' to N_i.
    joints : (n, 6, 3) N_i = O' + q_i.
    pus_sq : (n, 3) a^2 - (X_Ni - X_Ai)^2 - (Y_Ni - Y_Ai)^2 for limbs 1, 2, 4 (real when >= 0).
    centre_sq : (n,) c^2 - Z_N6^2 (real when >= 0).
    fixed_links : (n, 5, 3) n_1..n_5 (PUS: N_i - U_i, SPU: N_i - A_i), NaN z where not real.
    fixed_actuators : (n, 5) L1..L5, NaN where not real.
    rho : (n,) radius of the centre-limb circle, NaN where not real.
    """
    rotation: np.ndarray
    arms: np.ndarray
    joints: np.ndarray
    pus_sq: np.ndarray
    centre_sq: np.ndarray
    fixed_links: np.ndarray
    fixed_actuators: np.ndarray
    rho: np.ndarray

    @property
    def real(self) -> np.ndarray:
        """(n,) every square root argument is >= 0 (spec constraint 1)."""
        return np.all(self.pus_sq >= 0, axis=1) & (self.centre_sq >= 0)

    def __len__(self) -> int:
        return self.rotation.shape[0]

    def take(self, index) -> "PlatformGeometry":
        """The poses at ``index`` (a slice or an index array) of every field."""
        return PlatformGeometry(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))


def platform_geometry(geometry: Geometry, poses) -> PlatformGeometry:
    """Positions of the platform joints and the alpha-free part of the inverse kinematics.

    ``N_i = O' + R p_i``; PUS ``L_i = Z_Ni - sqrt(a^2 - (X_Ni - X_Ai)^2 - (Y_Ni - Y_Ai)^2)``;
    SPU ``L_i = |N_i - A_i|``; centre ``rho = sqrt(c^2 - Z_N6^2)`` (spec, "Inverse kinematics").
    """
    poses = as_poses(poses)
    rotation = zyz_to_matrix(poses[:, 3], poses[:, 4], poses[:, 5])
    arms = np.einsum("nij,kj->nki", rotation, geometry.platform_points)
    joints = poses[:, None, :3] + arms
    base = geometry.base_points
    horizontal = joints[:, :5, :2] - base[None, :, :2]
    pus_sq = geometry.a ** 2 - np.sum(horizontal[:, PUS, :] ** 2, axis=-1)
    centre_sq = geometry.c ** 2 - joints[:, 5, 2] ** 2
    with np.errstate(invalid="ignore"):
        pus_height = np.sqrt(pus_sq)
        rho = np.sqrt(centre_sq)
    links = joints[:, :5, :] - base[None, :, :]
    links[:, PUS, 2] = pus_height
    actuators = np.empty((poses.shape[0], 5))
    actuators[:, PUS] = joints[:, PUS, 2] - pus_height
    actuators[:, SPU] = np.linalg.norm(links[:, SPU, :], axis=-1)
    return PlatformGeometry(rotation, arms, joints, pus_sq, centre_sq, links, actuators, rho)


@dataclass(frozen=True)
class InverseSolution:
    """Inverse kinematics of n poses at m centre-limb angles each.

    platform : the alpha-free part (:class:`PlatformGeometry`).
    alphas : (n, m) centre-limb angles, rad.
    L6, L7 : (n, m) base slider positions ``X_N6 + rho cos alpha``, ``Y_N6 + rho sin alpha``.
    """
    platform: PlatformGeometry
    alphas: np.ndarray
    L6: np.ndarray
    L7: np.ndarray

    @property
    def real(self) -> np.ndarray:
        """(n,) real-solution flag; it does not depend on alpha."""
        return self.platform.real

    @property
    def actuators(self) -> np.ndarray:
        """(n, m, 7) L1..L7 (NaN where not real)."""
        n, m = self.alphas.shape
        out = np.empty((n, m, 7))
        out[:, :, :5] = self.platform.fixed_actuators[:, None, :]
        out[:, :, 5] = self.L6
        out[:, :, 6] = self.L7
        return out

    @property
    def centre_link(self) -> np.ndarray:
        """(n, m, 3) n_6 = N6 - U6 = (-rho cos alpha, -rho sin alpha, Z_N6)."""
        rho = self.platform.rho[:, None]
        out = np.empty(self.alphas.shape + (3,))
        out[..., 0] = -rho * np.cos(self.alphas)
        out[..., 1] = -rho * np.sin(self.alphas)
        out[..., 2] = self.platform.joints[:, 5, 2][:, None]
        return out

    @property
    def links(self) -> np.ndarray:
        """(n, m, 6, 3) link vectors n_1..n_6, each from its base-side to its platform-side joint."""
        n, m = self.alphas.shape
        out = np.empty((n, m, 6, 3))
        out[:, :, :5, :] = self.platform.fixed_links[:, None, :, :]
        out[:, :, 5, :] = self.centre_link
        return out


def inverse_kinematics(geometry: Geometry, poses, alphas) -> InverseSolution:
    """All seven actuator values of ``poses`` (n, 6) at centre-limb angles ``alphas``
    ((m,) or (n, m), rad). ``L6 = X_N6 + rho cos alpha``, ``L7 = Y_N6 + rho sin alpha``."""
    platform = platform_geometry(geometry, poses)
    alphas = as_alpha_grid(alphas, len(platform))
    rho = platform.rho[:, None]
    L6 = platform.joints[:, 5, 0][:, None] + rho * np.cos(alphas)
    L7 = platform.joints[:, 5, 1][:, None] + rho * np.sin(alphas)
    return InverseSolution(platform, alphas, L6, L7)


def jacobians(solution: InverseSolution) -> tuple[np.ndarray, np.ndarray]:
    """The velocity equations ``J_a V = J_theta Ldot`` (spec, "Velocity equations").

    Row i of J_a is ``[n_i^T, (q_i x n_i)^T]``; J_theta is diagonal ``n_1z, n_2z, L3, n_4z,
    L5`` in columns 1-5 and row 6 is ``[0 0 0 0 0, n_6x, n_6y]``.
    Returns J_a (n, m, 6, 6) and J_theta (n, m, 6, 7).
    """
    links = solution.links
    arms = np.broadcast_to(solution.platform.arms[:, None, :, :], links.shape)
    n, m = solution.alphas.shape
    ja = np.concatenate([links, np.cross(arms, links)], axis=-1)
    jtheta = np.zeros((n, m, 6, 7))
    diag = jacobian_theta_diagonal(solution.platform)
    for i in range(5):
        jtheta[:, :, i, i] = diag[:, i][:, None]
    jtheta[:, :, 5, 5] = links[:, :, 5, 0]
    jtheta[:, :, 5, 6] = links[:, :, 5, 1]
    return ja, jtheta


def jacobian_theta_diagonal(platform: PlatformGeometry) -> np.ndarray:
    """(n, 6) ``d = (n_1z, n_2z, L3, n_4z, L5, rho)``: ``J_theta J_theta^T = diag(d^2)``."""
    d = np.empty((len(platform), 6))
    d[:, PUS] = platform.fixed_links[:, PUS, 2]
    d[:, SPU] = platform.fixed_actuators[:, SPU]
    d[:, 5] = platform.rho
    return d


def forward_jacobian(solution: InverseSolution) -> np.ndarray:
    """``J = J_a^-1 J_theta`` (n, m, 6, 7); NaN where J_a is exactly singular."""
    ja, jtheta = jacobians(solution)
    out = np.full(jtheta.shape, np.nan)
    flat_a, flat_t = ja.reshape(-1, 6, 6), jtheta.reshape(-1, 6, 7)
    ok = np.isfinite(flat_a).all(axis=(1, 2)) & np.isfinite(flat_t).all(axis=(1, 2))
    ok[ok] = np.abs(np.linalg.det(flat_a[ok])) > 0
    if ok.any():
        out.reshape(-1, 6, 7)[ok] = np.linalg.solve(flat_a[ok], flat_t[ok])
    return out


def passive_joint_angles(solution: InverseSolution) -> tuple[np.ndarray, np.ndarray]:
    """Angles between each link and its mounting axes (spec constraint 3), rad.

    Base side: base +z at U_1, U_2, U_4, A_3, A_5 and U_6. Platform side: platform +z'
    at N_1..N_6. Returns ``(base, platform)``, each (n, m, 6); NaN where not real.
    """
    links = solution.links
    length = np.linalg.norm(links, axis=-1)
    z_platform = solution.platform.rotation[:, :, 2]          # (n, 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        base = np.arccos(np.clip(links[..., 2] / length, -1.0, 1.0))
        along = np.einsum("nmkj,nj->nmk", links, z_platform) / length
        platform = np.arccos(np.clip(along, -1.0, 1.0))
    return base, platform


# --- forward kinematics ---------------------------------------------------------------

@dataclass(frozen=True)
class ForwardSolution:
    """Result of :func:`forward_kinematics` for n samples.

    poses : (n, 6) platform poses (ZYZ, rad); alphas : (n,) centre-limb angles, rad.
    converged : (n,) bool; residual : (n,) largest |constraint| (length^2 units);
    iterations : Newton iterations used; reason : (n,) empty where converged.
    """
    poses: np.ndarray
    alphas: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    iterations: int
    reason: np.ndarray

    def raise_on_failure(self) -> "ForwardSolution":
        bad = np.flatnonzero(~self.converged)
        if bad.size:
            reasons = sorted(set(self.reason[bad].tolist()))
            raise ForwardKinematicsError(bad.tolist(), "; ".join(reasons))
        return self


def constraint_residuals(geometry: Geometry, rotation, position, actuators):
    """Residuals of the six loop-closure equations and their links.

    ``|N_i - U_i|^2 - a^2`` (PUS, U_i = (X_Ai, Y_Ai, L_i)), ``|N_i - A_i|^2 - L_i^2`` (SPU),
    ``|N_6 - U_6|^2 - c^2`` (centre, U_6 = (L6, L7, 0)).
    rotation (n, 3, 3), position (n, 3), actuators (n, 7). Returns residuals (n, 6),
    links (n, 6, 3) from the base-side joint to N_i, and arms q_i (n, 6, 3).
    """
    arms = np.einsum("nij,kj->nki", rotation, geometry.platform_points)
    joints = position[:, None, :] + arms
    base_side = np.zeros_like(joints)
    base_side[:, :5, :2] = geometry.base_points[None, :, :2]
    base_side[:, PUS, 2] = actuators[:, PUS]
    base_side[:, 5, 0] = actuators[:, 5]
    base_side[:, 5, 1] = actuators[:, 6]
    links = joints - base_side
    target = np.empty((rotation.shape[0], 6))
    target[:, PUS] = geometry.a ** 2
    target[:, SPU] = actuators[:, SPU] ** 2
    target[:, 5] = geometry.c ** 2
    return np.sum(links ** 2, axis=-1) - target, links, arms


def forward_kinematics(geometry: Geometry, actuators, initial_poses, *,
                       tolerance: float = 1e-12, max_iterations: int = 50) -> ForwardSolution:
    """Platform poses and centre-limb angles from actuator values L1..L7.

    Newton's method on the six constraint equations of :func:`constraint_residuals`,
    with the twist ``(v, w)`` of the platform as the step: the derivative of residual i
    along ``(v, w)`` is ``2 [n_i, q_i x n_i] . (v, w)``, row i of J_a, so each step
    solves ``J_a (v, w) = -r / 2`` and moves ``O' += v``, ``R = exp([w]x) R``.

    actuators : (n, 7); initial_poses : (n, 6) or (6,) warm start (a neighbouring sample).
    A sample fails when J_a is singular, the iteration does not converge (values that
    admit no pose), or it converges on another assembly branch (a PUS link below its
    slider or the platform below the centre-limb base).
    """
    actuators = np.asarray(actuators, dtype=float)
    if actuators.ndim != 2 or actuators.shape[1] != 7:
        raise ValueError(f"actuators must have shape (n, 7), got {actuators.shape}")
    n = actuators.shape[0]
    initial = np.broadcast_to(np.asarray(initial_poses, dtype=float), (n, 6))
    rotation = zyz_to_matrix(initial[:, 3], initial[:, 4], initial[:, 5])
    position = initial[:, :3].copy()
    scale = max(geometry.a, geometry.c) ** 2
    active = np.ones(n, dtype=bool)
    singular = np.zeros(n, dtype=bool)
    residual = np.full(n, np.inf)
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        idx = np.flatnonzero(active)
        r, links, arms = constraint_residuals(geometry, rotation[idx], position[idx], actuators[idx])
        residual[idx] = np.max(np.abs(r), axis=1)
        done = residual[idx] <= tolerance * scale
        active[idx[done]] = False
        idx, r, links, arms = idx[~done], r[~done], links[~done], arms[~done]
        if idx.size == 0:
            break
        ja = np.concatenate([links, np.cross(arms, links)], axis=-1)
        step, ok = _solve_batch(ja, -0.5 * r)
        singular[idx[~ok]] = True
        active[idx[~ok]] = False
        idx, step = idx[ok], step[ok]
        # Damp steps that would move further than the machine's size (a far-off start).
        norm = np.linalg.norm(step, axis=1)
        step *= np.minimum(1.0, geometry.a / np.maximum(norm, 1e-300))[:, None]
        position[idx] += step[:, :3]
        angle = np.linalg.norm(step[:, 3:], axis=1)
        axis = step[:, 3:] / np.maximum(angle, 1e-300)[:, None]
        rotation[idx] = rotation_about_axis(axis, angle) @ rotation[idx]
    return _judged(geometry, actuators, rotation, position, singular, iterations, max(tolerance, 1e-14) * scale * 10)


def _judged(geometry: Geometry, actuators, rotation, position, singular, iterations, tolerance) -> ForwardSolution:
    """Newton's end state re-orthonormalised (accumulated rounding), its residual judged
    against ``tolerance`` (length^2) and its assembly branch checked."""
    n = len(actuators)
    u, _, vt = np.linalg.svd(rotation)
    rotation = u @ vt
    r, links, _ = constraint_residuals(geometry, rotation, position, actuators)
    residual = np.max(np.abs(r), axis=1)
    converged = residual <= tolerance
    reason = np.full(n, "", dtype=object)
    reason[~converged] = "no convergence: the actuator values admit no pose near the start"
    branch = (links[:, PUS, 2].min(axis=1) < 0) | (position[:, 2] < 0)
    reason[converged & branch] = "converged on another assembly branch"
    reason[singular] = "J_a singular at an iterate"
    converged = converged & ~branch & ~singular
    phi, theta, psi = matrix_to_zyz(rotation)
    poses = np.column_stack([position, phi, theta, psi])
    alphas = np.arctan2(actuators[:, 6] - (position[:, 1] + rotation[:, 1, 2] * -geometry.b),
                        actuators[:, 5] - (position[:, 0] + rotation[:, 0, 2] * -geometry.b))
    return ForwardSolution(poses, alphas, converged, residual, iterations, reason)


def _solve_batch(matrices: np.ndarray, rhs: np.ndarray):
    """Solve (k, 6, 6) systems; returns solutions (k, 6) and an ok mask (non-singular)."""
    k = matrices.shape[0]
    sol = np.zeros((k, 6))
    if k == 0:
        return sol, np.ones(0, dtype=bool)
    s = np.linalg.svd(matrices, compute_uv=False)
    ok = s[:, -1] > 1e-12 * s[:, 0]
    if ok.any():
        sol[ok] = np.linalg.solve(matrices[ok], rhs[ok][..., None])[..., 0]
    return sol, ok
