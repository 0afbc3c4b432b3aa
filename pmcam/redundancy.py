"""Choosing the centre-limb angle alpha (and, for five-axis input, the tool torsion tau)
along a whole toolpath.

Objective (per cutting segment; a rapid row starts a new segment, since a positioning
move may change alpha and tau freely):

    maximise  integral(dex) ds  -  lambda * integral((d alpha/ds)^2 + mu (d tau/ds)^2) ds

subject to every constraint of :mod:`pmcam.constraints` at every sample. ``dex`` is the
chosen dexterity measure (default min(kappa_v, kappa_w)).

Path parameter: ``ds^2 = |dp|^2 + (l dtheta)^2``, p the TCP (workpiece frame, machine
length unit), dtheta the turn of the tool frame (rad) and ``l`` = the platform radius r,
so pure reorientations have length too. ``lambda = smoothness * r^2`` (length^2), which
keeps the trade-off the same on a machine of another size.

Discretisation, chosen so that resampling the same path does not change the answer:
knots uniform in s (spacing ``knot_spacing``, default r / 20), poses interpolated there
(positions linearly, orientations along the geodesic); alpha on a grid of
``alpha_step_deg`` over the full circle (it wraps), tau on a grid of ``torsion_step_deg``
over the full circle, pruned to the tilt and torsion limits. The integrals become the
trapezoid rule and ``sum (delta alpha)^2 / delta s``. A dexterity floor keeps the worst
spot good: every knot keeps ``dex >= dexterity_floor * D``, D the best minimum that any
continuous path through feasible states keeps along the segment (a max-min DP with the
same transitions), which a plain integral would trade for a higher mean. Dynamic programming finds the global
optimum over that grid exactly, with transitions of at most ``max_cells_per_knot`` cells of
alpha and of tau between knots, and only through a contiguous run of feasible cells (a
continuous choice must pass through feasible states; a jump between disconnected
feasible sets would leave the workspace between knots), separably in alpha then tau;
coordinate ascent on the knots then refines it continuously, and a smoothing of the
knot values (a third-derivative penalty over ``smoothing_length``, held back wherever it
would leave the workspace; :func:`smooth_knots`) rounds the corners that a first-
difference objective leaves, since the centre-limb sliders' jerk along the path follows
alpha''' (a segment whose smoothed choice fails where no repair mends it is solved
again unsmoothed). Between knots alpha and tau
follow a clamped cubic B-spline of the knot values (C2, no overshoot; see
:func:`knot_curves`); that curve is evaluated at every sample and every knot-interval
midpoint and
verified there; an interval that fails is bisected (a new knot at its midpoint, a
position that does not depend on the sampling) and the segment is solved again.

Long segments: the state grids are evaluated ``chunk_knots`` knots at a time, their
scores kept as float32 (in memory up to one chunk, else in a temporary memory-mapped
file), and both DPs run over the chunks in turn; the DP keeps its value at each chunk's
start and recomputes each chunk's choices from there on the way back. Only per-knot
summaries (:class:`KnotSummary`) outlive a chunk. The arithmetic is that of one pass
over all knots, so the choice does not depend on the chunking.

Angles are rad inside, degrees in reports. Shapes: n samples, K knots, p torsion values,
m alpha values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from . import store
from .constraints import (alpha_free_values, evaluate_constraints, normalised_free,
                          worst_free_margin)
from .dexterity import DEXTERITY_MEASURES
from .frames import axis_to_tilt_azimuth, transforms_to_poses, wrap_angle, zyz_to_matrix
from .kinematics import inverse_kinematics
from .machine import Machine
from .toolpath import Toolpath

OBJECTIVES = DEXTERITY_MEASURES


@dataclass(frozen=True)
class ResolutionSettings:
    """How the redundancy is resolved. Angles in degrees, lengths in the machine unit."""
    objective: str = "min_kappa"
    smoothness: float = 1.0          # lambda / r^2
    torsion_weight: float = 1.0      # mu
    alpha_step_deg: float = 5.0
    torsion_step_deg: float = 5.0
    knot_spacing: float | None = None   # default r / 20
    max_knots: int = 200_000         # per segment; the spacing grows beyond that
    chunk_knots: int = 4096          # knots whose state grids are in memory at once
    dexterity_floor: float = 0.9     # of the best achievable minimum along each segment
    max_cells_per_knot: int = 4      # grid cells alpha (and tau) may move between knots
    refine_rounds: int = 4
    repair_rounds: int = 8
    smoothing_length: float = 0.6    # / r: shapes of alpha and tau shorter than this are smoothed

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (choose from {', '.join(OBJECTIVES)})")
        if not 0 <= self.dexterity_floor <= 1:
            raise ValueError(f"dexterity_floor must be in [0, 1], got {self.dexterity_floor}")
        for name in ("smoothness", "torsion_weight"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("alpha_step_deg", "torsion_step_deg"):
            step = getattr(self, name)
            if not 0 < step <= 90 or abs(360 / step - round(360 / step)) > 1e-9:
                raise ValueError(f"{name} must divide 360 and be at most 90, got {step}")


# --- poses along the path ------------------------------------------------------------

class PathPoses:
    """Platform poses of a toolpath for any tool torsion, at samples or interpolated knots.

    ``rotations`` (n, 3, 3) are the tool frames in the workpiece frame: as given for
    six-axis input, untwisted (torsion 0) for five-axis input, whose torsion is then a
    free parameter tau (``pinned`` (n,) holds the file's torsion column, NaN where free).
    """

    def __init__(self, machine: Machine, toolpath: Toolpath):
        self.machine = machine
        self.five_axis = toolpath.five_axis
        self.positions = toolpath.positions
        n = len(toolpath)
        if self.five_axis:
            self.rotations = store.computed((n, 3, 3), lambda a, b: untwisted_frames(toolpath.axes[a:b]))
        else:
            e = toolpath.euler
            self.rotations = store.computed((n, 3, 3), lambda a, b: zyz_to_matrix(e[a:b, 0], e[a:b, 1], e[a:b, 2]))
        self.pinned = None
        if self.five_axis:
            self.pinned = (toolpath.torsion if toolpath.torsion is not None else store.full(n, np.nan))

    def arc_length(self) -> np.ndarray:
        """(n,) cumulative path parameter s along the samples (it does not restart at rapids)."""
        n = len(self.positions)
        s = store.empty(n)
        s[0] = 0.0
        for a, b in store.chunks(0, n - 1):
            # the steps from rows a..b-1 to a+1..b, summed on from s[a] in order
            ds = self._steps(self.positions[a:b + 1], self.rotations[a:b + 1])
            s[a + 1:b + 1] = np.cumsum(np.concatenate([[s[a]], ds]))[1:]
        return s

    def _steps(self, positions, rotations):
        dp = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        if self.five_axis:     # the turn of the tool axis: torsion is the planner's, not the path's
            za, zb = rotations[:-1, :, 2], rotations[1:, :, 2]
            turn = np.arctan2(np.linalg.norm(np.cross(za, zb), axis=1), np.einsum("ni,ni->n", za, zb))
        else:
            rel = np.einsum("nji,njk->nik", rotations[:-1], rotations[1:])
            turn = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
        return np.hypot(dp, self.machine.geometry.r * turn)

    def interpolate(self, s_samples: np.ndarray, s_query: np.ndarray, lo: int, hi: int):
        """Tool positions (k, 3) and rotations (k, 3, 3) at path parameters ``s_query``
        within samples lo..hi-1 (positions linearly, rotations along the geodesic)."""
        if hi - lo == 1:
            return self.positions[lo:hi].repeat(len(s_query), 0), self.rotations[lo:hi].repeat(len(s_query), 0)
        idx, t = bracket(s_samples[lo:hi], s_query)
        a, b = lo + idx, lo + idx + 1
        pos = self.positions[a] + t[:, None] * (self.positions[b] - self.positions[a])
        if self.five_axis:
            rot = _geodesic_axes_frames(self.rotations[a], self.rotations[b], t)
        else:
            ra, rb = Rotation.from_matrix(self.rotations[a]), Rotation.from_matrix(self.rotations[b])
            rot = (ra * Rotation.from_rotvec((ra.inv() * rb).as_rotvec() * t[:, None])).as_matrix()
        return pos, rot

    def platform_poses(self, positions, rotations, tau) -> np.ndarray:
        """Platform poses (k, 6) for tool positions (k, 3), zero-torsion tool rotations
        (k, 3, 3) and tool torsion tau ((k,) rad; five-axis only)."""
        tool = np.zeros((len(positions), 4, 4))
        if self.five_axis:
            c, s = np.cos(tau), np.sin(tau)
            rz = np.zeros((len(positions), 3, 3))
            rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
            tool[:, :3, :3] = rotations @ rz
        else:
            tool[:, :3, :3] = rotations
        tool[:, :3, 3] = positions
        tool[:, 3, 3] = 1.0
        return transforms_to_poses(self.machine.tool_poses_to_platform(tool))


def bracket(s, query):
    """For path parameters ``query`` (k,) along non-decreasing samples s (n,): the index
    j (k,) of the sample interval each falls in (0 <= j <= n - 2; 0 when n < 2) and the
    share t (k,) of the way through it, clipped to 0..1 (0 on an empty interval)."""
    j = np.clip(np.searchsorted(s, query, side="right") - 1, 0, max(len(s) - 2, 0))
    if len(s) < 2:
        return j, np.zeros(len(query))
    span = s[j + 1] - s[j]
    return j, np.clip(np.where(span > 0, (query - s[j]) / np.where(span > 0, span, 1.0), 0.0), 0.0, 1.0)


def _geodesic_axes_frames(ra, rb, t):
    """Untwisted tool frames whose axes follow the great circle from ra[:, :, 2] to rb[:, :, 2]."""
    za, zb = ra[:, :, 2], rb[:, :, 2]
    cos_w = np.clip(np.einsum("ni,ni->n", za, zb), -1.0, 1.0)
    omega = np.arccos(cos_w)
    sin_w = np.sin(omega)
    small = sin_w < 1e-12
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / np.where(small, 1.0, sin_w))
    wb = np.where(small, t, np.sin(t * omega) / np.where(small, 1.0, sin_w))
    axis = wa[:, None] * za + wb[:, None] * zb
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    return untwisted_frames(axis)


def untwisted_frames(axes):
    """Tool frames Rz(phi) Ry(theta) Rz(-phi) (torsion 0) of unit axes (k, 3)."""
    theta, phi = axis_to_tilt_azimuth(axes)
    return zyz_to_matrix(phi, theta, -phi)


# --- scores on the grid ----------------------------------------------------------------

def worst_of_free(machine: Machine, poses: np.ndarray, chunk: int = 65536) -> np.ndarray:
    """(N,) worst normalised margin of the alpha-free constraints of poses (N, 6)."""
    out = np.empty(poses.shape[0])
    for a in range(0, poses.shape[0], chunk):
        out[a:a + chunk] = worst_free_margin(
            normalised_free(machine, alpha_free_values(machine, poses[a:a + chunk])))
    return out


def evaluate_states(machine: Machine, poses: np.ndarray, alphas, objective: str,
                    chunk: int = 4096):
    """Dexterity and worst normalised margin of poses (N, 6) at alphas ((m,) or (N, m)).
    Returns ``dex`` and ``worst``, each (N, m)."""
    n = poses.shape[0]
    alphas = np.asarray(alphas, dtype=float)
    m = alphas.shape[-1]
    dex = np.empty((n, m))
    worst = np.empty((n, m))
    step = max(1, chunk * 72 // max(m, 1))
    for a in range(0, n, step):
        b = min(a + step, n)
        grid = alphas if alphas.ndim == 1 else alphas[a:b]
        result = evaluate_constraints(machine, poses[a:b], grid)
        dex[a:b] = result.dexterity.measure(objective)
        worst[a:b] = result.worst
    return dex, worst


@dataclass
class StateGrid:
    """Scores of K knots on the (p torsion, m alpha) grid.

    score : (K, p, m) dexterity where every constraint holds, -inf elsewhere.
    worst : (K, p, m) worst normalised margin. dex : (K, p, m) dexterity regardless
    (NaN where the tilt or torsion limit ruled the state out before evaluation).
    """
    alphas: np.ndarray
    taus: np.ndarray
    score: np.ndarray
    worst: np.ndarray
    dex: np.ndarray
    circular_tau: bool = True     # False: taus is an arc of the circle (its ends do not meet)


class Resolver:
    """Resolves the redundancy along one toolpath (see the module docstring)."""

    def __init__(self, machine: Machine, toolpath: Toolpath, settings: ResolutionSettings):
        self.machine = machine
        self.toolpath = toolpath
        self.settings = settings
        self.path = PathPoses(machine, toolpath)
        self.s = self.path.arc_length()
        self.alphas = np.radians(np.arange(-180.0, 180.0, settings.alpha_step_deg))
        if toolpath.five_axis:
            self.taus = np.radians(np.arange(-180.0, 180.0, settings.torsion_step_deg))
        else:
            self.taus = np.zeros(1)
        r = machine.geometry.r
        self.lam = settings.smoothness * r * r
        self.spacing = settings.knot_spacing or r / 20.0

    # segments: a rapid row starts a new one
    def segments(self) -> list[tuple[int, int]]:
        starts = np.flatnonzero(self.toolpath.rapid)
        bounds = sorted(set([0, *starts.tolist(), len(self.toolpath)]))
        return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]

    def knots(self, lo: int, hi: int, extra=()) -> np.ndarray:
        s0, s1 = self.s[lo], self.s[hi - 1]
        length = s1 - s0
        if length <= 0:
            return np.array([s0])
        count = min(self.settings.max_knots, int(math.ceil(length / self.spacing))) + 1
        knots = np.linspace(s0, s1, count)
        if len(extra):
            knots = np.unique(np.concatenate([knots, extra]))
        return knots

    def _limited_poses(self, positions, rotations, pinned, taus):
        """Platform poses (K, len(taus), 6) at every torsion of ``taus`` (the file's where
        pinned) and which of them keep the tilt and torsion limits (K, len(taus))."""
        k = len(positions)
        poses = np.stack([self.path.platform_poses(positions, rotations, np.full(k, t))
                          for t in taus], axis=1)
        if pinned is not None:
            fixed = ~np.isnan(pinned)
            if fixed.any():
                poses[fixed] = self.path.platform_poses(positions[fixed], rotations[fixed],
                                                        pinned[fixed])[:, None, :]
        tilt_ok = poses[..., 4] <= self.machine.tilt_max + 1e-12
        tors_ok = np.abs(wrap_angle(poses[..., 3] + poses[..., 5])) <= self.machine.torsion_max + 1e-12
        return poses, tilt_ok & tors_ok

    def tau_arc(self, positions, rotations, pinned=None):
        """The torsion grid cells (an arc of the circle) that some knot may use within the
        tilt and torsion limits, whether the arc is the whole circle, and whether any
        state at all keeps those limits."""
        used = np.zeros(len(self.taus), dtype=bool)
        for a, b in store.chunks(0, len(positions)):
            used |= self._limited_poses(positions[a:b], rotations[a:b],
                                        None if pinned is None else pinned[a:b], self.taus)[1].any(axis=0)
        some = bool(used.any())
        if not some:
            used[len(self.taus) // 2] = True      # evaluate something, so reports have values
        arc, circular = _used_arc(used)
        return arc, circular, some

    def grid(self, positions, rotations, pinned=None, arc=None) -> StateGrid:
        """Evaluate knots (K) on the state grid. States outside the tilt or torsion limit
        are ruled out first, then those failing an alpha-free constraint (no dexterity work
        for them: a misplaced part costs little); only the rest are evaluated in full.
        ``arc``: (cells, circular, some) of :meth:`tau_arc` for a longer run these knots
        belong to (by default these knots' own)."""
        k = len(positions)
        m = len(self.alphas)
        cells, circular, some = arc if arc is not None else self.tau_arc(positions, rotations, pinned)
        taus = self.taus[cells]
        poses, keep = self._limited_poses(positions, rotations, pinned, taus)
        p = len(cells)
        if not some:
            keep[:] = True                       # (the one cell of tau_arc's fallback)
        kk, jj = np.nonzero(keep)
        free_worst = np.full((k, p), -np.inf)
        free_worst[kk, jj] = worst_of_free(self.machine, poses[kk, jj])
        worst = np.repeat(free_worst[:, :, None], m, axis=2).astype(np.float32)
        dex = np.full((k, p, m), np.nan, dtype=np.float32)   # NaN: not evaluated
        full = free_worst >= 0
        # a knot with nothing to evaluate in full reports its nearest states (per knot, so
        # that the grid of a knot does not depend on the others it is evaluated with)
        none = ~full.any(axis=1) & keep.any(axis=1)
        if none.any():
            nearest = np.where(keep, free_worst, -np.inf)[none]
            full[none] = keep[none] & (nearest == nearest.max(axis=1, keepdims=True))
        kk, jj = np.nonzero(full)
        d, w = evaluate_states(self.machine, poses[kk, jj], self.alphas, self.settings.objective)
        dex[kk, jj] = d
        worst[kk, jj] = w
        score = np.where(worst >= 0, np.nan_to_num(dex, nan=0.0), -np.inf).astype(np.float64)
        return StateGrid(self.alphas, taus, score, worst, dex, circular)

    def refine(self, positions, rotations, pinned, alpha, tau, weights, ds, floor=0.0):
        """Coordinate ascent on the knot values, alternating even and odd knots and, for
        five-axis input, alpha (at a fixed pose) and tau, with a step halving from one grid
        cell; only feasible candidates above the dexterity floor are taken."""
        k = len(alpha)
        if k == 0:
            return alpha, tau
        a = self.lam / np.maximum(ds, 1e-300)
        b = a * self.settings.torsion_weight
        da = np.radians(self.settings.alpha_step_deg)
        dt = np.radians(self.settings.torsion_step_deg)
        offsets = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
        five = len(self.taus) > 1
        for r in range(self.settings.refine_rounds):
            scale = 0.5 ** r
            for parity in (0, 1):
                idx = np.arange(parity, k, 2)
                # alpha at a fixed pose (five angles, one pose a knot: cheap), then tau
                for which in (("alpha", "tau") if five else ("alpha",)):
                    if which == "alpha":
                        cand_a = alpha[idx, None] + offsets[None, :] * da * scale
                        cand_t = np.repeat(tau[idx, None], len(offsets), axis=1)
                        poses = self.path.platform_poses(positions[idx], rotations[idx],
                                                         tau[idx] if five else None)
                        d, w = evaluate_states(self.machine, poses, cand_a, self.settings.objective)
                    else:
                        cand_t = tau[idx, None] + offsets[None, :] * dt * scale
                        if pinned is not None:
                            fixed = ~np.isnan(pinned[idx])
                            cand_t[fixed] = pinned[idx][fixed, None]
                        cand_a = np.repeat(alpha[idx, None], len(offsets), axis=1)
                        c = len(offsets)
                        poses = self.path.platform_poses(np.repeat(positions[idx], c, 0),
                                                         np.repeat(rotations[idx], c, 0), cand_t.ravel())
                        d, w = evaluate_states(self.machine, poses, cand_a.reshape(-1, 1), self.settings.objective)
                        d, w = d.reshape(len(idx), c), w.reshape(len(idx), c)
                    obj = weights[idx, None] * d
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
                    obj = np.where((w >= 0) & (d >= floor), obj, -np.inf)
                    best = np.argmax(obj, axis=1)
                    take = np.isfinite(obj[np.arange(len(idx)), best])
                    alpha[idx[take]] = cand_a[take, best[take]]
                    tau[idx[take]] = cand_t[take, best[take]]
        return alpha, tau


def _used_arc(used: np.ndarray):
    """Indices of the shortest arc of a circular grid that covers every used cell, and
    whether it is the whole circle (then adjacency wraps)."""
    p = len(used)
    if used.all() or p == 1:
        return np.arange(p), p > 1
    free = ~used
    # the longest run of unused cells (circularly) is what the arc leaves out
    doubled = np.concatenate([free, free])
    best_len, best_end, run = 0, 0, 0
    for i, f in enumerate(doubled):
        run = run + 1 if f else 0
        if run > best_len:
            best_len, best_end = run, i
    best_len = min(best_len, p)
    start = (best_end + 1) % p
    return (start + np.arange(p - best_len)) % p, False


def _trapezoid_weights(ds):
    if len(ds) == 0:
        return np.ones(1)
    w = np.zeros(len(ds) + 1)
    w[:-1] += ds / 2
    w[1:] += ds / 2
    return w


# --- dynamic programming (numba: the loops are sequential along the path) --------------

@njit(cache=True)
def _window_max_circular(f, through, c, width, out, arg, circular=True):
    """out[x] = max of f[y] - c d(x, y)^2 over cells y reached from x through a contiguous
    run of ``through`` cells (feasible at one knot or the next), at most ``width`` cells
    away, on a circle of len(f) cells; arg[x] the maximising cell (-1 where none)."""
    m = f.size
    w = min(width, m // 2) if circular else width
    for x in range(m):
        best = -np.inf
        bi = -1
        for direction in (1, -1):
            for d in range(0, w + 1):
                y = x + direction * d
                if circular:
                    y = y % m
                elif y < 0 or y >= m:
                    break
                if not through[y]:
                    break
                if f[y] == -np.inf:
                    continue
                v = f[y] - c * d * d
                if v > best:
                    best = v
                    bi = y
        out[x] = best
        arg[x] = bi


@njit(cache=True)
def _bottleneck_pass(score, passable, wa, wt, circular_t, value):
    """Rows 1.. of the max-min DP that gives the dexterity floor's reference (the best
    achievable minimum of score along a path obeying the transitions of :func:`_dp`),
    from ``value`` (p, m), the best minimum reaching each state of row 0, updated in
    place to that of the last row (so that a long run of knots can be processed a chunk
    at a time)."""
    kn, p, m = score.shape
    nxt = np.empty((p, m))
    for k in range(1, kn):
        for j in range(p):
            for i in range(m):
                if score[k, j, i] == -np.inf:
                    nxt[j, i] = -np.inf
                    continue
                best = -np.inf
                reach = min(wt[k - 1], p // 2) if circular_t else wt[k - 1]
                for dj in range(-reach, reach + 1):
                    jj = j + dj
                    if circular_t:
                        jj = jj % p
                    elif jj < 0 or jj >= p:
                        continue
                    if not (passable[k - 1, jj, i] or passable[k, jj, i]):
                        continue
                    for direction in (1, -1):
                        for d in range(0, min(wa[k - 1], m // 2) + 1):
                            ii = (i + direction * d) % m
                            if not (passable[k - 1, jj, ii] or passable[k, jj, ii]):
                                break
                            if value[jj, ii] > best:
                                best = value[jj, ii]
                nxt[j, i] = min(best, score[k, j, i])
        value[:, :] = nxt


@njit(cache=True)
def _dp_pass(score, passable, weights, ca, cb, wa, wt, circular_t, value, arg_a, arg_t):
    """Rows 1.. of the DP of :func:`_dp`: ``value`` (p, m), the best objective reaching
    each state of row 0, is updated in place to that of the last row, and arg_a, arg_t
    (kn, p, m) receive each row's best predecessor (alpha index, then torsion index).
    A long run of knots can so be processed a chunk at a time, from checkpoints."""
    kn, p, m = score.shape
    mid = np.empty((p, m))
    col_in = np.empty(p)
    col_out = np.empty(p)
    col_arg = np.empty(p, dtype=np.int64)
    row_out = np.empty(m)
    row_arg = np.empty(m, dtype=np.int64)
    row_through = np.empty(m, dtype=np.bool_)
    col_through = np.empty(p, dtype=np.bool_)
    for k in range(1, kn):
        for j in range(p):
            for i in range(m):
                row_through[i] = passable[k - 1, j, i] or passable[k, j, i]
            _window_max_circular(value[j], row_through, ca[k - 1], wa[k - 1], row_out, row_arg)
            for i in range(m):
                mid[j, i] = row_out[i]
                arg_a[k, j, i] = row_arg[i]
        for i in range(m):
            if p > 1:
                for j in range(p):
                    col_in[j] = mid[j, i]
                    col_through[j] = passable[k - 1, j, i] or passable[k, j, i]
                _window_max_circular(col_in, col_through, cb[k - 1], wt[k - 1], col_out, col_arg, circular_t)
            else:
                col_out[0] = mid[0, i]
                col_arg[0] = 0
            for j in range(p):
                arg_t[k, j, i] = col_arg[j]
                sc = score[k, j, i]
                if sc > -np.inf and col_out[j] > -np.inf:
                    value[j, i] = col_out[j] + weights[k] * sc
                else:
                    value[j, i] = -np.inf


@njit(cache=True)
def _dp_backtrack(arg_a, arg_t, bj, bi):
    """Alpha and torsion indices (kn,) of the rows of a :func:`_dp_pass`, ending at
    state (torsion bj, alpha bi) in its last row."""
    kn = arg_a.shape[0]
    ia = np.zeros(kn, dtype=np.int64)
    it = np.zeros(kn, dtype=np.int64)
    ia[kn - 1], it[kn - 1] = bi, bj
    for k in range(kn - 1, 0, -1):
        jt = arg_t[k, bj, bi]
        ii = arg_a[k, jt, bi]
        bj, bi = jt, ii
        ia[k - 1], it[k - 1] = bi, bj
    return ia, it


def _dp_start(score0, weight0):
    """The DP's value at its first row: weighted scores, -inf where a knot may not sit."""
    return np.where(score0 > -np.inf, weight0 * score0, -np.inf).astype(np.float64)


def _best_state(value):
    """(found, torsion index, alpha index) of the first largest value (row-major)."""
    flat = int(np.argmax(value))
    if not value.flat[flat] > -np.inf:
        return False, 0, 0
    return True, flat // value.shape[1], flat % value.shape[1]


def _dp(score, passable, weights, ca, cb, wa, wt, circular_t=True):
    """Maximise sum_k w_k score[k, j_k, i_k] - ca[k] d(i_k, i_k+1)^2 - cb[k] d(j_k, j_k+1)^2
    over (torsion j, alpha i) grids, both circular, with |d(i)| <= wa[k], |d(j)| <= wt[k]
    cells per step, moving only through ``passable`` cells (feasible at one of the two
    knots). score (K, p, m) with -inf where a knot may not sit. Returns the alpha and
    torsion index of every knot, and whether a path exists."""
    kn, p, m = score.shape
    value = _dp_start(score[0], weights[0])
    arg_a = np.empty((kn, p, m), dtype=np.int32)
    arg_t = np.empty((kn, p, m), dtype=np.int32)
    _dp_pass(score, passable, weights, ca, cb, wa, wt, circular_t, value, arg_a, arg_t)
    found, bj, bi = _best_state(value)
    if not found:
        return np.zeros(kn, dtype=np.int64), np.zeros(kn, dtype=np.int64), False
    ia, it = _dp_backtrack(arg_a, arg_t, bj, bi)
    return ia, it, True


# --- whole-path resolution -------------------------------------------------------------

@dataclass
class RowReport:
    """The best choice for one toolpath row: feasible where some state satisfies all."""
    row: int            # 0-based sample index
    feasible: bool
    alpha: float        # rad
    tau: float          # rad, tool torsion (0 for six-axis input)
    kappa_v: float
    kappa_w: float
    violations: list


@dataclass
class SegmentKnots:
    """Knots of one cutting segment (samples lo..hi-1) with the grid summary for maps."""
    lo: int
    hi: int
    s: np.ndarray            # (K,)
    alpha: np.ndarray        # (K,) chosen, rad (unwrapped)
    tau: np.ndarray          # (K,) chosen, rad
    best_over_tau: np.ndarray   # (K, m) best feasible dexterity at each alpha, NaN infeasible
    summary: "KnotSummary"
    positions: np.ndarray
    rotations: np.ndarray
    pinned: np.ndarray | None


@dataclass
class Resolution:
    """The chosen alpha and tau at every sample, with what it achieved.

    Per sample (n,): s, alpha, tau (rad), poses (n, 6) platform poses, actuators (n, 7),
    kappa_v, kappa_w, sigma_min_ja, dex (the objective's measure), worst margin, feasible.
    """
    settings: ResolutionSettings
    alphas_grid: np.ndarray
    s: np.ndarray
    alpha: np.ndarray
    tau: np.ndarray
    poses: np.ndarray
    actuators: np.ndarray
    kappa_v: np.ndarray
    kappa_w: np.ndarray
    sigma_min_ja: np.ndarray
    dex: np.ndarray
    worst: np.ndarray
    segments: list
    infeasible: list                   # RowReport for rows no choice (or no smooth choice) fixes
    singular_crossings: list           # (first row, last row) where dexterity is 0 for every choice
    comparison: dict = field(default_factory=dict)
    resolver: "Resolver | None" = field(default=None, repr=False)   # its path poses, for later stages

    @property
    def feasible(self) -> np.ndarray:
        return self.worst >= 0

    @property
    def ok(self) -> bool:
        return all(bool((self.worst[a:b] >= 0).all()) for a, b in store.chunks(0, len(self.worst)))


def resolve(machine: Machine, toolpath: Toolpath, settings: ResolutionSettings | None = None,
            *, compare: bool = True, alpha_ends: tuple[float, float] | None = None,
            progress=None) -> Resolution:
    """Choose alpha (and tau) along ``toolpath`` on ``machine`` (module docstring).
    ``alpha_ends`` pins alpha (rad) at the first and last row of a one-segment path
    (positioning moves must join the configurations before and after them).
    ``progress(fraction)`` hears how far the work is, after each chunk of samples
    evaluated: a segment's k-th pass over its samples (k = 0, 1, ...; repairs pass
    again, how often is not known ahead) covers the share 2^-(k+1) of it, and the last
    pass over every sample the last 15 %."""
    settings = settings or ResolutionSettings()
    res = Resolver(machine, toolpath, settings)
    n = len(toolpath)
    hear = progress or (lambda fraction: None)

    def passing(lo, hi, k):
        return lambda row: hear(0.85 * (lo + (hi - lo) * (1 - 0.5 ** k + 0.5 ** (k + 1) * (row - lo)
                                                              / max(hi - lo, 1))) / n)
    alpha, tau = store.empty(n), store.empty(n)
    segments = []
    # torsion side of the previous segment (five-axis input); a plan starts at rest
    sign = float(np.sign(wrap_angle(machine.rest_pose[3] + machine.rest_pose[5])))
    for lo, hi in res.segments():
        extra = np.zeros(0)
        passes = 0
        for round_ in range(settings.repair_rounds + 1):
            # the smoothed knots and, should they fail somewhere, the DP's own
            candidates = []
            for seg in _solve_segment(res, lo, hi, extra, alpha_ends, sign):
                a_s, t_s = _to_samples(res, seg)
                bad = _failing_samples(res, lo, hi, a_s, t_s, passing(lo, hi, passes))
                passes += 1
                bad_mid = _failing_midpoints(res, seg)
                candidates.append((bad.size + bad_mid.size, seg, a_s, t_s, bad, bad_mid))
                if candidates[-1][0] == 0:
                    break
            # Repairs bisect the knot intervals that fail (those of the DP's own choice), at
            # the interval midpoints (which do not depend on how the path is sampled) or
            # around a failing sample.
            failures, seg, a_s, t_s, bad, bad_mid = candidates[-1]
            around = np.searchsorted(seg.s, res.s[lo + bad], side="right") - 1
            around = around[(around >= 0) & (around < len(seg.s) - 1)]
            split = np.union1d(bad_mid, around)
            hopeless = not seg.summary.feasible.all()
            if split.size == 0 or hopeless or round_ == settings.repair_rounds:
                break
            extra = np.unique(np.concatenate([extra, (seg.s[split] + seg.s[split + 1]) / 2]))
        # the candidate that fails least, the smoothed one on a tie
        failures, seg, a_s, t_s, bad, bad_mid = min(candidates, key=lambda c: c[0])
        for a, b in store.chunks(lo, hi):
            alpha[a:b], tau[a:b] = a_s[a - lo:b - lo], t_s[a - lo:b - lo]
        segments.append(seg)
        if toolpath.five_axis:
            sign = float(np.sign(wrap_angle(t_s[-1])))
        del candidates, a_s, t_s
        store.release()
    # Every sample at its chosen state, a chunk at a time.
    poses, actuators = store.empty((n, 6)), store.empty((n, 7))
    per_sample = {k: store.empty(n) for k in ("kappa_v", "kappa_w", "sigma_min_ja", "dex", "worst")}
    failing = []
    for a, b in store.chunks(0, n):
        poses[a:b] = _sample_poses(res, a, b, tau[a:b])
        result = evaluate_constraints(machine, poses[a:b], alpha[a:b, None])
        d = result.dexterity
        per_sample["kappa_v"][a:b], per_sample["kappa_w"][a:b] = d.kappa_v[:, 0], d.kappa_w[:, 0]
        per_sample["sigma_min_ja"][a:b] = d.sigma_min_ja[:, 0]
        per_sample["dex"][a:b] = d.measure(settings.objective)[:, 0]
        per_sample["worst"][a:b] = result.worst[:, 0]
        failing.append(a + np.flatnonzero(result.worst[:, 0] < 0))
        actuators[a:b] = inverse_kinematics(machine.geometry, poses[a:b], alpha[a:b, None]).actuators[:, 0]
        hear(0.85 + 0.15 * b / n)
    failing = np.concatenate(failing) if failing else np.zeros(0, dtype=int)
    infeasible = search_rows(res, failing) if failing.size else []
    resolution = Resolution(
        settings, res.alphas, res.s, alpha, tau, poses, actuators,
        per_sample["kappa_v"], per_sample["kappa_w"], per_sample["sigma_min_ja"], per_sample["dex"],
        per_sample["worst"], segments, infeasible, _singular_crossings(res, segments), resolver=res)
    if compare:
        resolution.comparison = compare_baselines(res, segments)
    return resolution


def _interp_pinned(res: Resolver, lo, hi, s_knots):
    if res.path.pinned is None:
        return None
    pins = res.path.pinned[lo:hi]
    if all(np.isnan(pins[a:b]).all() for a, b in store.chunks(0, hi - lo)):
        return np.full(len(s_knots), np.nan)
    idx, t = bracket(res.s[lo:hi], s_knots)
    nxt = np.minimum(idx + 1, hi - lo - 1)
    return pins[idx] + t * (pins[nxt] - pins[idx])     # NaN where either is free


@dataclass
class KnotSummary:
    """What reports and baselines need of a segment's state grids, per knot (K knots, p
    torsion cells of the segment's arc ``taus``, m alpha cells): the grids themselves are
    evaluated a chunk of knots at a time and not kept."""
    taus: np.ndarray
    circular_tau: bool
    feasible: np.ndarray        # (K,) some state keeps every constraint
    best_over_tau: np.ndarray   # (K, m) best feasible dexterity at each alpha, NaN infeasible
    tau_at_alpha: np.ndarray    # (K, m) torsion cell of that best (0 where none)
    greedy: np.ndarray          # (K,) flat (torsion, alpha) cell of the best feasible state
    nearest: np.ndarray         # (K,) flat cell of the largest worst margin
    best_dex: np.ndarray        # (K,) best dexterity of any evaluated state (inf: none)

    @staticmethod
    def of(grid: StateGrid) -> "KnotSummary":
        k = grid.score.shape[0]
        score = grid.score
        best = score.max(axis=1)
        flat = score.reshape(k, -1)
        dex = grid.dex.reshape(k, -1)
        evaluated = ~np.isnan(dex).all(axis=1)
        return KnotSummary(
            grid.taus, grid.circular_tau, np.isfinite(flat).any(axis=1),
            np.where(np.isfinite(best), best, np.nan), score.argmax(axis=1).astype(np.int32),
            flat.argmax(axis=1), grid.worst.reshape(k, -1).argmax(axis=1),
            np.where(evaluated, np.nanmax(np.where(np.isnan(dex), -1.0, dex), axis=1), np.inf))

    @staticmethod
    def concatenate(parts: list["KnotSummary"]) -> "KnotSummary":
        return KnotSummary(parts[0].taus, parts[0].circular_tau,
                           *(np.concatenate([getattr(p, f) for p in parts]) for f in
                             ("feasible", "best_over_tau", "tau_at_alpha", "greedy", "nearest", "best_dex")))


def _solve_segment(res: Resolver, lo, hi, extra, alpha_ends=None, sign=0.0) -> list[SegmentKnots]:
    """Solve one segment. ``sign`` (five-axis input): keep the tool torsion on that side of
    zero if every knot can, since a positioning move cannot cross the untwisted band
    between segments that chose opposite sides.

    The state grids are evaluated ``chunk_knots`` knots at a time (their scores kept as
    float32, on disk beyond one chunk), and the floor's max-min DP and the DP run over
    the chunks in turn, the DP keeping its value at each chunk's start and recomputing a
    chunk's choices from there on the way back: the same arithmetic in the same order as
    one pass over all knots, so the choice does not depend on the chunking.

    Returns the segment with its knots smoothed (:func:`smooth_knots`) and, when the
    smoothing is on, the same segment with the DP's and the refinement's own knots (for
    where the smoothed curve fails between knots and the other does not)."""
    s_k = res.knots(lo, hi, extra)
    pos, rot = res.path.interpolate(res.s, s_k, lo, hi)
    pinned = _interp_pinned(res, lo, hi, s_k)
    k, m = len(s_k), len(res.alphas)
    chunk = max(2, res.settings.chunk_knots)
    arc = res.tau_arc(pos, rot, pinned)
    p = len(arc[0])
    # the DP's scores, float32 (as the dexterities are); beyond one chunk of knots on disk
    scores = store.empty((k, p, m), np.float32, disk=k > chunk)
    parts = []
    for a, b in store.chunks(0, k, chunk):
        grid = res.grid(pos[a:b], rot[a:b], None if pinned is None else pinned[a:b], arc)
        scores[a:b] = grid.score
        parts.append(KnotSummary.of(grid))
    summary = KnotSummary.concatenate(parts)
    # the DP's view of the scores: the torsion side kept where every knot can keep it,
    # and only the cells nearest the pinned ends there
    other = None
    if sign != 0.0 and len(res.taus) > 1:
        other = np.sign(wrap_angle(summary.taus)) == -sign
        if not all(np.isfinite(scores[a:b][:, ~other]).any(axis=(1, 2)).all()
                   for a, b in store.chunks(0, k, chunk)):
            other = None
    ends = {}
    if alpha_ends is not None:
        for knot, value in ((0, alpha_ends[0]), (k - 1, alpha_ends[1])):
            cell = int(np.round((wrap_angle(value) + np.pi) / (2 * np.pi) * m)) % m
            keep = np.zeros(m, dtype=bool)
            keep[[(cell - 1) % m, cell, (cell + 1) % m]] = True
            ends[knot] = keep

    def view(a, b):
        """The DP's scores (float64) of knots a..b-1."""
        out = scores[a:b].astype(np.float64)
        if other is not None:
            out[:, other, :] = -np.inf
        for knot, keep in ends.items():
            if a <= knot < b:
                out[knot - a][:, ~keep] = -np.inf
        return out
    feasible = np.concatenate([np.isfinite(view(a, b)).any(axis=(1, 2))
                               for a, b in store.chunks(0, k, chunk)])
    alpha = np.zeros(k)
    tau = np.zeros(k)
    raw = (np.zeros(k), np.zeros(k))
    # Knots no state makes feasible split the segment into islands, each solved on its
    # own; the infeasible knots take the state nearest to feasibility (for reports).
    jt, ia = np.unravel_index(summary.nearest, (p, m))
    alpha[~feasible], tau[~feasible] = res.alphas[ia[~feasible]], summary.taus[jt[~feasible]]
    raw[0][:], raw[1][:] = alpha, tau
    for a, b in _runs(feasible):
        sl = slice(a, b)
        ia, it, weights, floor = _solve_run(res, s_k[sl], lambda u, v: view(a + u, a + v), chunk,
                                            summary.circular_tau)
        al = np.unwrap(res.alphas[ia])
        ta = np.unwrap(summary.taus[it]) if len(res.taus) > 1 else np.zeros(len(ia))
        al, ta = res.refine(pos[sl], rot[sl], None if pinned is None else pinned[sl], al, ta,
                            weights, np.diff(s_k[sl]), floor)
        raw[0][sl], raw[1][sl] = al, ta
        if res.settings.smoothing_length > 0:
            al, ta = smooth_knots(res, lo, hi, s_k[sl], pos[sl], rot[sl], None if pinned is None else pinned[sl],
                                  al, ta, floor, res.settings.smoothing_length * res.machine.geometry.r)
        alpha[sl], tau[sl] = al, ta
    out = []
    for alpha, tau in [(alpha, tau)] + ([raw] if res.settings.smoothing_length > 0 else []):
        if pinned is not None:
            tau = np.where(np.isnan(pinned), tau, pinned)
        if alpha_ends is not None:           # the clamped B-spline passes through its end values
            alpha = alpha.copy()
            alpha[0] += wrap_angle(alpha_ends[0] - alpha[0])
            alpha[-1] += wrap_angle(alpha_ends[1] - alpha[-1])
        out.append(SegmentKnots(lo, hi, s_k, alpha, tau, summary.best_over_tau, summary, pos, rot, pinned))
    return out


def _solve_run(res: Resolver, s_knots, view, chunk, circular_t):
    """The DP over a run of knots that all have a feasible state, ``view(u, v)`` giving the
    scores of its knots u..v-1: the dexterity floor (a share of the max-min DP's best),
    then the DP, forward over the chunks keeping the value at each chunk's start and
    backward recomputing each earlier chunk's choices (the last chunk's, and so those
    of a run that fits one chunk, come from the forward pass). Returns the alpha and
    torsion indices (K,), the trapezoid weights and the floor used."""
    settings = res.settings
    k = len(s_knots)
    ds = np.diff(s_knots)
    weights = _trapezoid_weights(ds)
    lam = res.lam / np.maximum(ds, 1e-300)
    da = 2 * np.pi / len(res.alphas)
    dt = 2 * np.pi / len(res.taus) if len(res.taus) > 1 else 1.0
    ca, cb = lam * da * da, lam * settings.torsion_weight * dt * dt
    w = np.full(max(k - 1, 0), settings.max_cells_per_knot, dtype=np.int64)
    # chunk c covers knots starts[c]..ends[c]-1, and its rows start one knot earlier
    starts = list(range(0, k, chunk))
    spans = [(max(a - 1, 0), min(a + chunk, k)) for a in starts]
    floor = 0.0
    if settings.dexterity_floor > 0:
        value = None
        for u, v in spans:
            sc = view(u, v)
            if value is None:
                value = sc[0].copy()
            _bottleneck_pass(sc, np.isfinite(sc), w[u:], w[u:], circular_t, value)
        best = float(value.max())
        floor = settings.dexterity_floor * best if np.isfinite(best) else 0.0

    def scored(u, v, floor):
        sc = view(u, v)
        passable = np.isfinite(sc)
        return (np.where(sc >= floor, sc, -np.inf) if floor > 0 else sc), passable
    for attempt_floor in ((floor, 0.0) if floor > 0 else (0.0,)):
        checkpoints = []
        value = None
        for u, v in spans:
            sc, passable = scored(u, v, attempt_floor)
            if value is None:
                value = _dp_start(sc[0], weights[0])
            checkpoints.append(value.copy())
            args = tuple(np.empty((v - u, *sc.shape[1:]), dtype=np.int32) for _ in range(2))
            _dp_pass(sc, passable, weights[u:v], ca[u:], cb[u:], w[u:], w[u:], circular_t, value, *args)
        found, bj, bi = _best_state(value)
        if found:
            floor = attempt_floor
            break                          # (else the floor disconnects the path: drop it)
    ia = np.zeros(k, dtype=np.int64)
    it = np.zeros(k, dtype=np.int64)
    if not found:
        return ia, it, weights, 0.0
    for c in range(len(spans) - 1, -1, -1):
        u, v = spans[c]
        if c < len(spans) - 1:         # (the last chunk's choices are still those of the forward pass)
            sc, passable = scored(u, v, floor)
            args = tuple(np.empty((v - u, *sc.shape[1:]), dtype=np.int32) for _ in range(2))
            _dp_pass(sc, passable, weights[u:v], ca[u:], cb[u:], w[u:], w[u:], circular_t,
                     checkpoints[c].copy(), *args)
        ca_idx, ct_idx = _dp_backtrack(*args, bj, bi)
        ia[u:v], it[u:v] = ca_idx, ct_idx
        bj, bi = int(ct_idx[0]), int(ca_idx[0])
    return ia, it, weights, floor


def _third_derivative_map(t, k):
    """Sparse (k - 3, k) map from the k control points of a clamped cubic B-spline on the
    knot vector t to the (piecewise constant) coefficients of its third derivative."""
    from scipy.sparse import diags, identity
    m = identity(k, format="csr")
    for p in (3, 2, 1):
        rows = m.shape[0]
        span = t[p + 1:p + rows] - t[1:rows]              # t_{i+p+1} - t_{i+1}
        inv = np.where(span > 0, p / np.where(span > 0, span, 1.0), 0.0)
        m = diags([-inv, inv], [0, 1], shape=(rows - 1, rows), format="csr") @ m
        t = t[1:-1]
    return m


def smooth_knots(res: "Resolver", lo, hi, s_k, pos, rot, pinned, alpha, tau, floor, length):
    """Smooth the knot values (the B-spline's control points) where the workspace lets
    them be, so that the sliders' jerk along the path, which follows alpha''' (and every
    actuator's, which follows tau'''), stays small: minimise

        sum w (c - c*)^2 + mu integral (c''')^2 ds,   mu = length^6 / h

    (h the knot spacing; shapes shorter than about ``length`` are flattened), with the
    end knots and pinned torsions kept. Where the smoothed state leaves the workspace or
    the dexterity floor (at a knot, or at an interval midpoint), w there and next to it
    grows a thousandfold, pulling the curve back to the knot values, and the check is
    repeated; knots the unsmoothed choice already fails are the repairs' business. After
    twelve rounds the knots stay as they were. lo, hi: the segment's samples."""
    from scipy.interpolate import BSpline
    from scipy.sparse import diags
    from scipy.sparse.linalg import splu
    k = len(s_k)
    if k < 6 or length <= 0:
        return alpha, tau
    t = np.concatenate([np.full(4, s_k[0]), s_k[2:-2], np.full(4, s_k[-1])])
    d3 = _third_derivative_map(t, k)
    h = (s_k[-1] - s_k[0]) / (k - 1)
    penalty = (length ** 6 / h) * (d3.T @ diags(np.diff(t[3:-3])) @ d3)
    five = len(res.taus) > 1
    held = np.zeros(k, dtype=bool)             # kept exactly: the ends (a free smoother
    held[[0, -1]] = True                       # would swing them about) and pinned torsions
    held_tau = held | (np.zeros(k, dtype=bool) if pinned is None else ~np.isnan(pinned))
    mid_s = (s_k[:-1] + s_k[1:]) / 2
    mid_pos, mid_rot = res.path.interpolate(res.s, mid_s, lo, hi)

    def failing(a, tt):
        """(k,) knots that leave the workspace or the floor, or border a midpoint that does."""
        poses = res.path.platform_poses(pos, rot, tt if five else None)
        dex, worst = evaluate_states(res.machine, poses, a[:, None], res.settings.objective)
        bad = (worst[:, 0] < 0) | (dex[:, 0] < floor)
        curve = BSpline(t, np.column_stack([a, tt]), 3)(mid_s)
        mid_poses = res.path.platform_poses(mid_pos, mid_rot, curve[:, 1] if five else None)
        mid_bad = evaluate_states(res.machine, mid_poses, curve[:, :1], res.settings.objective)[1][:, 0] < 0
        bad[:-1] |= mid_bad
        bad[1:] |= mid_bad
        return bad

    def smoothed(c, keep, weight):
        # the correction delta = new - c solves (W + P) delta = -P c on the free knots
        free = np.flatnonzero(~keep)
        out = c.copy()
        out[free] -= splu((diags(weight[free]) + penalty[free][:, free]).tocsc()).solve((penalty @ c)[free])
        return out
    before = failing(alpha, tau)
    weight = np.ones(k)
    for _ in range(12):
        a_new = smoothed(alpha, held, weight)
        t_new = smoothed(tau, held_tau, weight) if five else tau
        bad = failing(a_new, t_new) & ~before
        if not bad.any():
            return a_new, t_new
        near = bad.copy()
        near[1:] |= bad[:-1]
        near[:-1] |= bad[1:]
        weight[near] *= 1000.0
    return alpha, tau


def _runs(mask):
    """(start, stop) of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def _failing_midpoints(res: Resolver, seg: SegmentKnots) -> np.ndarray:
    """Indices k of knot intervals whose midpoint fails with the interpolated choice."""
    if len(seg.s) < 2:
        return np.zeros(0, dtype=int)
    mid_s = (seg.s[:-1] + seg.s[1:]) / 2
    pos, rot = res.path.interpolate(res.s, mid_s, seg.lo, seg.hi)
    alpha, tau = knot_curves(seg, mid_s)
    if seg.pinned is not None:
        pins = (seg.pinned[:-1] + seg.pinned[1:]) / 2
        tau = np.where(np.isnan(pins), tau, pins)
    poses = res.path.platform_poses(pos, rot, tau if res.path.five_axis else None)
    worst = evaluate_states(res.machine, poses, alpha[:, None], res.settings.objective)[1][:, 0]
    return np.flatnonzero(worst < 0)


def knot_curves(seg: SegmentKnots, s):
    """alpha(s) and tau(s) between knots, evaluated at path parameters s (clamped to the
    segment): a clamped cubic B-spline with the knot values as control points. It is C2
    (the centre-limb sliders get bounded jerk along the path), starts and ends at the end
    knots' values and, unlike an interpolating spline, never leaves the range of four
    neighbouring knots, so it cannot overshoot a limit that the knots keep."""
    n = len(seg.s)
    if n == 1:
        return np.full(len(s), seg.alpha[0]), np.full(len(s), seg.tau[0])
    s = np.clip(s, seg.s[0], seg.s[-1])
    if n < 4:
        return np.interp(s, seg.s, seg.alpha), np.interp(s, seg.s, seg.tau)
    from scipy.interpolate import BSpline
    t = np.concatenate([np.full(4, seg.s[0]), seg.s[2:-2], np.full(4, seg.s[-1])])
    both = BSpline(t, np.column_stack([seg.alpha, seg.tau]), 3)(s)
    return both[:, 0], both[:, 1]


def _to_samples(res: Resolver, seg: SegmentKnots):
    """alpha and tau (each (hi - lo,)) at the segment's samples, from its knots."""
    pinned = res.path.pinned
    a_s, t_s = store.empty(seg.hi - seg.lo), store.empty(seg.hi - seg.lo)
    for a, b in store.chunks(seg.lo, seg.hi):
        alpha, tau = knot_curves(seg, res.s[a:b])
        if pinned is not None:
            tau = np.where(np.isnan(pinned[a:b]), tau, pinned[a:b])
        a_s[a - seg.lo:b - seg.lo], t_s[a - seg.lo:b - seg.lo] = alpha, tau
    return a_s, t_s


def _sample_poses(res: Resolver, a, b, tau):
    """Platform poses (b - a, 6) of samples a..b-1 at torsions tau ((b - a,) rad)."""
    return res.path.platform_poses(res.path.positions[a:b], res.path.rotations[a:b],
                                   tau if res.path.five_axis else None)


def _failing_samples(res: Resolver, lo, hi, alpha, tau, progress=None) -> np.ndarray:
    """Rows (relative to lo) of samples lo..hi-1 that fail at alpha and tau ((hi - lo,));
    ``progress(row)`` hears each chunk's end."""
    out = []
    for a, b in store.chunks(lo, hi):
        poses = _sample_poses(res, a, b, tau[a - lo:b - lo])
        worst = evaluate_states(res.machine, poses, alpha[a - lo:b - lo, None], res.settings.objective)[1]
        out.append(a - lo + np.flatnonzero(worst[:, 0] < 0))
        if progress:
            progress(b)
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def search_rows(res: Resolver, rows) -> list[RowReport]:
    """Full-grid search at toolpath rows (0-based): is some state feasible, and which is
    best (highest dexterity if feasible, else nearest to feasible)?"""
    rows = np.asarray(rows, dtype=int)
    out = []
    for start in range(0, len(rows), 2048):
        chunk = rows[start:start + 2048]
        grid = res.grid(res.path.positions[chunk], res.path.rotations[chunk],
                        None if res.path.pinned is None else res.path.pinned[chunk])
        k = len(chunk)
        feasible = np.isfinite(grid.score).reshape(k, -1).any(axis=1)
        pick = np.where(feasible, np.where(np.isfinite(grid.score), grid.score, -np.inf).reshape(k, -1).argmax(axis=1),
                        grid.worst.reshape(k, -1).argmax(axis=1))
        jt, ia = np.unravel_index(pick, grid.score.shape[1:])
        taus = grid.taus[jt]
        if res.path.pinned is not None:
            pins = res.path.pinned[chunk]
            taus = np.where(np.isnan(pins), taus, pins)
        poses = res.path.platform_poses(
            res.path.positions[chunk], res.path.rotations[chunk], taus if res.path.five_axis else None)
        values = evaluate_constraints(res.machine, poses, res.alphas[ia][:, None])
        for r in range(k):
            out.append(RowReport(int(chunk[r]), bool(feasible[r]), float(res.alphas[ia[r]]), float(taus[r]),
                                 float(values.dexterity.kappa_v[r, 0]), float(values.dexterity.kappa_w[r, 0]),
                                 values.violations(r, 0)))
    return out


#: Dexterity below this for every evaluated state marks a singular crossing.
SINGULAR_DEXTERITY = 1e-3


def _singular_crossings(res: Resolver, segments) -> list[tuple[int, int]]:
    """Row ranges where knots of a segment have (practically) zero dexterity for every
    state: a singular crossing no choice avoids."""
    out = []
    for seg in segments:
        singular = seg.summary.best_dex < SINGULAR_DEXTERITY     # (inf where nothing was evaluated)
        for a, b in _runs(singular):
            s = res.s[seg.lo:seg.hi]           # (non-decreasing: the samples inside are a run)
            first = int(np.searchsorted(s, seg.s[a] - 1e-12, side="left"))
            last = int(np.searchsorted(s, seg.s[b - 1] + 1e-12, side="right")) - 1
            if last < first:          # between two samples: name the pair around it
                j = int(np.clip(np.searchsorted(s, seg.s[a]), 1, len(s) - 1))
                first, last = j - 1, j
            out.append((seg.lo + first, seg.lo + last))
    return out


# --- baselines ---------------------------------------------------------------------------

def compare_baselines(res: Resolver, segments) -> dict:
    """Metrics of the chosen solution, the per-pose greedy best and the best single fixed
    alpha, all on the same knots: min and mean dexterity, max |d alpha / ds| (deg per
    length unit) and the travel of L6 and L7. Infeasible knots count as dexterity 0."""
    m = len(res.alphas)
    # the best fixed alpha over the whole path: most feasible knots, then highest mean
    counts = np.zeros(m)
    sums = np.zeros(m)
    for seg in segments:
        best = np.nan_to_num(seg.best_over_tau, nan=-1.0)
        counts += (best >= 0).sum(axis=0)
        sums += np.clip(best, 0, None).sum(axis=0)
    fixed_index = int(np.lexsort((sums, counts))[-1])
    choices = {"chosen": [], "greedy": [], "fixed_alpha": []}
    for seg in segments:
        k = len(seg.s)
        summary = seg.summary
        jt, ia = np.unravel_index(summary.greedy, (len(summary.taus), m))
        choices["greedy"].append((seg, res.alphas[ia], summary.taus[jt]))
        choices["fixed_alpha"].append((seg, np.full(k, res.alphas[fixed_index]),
                                       summary.taus[summary.tau_at_alpha[:, fixed_index]]))
        choices["chosen"].append((seg, seg.alpha, seg.tau))
    out = {name: _metrics(res, parts) for name, parts in choices.items()}
    out["fixed_alpha"]["alpha_deg"] = float(np.degrees(res.alphas[fixed_index]))
    return out


def _metrics(res: Resolver, parts) -> dict:
    """Metrics of one choice; ``objective`` is the discretised objective of the module
    docstring (None where the choice is infeasible somewhere)."""
    dex_all, w_all, rate, travel6, travel7 = [], [], 0.0, 0.0, 0.0
    objective, feasible = 0.0, True
    for seg, alpha, tau in parts:
        tau = tau if seg.pinned is None else np.where(np.isnan(seg.pinned), tau, seg.pinned)
        poses = res.path.platform_poses(seg.positions, seg.rotations, tau if res.path.five_axis else None)
        dex, worst = evaluate_states(res.machine, poses, alpha[:, None], res.settings.objective)
        feasible &= bool(np.all(worst[:, 0] >= 0))
        dex = np.where(worst[:, 0] >= 0, dex[:, 0], 0.0)
        ds = np.diff(seg.s)
        dex_all.append(dex)
        w_all.append(_trapezoid_weights(ds))
        penalty = (wrap_angle(np.diff(alpha)) ** 2
                   + res.settings.torsion_weight * wrap_angle(np.diff(tau)) ** 2)
        objective += float(np.sum(w_all[-1] * dex)
                           - res.lam * np.sum(penalty / np.maximum(ds, 1e-300)))
        if len(ds):
            dalpha = np.abs(wrap_angle(np.diff(alpha)))
            rate = max(rate, float(np.max(dalpha / np.maximum(ds, 1e-300))))
            act = inverse_kinematics(res.machine.geometry, poses, alpha[:, None]).actuators[:, 0]
            travel6 += float(np.nansum(np.abs(np.diff(act[:, 5]))))
            travel7 += float(np.nansum(np.abs(np.diff(act[:, 6]))))
    dex = np.concatenate(dex_all)
    w = np.concatenate(w_all)
    return {"min_dexterity": float(dex.min()),
            "mean_dexterity": float(np.sum(dex * w) / np.sum(w)) if np.sum(w) > 0 else float(dex.mean()),
            "max_dalpha_ds_deg": float(np.degrees(rate)),
            "travel_L6": travel6, "travel_L7": travel7,
            "objective": objective if feasible else None}
