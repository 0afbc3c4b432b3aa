"""The state grids: every (torsion, alpha) cell of a knot scored against the workspace.

A state is (tau, alpha): the tool torsion (five-axis input; one value 0 for six-axis
input) and the centre-limb angle, rad. alpha lies on a grid of ``alpha_step_deg`` over
the full circle (it wraps); tau on a grid of ``torsion_step_deg`` over the full circle,
pruned to the arc that the tilt and torsion limits leave. Shapes: K knots, p torsion
cells, m alpha cells. A state's score is its dexterity where every constraint holds and
-inf elsewhere; its worst margin is the smallest normalised constraint margin (>= 0
exactly where it is feasible).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmcam.files import arrays as store
from pmcam.machine.constraints import alpha_free_values, evaluate_constraints, normalised_free, worst_free_margin
from pmcam.machine.frames import torsion
from pmcam.machine.model import Machine
from pmcam.resolve.path import PathPoses
from pmcam.resolve.settings import ANGLE_SLACK, ResolutionSettings

#: Poses whose alpha-free constraints are evaluated at once.
FREE_CHUNK = 65536
#: (pose, alpha) pairs, in units of 72 alphas, evaluated in full at once.
STATE_CHUNK = 4096


def worst_of_free(machine: Machine, poses: np.ndarray, chunk: int = FREE_CHUNK) -> np.ndarray:
    """(N,) worst normalised margin of the alpha-free constraints of poses (N, 6)."""
    out = np.empty(poses.shape[0])
    for a in range(0, poses.shape[0], chunk):
        out[a:a + chunk] = worst_free_margin(
            normalised_free(machine, alpha_free_values(machine, poses[a:a + chunk])))
    return out


def evaluate_states(machine: Machine, poses: np.ndarray, alphas, objective: str,
                    chunk: int = STATE_CHUNK) -> tuple[np.ndarray, np.ndarray]:
    """Dexterity and worst normalised margin of poses (N, 6; length unit, rad) at alphas
    ((m,) or (N, m), rad), each (N, m)."""
    return _states(machine, poses, alphas, objective, chunk, modes=False)


def evaluate_states_by_mode(machine: Machine, poses: np.ndarray, alphas, objective: str,
                            chunk: int = STATE_CHUNK) -> tuple[np.ndarray, ...]:
    """As :func:`evaluate_states`, and also the worst margin of every constraint but the
    working mode and each state's mode (the sign of det(J_a)): four (N, m) arrays."""
    return _states(machine, poses, alphas, objective, chunk, modes=True)


def _states(machine: Machine, poses: np.ndarray, alphas, objective: str, chunk: int, modes: bool):
    n = poses.shape[0]
    alphas = np.asarray(alphas, dtype=float)
    m = alphas.shape[-1]
    out = [np.empty((n, m)) for _ in range(4 if modes else 2)]
    step = max(1, chunk * 72 // max(m, 1))
    for a in range(0, n, step):
        b = min(a + step, n)
        grid = alphas if alphas.ndim == 1 else alphas[a:b]
        result = evaluate_constraints(machine, poses[a:b], grid)
        out[0][a:b] = result.dexterity.measure(objective)
        out[1][a:b] = result.worst
        if modes:
            out[2][a:b], out[3][a:b] = result.worst_either_mode, result.mode
    return tuple(out)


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
    either: np.ndarray | None = None   # (K, p, m) worst margin but the working mode's (modes=True)
    mode: np.ndarray | None = None     # (K, p, m) sign of det(J_a), 0 where not evaluated (modes=True)


class StateSpace:
    """The states of one toolpath on one machine: its path poses and the (tau, alpha)
    grids of the settings, evaluated on demand for any knots."""

    def __init__(self, machine: Machine, path: PathPoses, settings: ResolutionSettings):
        self.machine = machine
        self.path = path
        self.objective = settings.objective
        self.alphas = np.radians(np.arange(-180.0, 180.0, settings.alpha_step_deg))
        if path.five_axis:
            self.taus = np.radians(np.arange(-180.0, 180.0, settings.torsion_step_deg))
        else:
            self.taus = np.zeros(1)

    def evaluate(self, poses: np.ndarray, alphas) -> tuple[np.ndarray, np.ndarray]:
        """:func:`evaluate_states` with this space's machine and objective."""
        return evaluate_states(self.machine, poses, alphas, self.objective)

    def limited_poses(self, positions, rotations, pinned, taus):
        """Platform poses (K, len(taus), 6) at every torsion of ``taus`` (the file's where
        pinned) and which of them keep the tilt and torsion limits (K, len(taus))."""
        k = len(positions)
        poses = self.path.platform_poses(positions, rotations, np.broadcast_to(taus, (k, len(taus))))
        if pinned is not None:
            fixed = ~np.isnan(pinned)
            if fixed.any():
                poses[fixed] = self.path.platform_poses(positions[fixed], rotations[fixed],
                                                        pinned[fixed])[:, None, :]
        tilt_ok = poses[..., 4] <= self.machine.tilt_max + ANGLE_SLACK
        tors_ok = np.abs(torsion(poses[..., 3], poses[..., 5])) <= self.machine.torsion_max + ANGLE_SLACK
        return poses, tilt_ok & tors_ok

    def tau_arc(self, positions, rotations, pinned=None):
        """The torsion grid cells (an arc of the circle) that some knot may use within the
        tilt and torsion limits, whether the arc is the whole circle, and whether any
        state at all keeps those limits."""
        used = np.zeros(len(self.taus), dtype=bool)
        for a, b in store.chunks(0, len(positions)):
            used |= self.limited_poses(positions[a:b], rotations[a:b],
                                       None if pinned is None else pinned[a:b], self.taus)[1].any(axis=0)
        return _arc_of(used)

    def grid(self, positions, rotations, pinned=None, arc=None, modes: bool = False) -> StateGrid:
        """Evaluate knots (K) on the state grid. States outside the tilt or torsion limit
        are ruled out first, then those failing an alpha-free constraint (no dexterity work
        for them: a misplaced part costs little); only the rest are evaluated in full.
        ``arc``: (cells, circular, some) of :meth:`tau_arc` for a longer run these knots
        belong to (by default these knots' own). ``modes``: keep each state's working mode
        and its margin without the mode's constraint (for row diagnostics)."""
        k, m = len(positions), len(self.alphas)
        if arc is None:     # these knots' own arc, from the poses at every torsion (computed once)
            poses, keep = self.limited_poses(positions, rotations, pinned, self.taus)
            cells, circular, some = _arc_of(keep.any(axis=0))
            poses, keep = poses[:, cells], keep[:, cells]
        else:
            cells, circular, some = arc
            poses, keep = self.limited_poses(positions, rotations, pinned, self.taus[cells])
        taus = self.taus[cells]
        if not some:
            keep[:] = True                       # (the one cell of tau_arc's fallback)
        kk, jj = np.nonzero(keep)
        free_worst = np.full((k, len(cells)), -np.inf)
        free_worst[kk, jj] = worst_of_free(self.machine, poses[kk, jj])
        worst = np.repeat(free_worst[:, :, None], m, axis=2).astype(np.float32)
        dex = np.full(worst.shape, np.nan, dtype=np.float32)   # NaN: not evaluated
        full = free_worst >= 0
        # a knot with nothing to evaluate in full reports its nearest states (per knot, so
        # that the grid of a knot does not depend on the others it is evaluated with)
        none = ~full.any(axis=1) & keep.any(axis=1)
        if none.any():
            nearest = np.where(keep, free_worst, -np.inf)[none]
            full[none] = keep[none] & (nearest == nearest.max(axis=1, keepdims=True))
        kk, jj = np.nonzero(full)
        evaluate = evaluate_states_by_mode if modes else evaluate_states
        values = evaluate(self.machine, poses[kk, jj], self.alphas, self.objective)
        dex[kk, jj], worst[kk, jj] = values[:2]
        score = np.where(worst >= 0, np.nan_to_num(dex, nan=0.0), -np.inf).astype(np.float64)
        grid = StateGrid(self.alphas, taus, score, worst, dex, circular)
        if modes:
            grid.either, grid.mode = worst.copy(), np.zeros(worst.shape, dtype=np.int8)
            grid.either[kk, jj], grid.mode[kk, jj] = values[2], values[3]
        return grid


def _arc_of(used: np.ndarray):
    """(cells, circular, some) of :meth:`StateSpace.tau_arc` from the torsion cells (p,)
    some knot may use."""
    some = bool(used.any())
    if not some:
        used = used.copy()
        used[len(used) // 2] = True      # evaluate something, so reports have values
    arc, circular = used_arc(used)
    return arc, circular, some


def used_arc(used: np.ndarray):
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
    margin: np.ndarray          # (K,) the largest worst normalised margin (>= 0: feasible)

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
            np.where(evaluated, np.nanmax(np.where(np.isnan(dex), -1.0, dex), axis=1), np.inf),
            grid.worst.reshape(k, -1).max(axis=1).astype(np.float64))

    PER_KNOT = ("feasible", "best_over_tau", "tau_at_alpha", "greedy", "nearest", "best_dex", "margin")

    @staticmethod
    def merged(k: int, parts: list[tuple[np.ndarray, "KnotSummary", np.ndarray]]) -> "KnotSummary":
        """K knots' summary from parts (where (k_i,), summary, which of its knots (k_i,))."""
        first = parts[0][1]
        fields = []
        for f in KnotSummary.PER_KNOT:
            ref = getattr(first, f)
            out = np.empty((k, *ref.shape[1:]), ref.dtype)
            for where, summary, which in parts:
                out[where] = getattr(summary, f)[which]
            fields.append(out)
        return KnotSummary(first.taus, first.circular_tau, *fields)
