"""Refinement of the DP's knot values by coordinate ascent, off the grid.

The DP's choice sits on grid cells; coordinate ascent on the objective of
:mod:`pmcam.resolve` moves each knot's alpha (at a fixed pose) and, for five-axis input,
its torsion tau, by steps that halve from one grid cell, alternating even and odd knots
(so that each knot's neighbours are fixed while it moves). Only feasible candidates
above the dexterity floor are taken. Angles rad, K knots.
"""

from __future__ import annotations

import numpy as np

from pmcam.resolve.grid import StateSpace
from pmcam.resolve.settings import REFINE_OFFSETS, ResolutionSettings


class KnotFrames:
    """Tool positions (K, 3), zero-torsion rotations (K, 3, 3) and pinned torsions ((K,)
    rad, NaN where free, or None) of K knots."""

    def __init__(self, positions, rotations, pinned):
        self.positions, self.rotations, self.pinned = positions, rotations, pinned

    def __getitem__(self, index) -> "KnotFrames":
        return KnotFrames(self.positions[index], self.rotations[index],
                          None if self.pinned is None else self.pinned[index])


def _candidates(space: StateSpace, knots: KnotFrames, idx, alpha, tau, which, cell, scale):
    """Candidate (alpha, tau) (len(idx), c) around knots idx, moving ``which`` by
    REFINE_OFFSETS * cell * scale, and their dexterity and worst margin, each (len(idx), c)."""
    offsets = np.array(REFINE_OFFSETS)
    c = len(offsets)
    if which == "alpha":
        cand_a = alpha[idx, None] + offsets[None, :] * cell * scale
        cand_t = np.repeat(tau[idx, None], c, axis=1)
        poses = space.path.platform_poses(knots.positions[idx], knots.rotations[idx], tau[idx])
        d, w = space.evaluate(poses, cand_a)
        return cand_a, cand_t, d, w
    cand_t = tau[idx, None] + offsets[None, :] * cell * scale
    if knots.pinned is not None:
        fixed = ~np.isnan(knots.pinned[idx])
        cand_t[fixed] = knots.pinned[idx][fixed, None]
    cand_a = np.repeat(alpha[idx, None], c, axis=1)
    poses = space.path.platform_poses(np.repeat(knots.positions[idx], c, 0),
                                      np.repeat(knots.rotations[idx], c, 0), cand_t.ravel())
    d, w = space.evaluate(poses, cand_a.reshape(-1, 1))
    return cand_a, cand_t, d.reshape(len(idx), c), w.reshape(len(idx), c)


def _subtract_smoothness(obj, idx, alpha, tau, cand_a, cand_t, a, b, five):
    """Subtract from obj (len(idx), c) the first-difference cost of each candidate against
    both neighbours: a, b (K - 1,) the alpha and tau costs lambda / ds (mu lambda / ds) of
    each interval."""
    k = len(alpha)
    for side in (-1, 1):
        nb = idx + side
        ok = (nb >= 0) & (nb < k)
        coef_a = np.zeros(len(idx))
        coef_b = np.zeros(len(idx))
        step_index = np.where(side < 0, nb, idx)[ok]
        coef_a[ok] = a[step_index]
        coef_b[ok] = b[step_index]
        na = np.where(ok, alpha[np.clip(nb, 0, k - 1)], 0.0)
        nt = np.where(ok, tau[np.clip(nb, 0, k - 1)], 0.0)
        obj -= coef_a[:, None] * (cand_a - na[:, None]) ** 2
        if five:
            obj -= coef_b[:, None] * (cand_t - nt[:, None]) ** 2


def refine(space: StateSpace, settings: ResolutionSettings, knots: KnotFrames, alpha, tau,
           weights, ds, floor=0.0):
    """Coordinate ascent on the knot values alpha, tau (K,), rad (module docstring);
    weights (K,) the trapezoid weights, ds (K - 1,) the knot intervals. Returns the
    refined alpha and tau (updated in place)."""
    k = len(alpha)
    if k == 0:
        return alpha, tau
    a = settings.lam(space.machine.geometry.r) / np.maximum(ds, 1e-300)
    b = a * settings.torsion_weight
    cells = {"alpha": np.radians(settings.alpha_step_deg), "tau": np.radians(settings.torsion_step_deg)}
    five = space.path.five_axis
    for r in range(settings.refine_rounds):
        scale = 0.5 ** r
        for parity in (0, 1):
            idx = np.arange(parity, k, 2)
            # alpha at a fixed pose (five angles, one pose a knot: cheap), then tau
            for which in (("alpha", "tau") if five else ("alpha",)):
                cand_a, cand_t, d, w = _candidates(space, knots, idx, alpha, tau, which, cells[which], scale)
                obj = weights[idx, None] * d
                _subtract_smoothness(obj, idx, alpha, tau, cand_a, cand_t, a, b, five)
                obj = np.where((w >= 0) & (d >= floor), obj, -np.inf)
                best = np.argmax(obj, axis=1)
                take = np.isfinite(obj[np.arange(len(idx)), best])
                alpha[idx[take]] = cand_a[take, best[take]]
                tau[idx[take]] = cand_t[take, best[take]]
    return alpha, tau
