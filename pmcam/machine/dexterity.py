"""Singularity and dexterity indices of paper Table 1 (docs/model.md).

For n poses at m centre-limb angles each, every index is an (n, m) array:

- ``det_jtheta5`` = |det J_theta'|, J_theta' the 5x5 diagonal block: |n_1z n_2z L3 n_4z L5|.
- ``sigma_min_jtheta``: J_theta J_theta^T = diag(d^2), d = (n_1z, n_2z, L3, n_4z, L5, rho),
  so the singular values of J_theta are |d_i| and sigma_min = min |d_i|.
- ``sigma_min_ja``: smallest singular value of J_a.
- ``kappa_v``, ``kappa_w`` = sigma_min / sigma_max of J_v, J_w (rows 1-3, 4-6 of
  J = J_a^-1 J_theta); both 0 where J_a is singular, sigma_min(J_a) <= 1e-9 sigma_max(J_a).
- ``det_ja``: det(J_a D) / prod_i |row i of J_a D|, D = diag(1, 1, 1, 1/r, 1/r, 1/r) (the
  moment columns in units of the platform radius r), in [-1, 1] (Hadamard's inequality):
  the working mode is its sign, and the ratio is dimensionless, so that it reads the same
  on a machine of any size. It never vanishes on the feasible set (sigma_min(J_a) >= t
  there), so it keeps its sign along any feasible motion.

Poses without a real inverse solution get 0 for every index. Units: lengths in the
machine unit (kappa is dimensionless). Angles in rad.

Two implementations give the same values: :func:`reference_indices` forms J and takes
SVDs (slow, obviously right), :func:`dexterity_indices` uses the structure of the spec's
last section and is the one pmcam runs.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numba import njit

from pmcam.machine.kinematics import (
    PlatformGeometry, as_alpha_grid, forward_jacobian, inverse_kinematics,
    jacobian_theta_diagonal, jacobians, platform_geometry,
)
from pmcam.machine.model import Geometry

#: J_a counts as singular when sigma_min(J_a) <= SINGULAR_RATIO * sigma_max(J_a).
SINGULAR_RATIO = 1e-9


@dataclass(frozen=True)
class Dexterity:
    """Table 1 indices and the normalised det(J_a), each (n, m). ``real`` (n,) marks poses
    with a real solution."""
    det_jtheta5: np.ndarray
    sigma_min_jtheta: np.ndarray
    sigma_min_ja: np.ndarray
    kappa_v: np.ndarray
    kappa_w: np.ndarray
    real: np.ndarray
    det_ja: np.ndarray

    @property
    def singular(self) -> np.ndarray:
        """(n, m) J_a singular (kappa set to 0) or no real solution."""
        return (self.kappa_v == 0) & (self.kappa_w == 0)

    def measure(self, name: str) -> np.ndarray:
        """A dexterity measure by name: kappa_v, kappa_w, sigma_min_ja or min_kappa."""
        if name == "min_kappa":
            return np.minimum(self.kappa_v, self.kappa_w)
        if name in ("kappa_v", "kappa_w", "sigma_min_ja"):
            return getattr(self, name)
        raise ValueError(f"unknown dexterity measure {name!r}")


DEXTERITY_MEASURES = ("min_kappa", "kappa_v", "kappa_w", "sigma_min_ja")


def _alpha_free(platform: PlatformGeometry, m: int):
    d = jacobian_theta_diagonal(platform)
    real = platform.real
    det5 = np.where(real, np.abs(np.prod(d[:, :5], axis=1)), 0.0)
    smin_t = np.where(real, np.min(np.abs(d), axis=1), 0.0)
    n = len(platform)
    return (np.broadcast_to(det5[:, None], (n, m)), np.broadcast_to(smin_t[:, None], (n, m)), real)


def reference_indices(geometry: Geometry, poses, alphas) -> Dexterity:
    """Table 1 indices by forming J_a, J_theta and J and taking their SVDs."""
    solution = inverse_kinematics(geometry, poses, alphas)
    n, m = solution.alphas.shape
    det5, smin_t, real = _alpha_free(solution.platform, m)
    ja, _ = jacobians(solution)
    ja = np.where(real[:, None, None, None], ja, 0.0)
    scaled = ja * np.array([1.0, 1.0, 1.0, 1 / geometry.r, 1 / geometry.r, 1 / geometry.r])
    with np.errstate(invalid="ignore", divide="ignore"):
        det_ja = np.nan_to_num(np.linalg.det(scaled) / np.prod(np.linalg.norm(scaled, axis=-1), axis=-1))
    s_a = np.linalg.svd(ja, compute_uv=False)
    smin_a = np.where(real[:, None], s_a[..., -1], 0.0)
    singular = ~real[:, None] | (s_a[..., -1] <= SINGULAR_RATIO * s_a[..., 0])
    jac = forward_jacobian(solution)
    jac = np.where(singular[..., None, None], 0.0, jac)
    s_v = np.linalg.svd(jac[..., :3, :], compute_uv=False)
    s_w = np.linalg.svd(jac[..., 3:, :], compute_uv=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        kv = np.where(singular, 0.0, s_v[..., -1] / s_v[..., 0])
        kw = np.where(singular, 0.0, s_w[..., -1] / s_w[..., 0])
    return Dexterity(det5, smin_t, smin_a, kv, kw, real, np.where(real[:, None], det_ja, 0.0))


# --- the fast path ---------------------------------------------------------------------
#
# With D = diag(d), M = D^-1 J_a and B = M^-1 one has J J^T = B B^T. Rows 1-5 of M are
# alpha-free; row 6 is m6(alpha) = cos(alpha) u + sin(alpha) w + z, because
# n_6 / rho = (-cos alpha, -sin alpha, Z_N6 / rho). Let X be a right inverse of the 5x6
# block M5 and n0 its null vector. Then
#     B = [X - n0 g^T / s,  n0 / s],   g = X^T m6,  s = n0 . m6,
# and for the rows v (1-3) or w (4-6) of B:
#     s^2 B_v B_v^T = s^2 X_v X_v^T - s (h n0_v^T + n0_v h^T) + (|g|^2 + 1) n0_v n0_v^T,
# with h = X_v g. kappa is scale-free, so kappa_v = sqrt(lambda_min / lambda_max) of that
# 3x3 matrix, whose entries are low-order polynomials in cos(alpha), sin(alpha) with
# per-pose coefficients. sigma_min(J_a)^2 is the smallest eigenvalue of
# J_a^T J_a = J5^T J5 + j6 j6^T, a rank-one update of a matrix whose eigen-decomposition
# (from the SVD of J5) is alpha-free: a secular equation in one unknown per pair.


@dataclass(frozen=True)
class _PoseFactors:
    """Alpha-free coefficients for a block of poses (k poses)."""
    s_coef: np.ndarray      # (k, 3): s = [cos, sin, 1] . s_coef
    g_gram: np.ndarray      # (k, 6): Guu, Gww, Gzz, Guw, Guz, Gwz
    h_coef: np.ndarray      # (k, 2, 3, 3): block (v, w), component, coefficient of [cos, sin, 1]
    a_sym: np.ndarray       # (k, 2, 6): X_b X_b^T as (00, 11, 22, 01, 02, 12)
    n0: np.ndarray          # (k, 2, 3)
    c_coef: np.ndarray      # (k, 6, 3): coordinates of j6 in the eigenbasis of J5^T J5
    lam: np.ndarray         # (k, 6): eigenvalues of J5^T J5, descending (last is 0)
    rank5: np.ndarray       # (k,) J5 has full row rank
    det_scale: np.ndarray   # (k,) det(U) det(V) prod(sv) / (r^3 prod |J5 D rows|) (see _det_ja)
    q6: np.ndarray          # (k, 3) moment arm of N6
    z6: np.ndarray          # (k,) Z_N6
    rho: np.ndarray         # (k,) radius of the centre-limb circle
    r: float                # platform radius


def _pose_factors(platform: PlatformGeometry, r: float) -> _PoseFactors:
    k = len(platform)
    d = jacobian_theta_diagonal(platform)
    links, arms = platform.fixed_links, platform.arms
    j5 = np.concatenate([links, np.cross(arms[:, :5], links)], axis=-1)      # (k, 5, 6)
    j5 = np.nan_to_num(j5)
    u_, sv, vt = np.linalg.svd(j5, full_matrices=True)                         # sv (k, 5)
    rank5 = sv[:, 4] > 1e-12 * np.maximum(sv[:, 0], 1e-300)
    inv_s = np.where(rank5[:, None], 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
    # X = J5^+ D5 (a right inverse of M5 = D5^-1 J5), n0 = null vector of J5.
    pinv = np.einsum("kji,kj,klj->kil", vt[:, :5, :], inv_s, u_)              # (k, 6, 5)
    x = pinv * np.nan_to_num(d[:, None, :5])
    n0 = vt[:, 5, :]
    # m6 = cos * u + sin * w + z
    q6 = arms[:, 5, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        zr = np.nan_to_num(platform.joints[:, 5, 2] / platform.rho)
    basis = np.zeros((k, 3, 6))
    basis[:, 0, 0] = -1.0
    basis[:, 0, 4], basis[:, 0, 5] = -q6[:, 2], q6[:, 1]           # -(q6 x ex)
    basis[:, 1, 1] = -1.0
    basis[:, 1, 3], basis[:, 1, 5] = q6[:, 2], -q6[:, 0]           # -(q6 x ey)
    basis[:, 2, 2] = zr
    basis[:, 2, 3], basis[:, 2, 4] = zr * q6[:, 1], -zr * q6[:, 0]  # zr (q6 x ez)
    g = np.einsum("kiq,kbi->kbq", x, basis)                          # (k, 3 [u,w,z], 5)
    s_coef = np.einsum("ki,kbi->kb", n0, basis)
    gg = np.einsum("kbq,kcq->kbc", g, g)
    g_gram = np.stack([gg[:, 0, 0], gg[:, 1, 1], gg[:, 2, 2], gg[:, 0, 1], gg[:, 0, 2],
                       gg[:, 1, 2]], axis=1)
    xb = np.stack([x[:, :3, :], x[:, 3:, :]], axis=1)                # (k, 2, 3, 5)
    h_coef = np.einsum("kbiq,kcq->kbic", xb, g)                      # (k, 2, 3, 3)
    a_full = np.einsum("kbiq,kbjq->kbij", xb, xb)
    a_sym = np.stack([a_full[..., 0, 0], a_full[..., 1, 1], a_full[..., 2, 2],
                      a_full[..., 0, 1], a_full[..., 0, 2], a_full[..., 1, 2]], axis=-1)
    rho = np.nan_to_num(platform.rho)
    c_coef = np.einsum("kei,kbi->keb", vt, basis) * rho[:, None, None]   # (k, 6, 3)
    lam = np.concatenate([sv ** 2, np.zeros((k, 1))], axis=1)
    rows = np.sqrt(np.sum(j5[..., :3] ** 2, axis=-1) + np.sum(j5[..., 3:] ** 2, axis=-1) / r ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        det_scale = np.nan_to_num(np.linalg.det(u_) * np.linalg.det(vt) * np.prod(sv, axis=1)
                                  / (r ** 3 * np.prod(rows, axis=1)))
    return _PoseFactors(s_coef, g_gram, h_coef, a_sym, np.stack([n0[:, :3], n0[:, 3:]], axis=1),
                        c_coef, lam, rank5, det_scale, q6, np.nan_to_num(platform.joints[:, 5, 2]), rho, r)


def _det_ja(f: _PoseFactors, cos, sin):
    """det(J_a D) / prod |rows of J_a D| at (k, m) angles. With J5 = U S V^T and n0 = V e_6,
    the cofactors of row 6 are c = det(U) det(V) prod(S) n0, so det(J_a) = j6 . c, and
    j6 . n0 is c_5, j6's last coordinate in the eigenbasis; det(D) = r^-3. Row 6 of J_a D
    is (n6, (q6 x n6) / r), n6 = (-rho cos, -rho sin, Z_N6)."""
    c5 = cos * f.c_coef[:, 5, 0, None] + sin * f.c_coef[:, 5, 1, None] + f.c_coef[:, 5, 2, None]
    rho, z, q = f.rho[:, None], f.z6[:, None], f.q6
    nx, ny = -rho * cos, -rho * sin
    mx = q[:, 1, None] * z - q[:, 2, None] * ny
    my = q[:, 2, None] * nx - q[:, 0, None] * z
    mz = q[:, 0, None] * ny - q[:, 1, None] * nx
    row6 = np.sqrt(rho * rho + z * z + (mx * mx + my * my + mz * mz) / f.r ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = f.det_scale[:, None] * c5 / row6
    return np.nan_to_num(ratio)


def _sym3_extreme_eigenvalues(a00, a11, a22, a01, a02, a12):
    """Smallest and largest eigenvalue of symmetric 3x3 matrices given by entries (any shape).

    Closed form (trigonometric solution of the characteristic cubic). Where two
    eigenvalues nearly coincide (|r| near 1) acos loses half the digits; those entries,
    flagged by the returned mask, must be solved another way.
    """
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = det / (2.0 * p * p * p)
    r = np.clip(np.nan_to_num(r), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    lam_max = q + 2.0 * p * np.cos(phi)
    lam_min = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return lam_min, lam_max, np.abs(r) > 1.0 - 1e-6


def _kappa(f: _PoseFactors, block: int, cos, sin, s, gq):
    """kappa of rows ``block`` (0: v, 1: w) of J at (k, m) angles."""
    n0 = f.n0[:, block, :]
    h = [cos * f.h_coef[:, block, i, 0, None] + sin * f.h_coef[:, block, i, 1, None]
         + f.h_coef[:, block, i, 2, None] for i in range(3)]
    a = f.a_sym[:, block, :]
    s2 = s * s
    pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    entries = []
    for e, (i, j) in enumerate(pairs):
        ni, nj = n0[:, i, None], n0[:, j, None]
        entries.append(s2 * a[:, e, None] - s * (h[i] * nj + ni * h[j]) + gq * (ni * nj))
    lam_min, lam_max, ill = _sym3_extreme_eigenvalues(*entries)
    if ill.any():
        rows, cols = np.nonzero(ill)
        sym = np.empty((rows.size, 3, 3))
        for e, (i, j) in enumerate(pairs):
            sym[:, i, j] = sym[:, j, i] = entries[e][rows, cols]
        eig = np.linalg.eigvalsh(sym)
        lam_min[rows, cols], lam_max[rows, cols] = eig[:, 0], eig[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        kappa = np.sqrt(np.clip(lam_min, 0.0, None) / lam_max)
    return np.nan_to_num(kappa)


def _sigma_min_ja(f: _PoseFactors, cos, sin):
    """sigma_min(J_a) and the singular flag ``sigma_min <= 1e-9 sigma_max`` at (k, m) angles.

    Eigenvalues mu of J_a^T J_a = J5^T J5 + j6 j6^T solve the secular equation
    ``1 + sum_i c_i^2 / (lambda_i - mu) = 0``, c the coordinates of j6 in the eigenbasis
    of J5^T J5 (eigenvalues lambda, descending, the last 0). The smallest root lies in
    [0, lambda_5]; it is found with the "middle way" rational model (exact pole at 0, the
    pole at lambda_5 fitted to the rest). sigma_max^2, the largest root, lies between
    the Rayleigh quotients ``max(lambda_1 + c_1^2, (c.Lc + |c|^4) / |c|^2)`` and
    ``lambda_1 + |c|^2``; Newton from the lower bound (monotone there) settles the few
    pairs whose flag these bounds leave open.
    """
    c = [cos * f.c_coef[:, i, 0, None] + sin * f.c_coef[:, i, 1, None] + f.c_coef[:, i, 2, None]
         for i in range(6)]
    c2 = [ci * ci for ci in c]
    lam = [f.lam[:, i, None] for i in range(6)]
    t = _smallest_secular_roots(np.stack(c2), f.lam)
    smin = np.sqrt(np.clip(t, 0.0, None))
    c_norm2 = sum(c2)
    upper = lam[0] + c_norm2
    with np.errstate(invalid="ignore", divide="ignore"):
        lower = np.maximum(lam[0] + c2[0],
                           sum(li * ci for li, ci in zip(lam, c2)) / c_norm2 + c_norm2)
    limit2 = (smin / SINGULAR_RATIO) ** 2
    singular = limit2 <= lower
    open_ = ~singular & (limit2 < upper)
    if open_.any():
        rows, cols = np.nonzero(open_)
        sub_c2 = [ci[rows, cols] for ci in c2]
        e = [lam[0][rows, 0] - li[rows, 0] for li in lam]
        tm = np.maximum(lower[rows, cols] - lam[0][rows, 0], 1e-300)
        with np.errstate(invalid="ignore", divide="ignore"):
            for _ in range(30):
                terms = [ci / (ei + tm) for ci, ei in zip(sub_c2, e)]
                fval = 1.0 - sum(terms)
                fder = sum(term / (ei + tm) for term, ei in zip(terms, e))
                tm = tm - fval / fder
        singular[rows, cols] = limit2[rows, cols] <= lam[0][rows, 0] + tm
    return smin, singular


# error_model="numpy": a root at the pole lam_4 (c_4 = 0) divides by zero; that step then
# gives NaN and stops the iteration at t = lam_4, the right answer, instead of raising
@njit(cache=True, nogil=True, error_model="numpy")
def _smallest_secular_roots(c2, lam):
    """Smallest root t in [0, lam_4] of ``1 - c_5^2 / t + sum_{i<5} c_i^2 / (lam_i - t) = 0``
    for every pair: c2 (6, k, m) squared coordinates, lam (k, 6) eigenvalues (descending,
    lam_5 = 0). Each pair iterates the middle-way model from t = 0 until its step is below
    1e-12 t (at most 50 steps)."""
    _, k, m = c2.shape
    out = np.empty((k, m))
    for a in range(k):
        d2 = lam[a, 4]
        for b in range(m):
            c5 = c2[5, a, b]
            t = 0.0
            if c5 > 0.0 and d2 > 0.0:
                for _ in range(50):
                    psi = 0.0
                    dpsi = 0.0
                    for i in range(5):
                        inv = 1.0 / (lam[a, i] - t)
                        term = c2[i, a, b] * inv
                        psi += term
                        dpsi += term * inv
                    gap = d2 - t
                    bw = dpsi * gap * gap
                    a1 = 1.0 + psi - bw / gap
                    bq = a1 * d2 + c5 + bw
                    disc = bq * bq - 4.0 * a1 * c5 * d2
                    t_new = 2.0 * c5 * d2 / (bq + np.sqrt(max(disc, 0.0)))
                    if not np.isfinite(t_new):
                        break
                    t_new = min(max(t_new, 0.0), d2)
                    step = abs(t_new - t)
                    t = t_new
                    if step <= 1e-12 * t:
                        break
            out[a, b] = t
    return out


def _indices_block(geometry: Geometry, poses, alphas, platform=None) -> tuple[np.ndarray, ...]:
    """Indices of one block of poses (det5, smin_t, smin_a, kappa_v, kappa_w, real,
    det_ja); the structured path runs on reachable poses only. ``platform``: the poses'
    :func:`platform_geometry` where already made."""
    platform = platform_geometry(geometry, poses) if platform is None else platform
    n, m = alphas.shape
    det5, smin_t, real = _alpha_free(platform, m)
    out = [np.zeros((n, m)) for _ in range(4)]           # smin_a, kappa_v, kappa_w, det_ja
    if not real.all():
        if real.any():
            sub = _indices_block(geometry, poses[real], alphas[real], platform.take(real))
            for o, values in zip(out, (sub[2], sub[3], sub[4], sub[6])):
                o[real] = values
        return det5, smin_t, out[0], out[1], out[2], real, out[3]
    f = _pose_factors(platform, geometry.r)
    cos, sin = np.cos(alphas), np.sin(alphas)
    s = cos * f.s_coef[:, 0, None] + sin * f.s_coef[:, 1, None] + f.s_coef[:, 2, None]
    gr = f.g_gram
    gq = (cos * (cos * gr[:, 0, None] + 2.0 * (sin * gr[:, 3, None] + gr[:, 4, None]))
          + sin * (sin * gr[:, 1, None] + 2.0 * gr[:, 5, None]) + gr[:, 2, None] + 1.0)
    kv = _kappa(f, 0, cos, sin, s, gq)
    kw = _kappa(f, 1, cos, sin, s, gq)
    smin, singular_ja = _sigma_min_ja(f, cos, sin)
    singular = ~f.rank5[:, None] | singular_ja
    kv[singular] = 0.0
    kw[singular] = 0.0
    return det5, smin_t, smin, kv, kw, real, _det_ja(f, cos, sin)


def dexterity_indices(geometry: Geometry, poses, alphas, *, block: int = 512,
                      threads: int | None = None, platform=None) -> Dexterity:
    """Table 1 indices of ``poses`` (n, 6) at ``alphas`` ((m,) or (n, m), rad), fast.

    Work is split into blocks of ``block`` poses (cache-sized temporaries) spread over
    ``threads`` threads (default: all cores); numpy releases the GIL in its kernels.
    ``platform``: the poses' :func:`platform_geometry` where already made.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6:
        raise ValueError(f"poses must have shape (n, 6), got {poses.shape}")
    n = poses.shape[0]
    grid = as_alpha_grid(alphas, n)
    m = grid.shape[1]
    out = {k: np.empty((n, m)) for k in ("sigma_min_ja", "kappa_v", "kappa_w", "det_ja")}
    real = np.empty(n, dtype=bool)
    det5 = np.empty(n)
    smin_t = np.empty(n)
    per_block = max(1, min(block, (1 << 17) // max(m, 1)))
    starts = range(0, n, per_block)

    def run(start):
        stop = min(start + per_block, n)
        d5, st, sa, kv, kw, rl, dj = _indices_block(geometry, poses[start:stop], grid[start:stop],
                                                    None if platform is None else platform.take(slice(start, stop)))
        det5[start:stop], smin_t[start:stop], real[start:stop] = d5[:, 0], st[:, 0], rl
        out["sigma_min_ja"][start:stop] = sa
        out["kappa_v"][start:stop] = kv
        out["kappa_w"][start:stop] = kw
        out["det_ja"][start:stop] = dj

    workers = threads or os.cpu_count() or 1
    if workers == 1 or len(starts) == 1:
        for start in starts:
            run(start)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(run, starts))
    return Dexterity(np.broadcast_to(det5[:, None], (n, m)),
                     np.broadcast_to(smin_t[:, None], (n, m)),
                     out["sigma_min_ja"], out["kappa_v"], out["kappa_w"], real, out["det_ja"])
