"""What a resolution is measured against and what it reports of rows it cannot fix.

- Row diagnostics (:func:`search_rows`): the full-grid search at single rows, the best
  state if some state is feasible, else the nearest to feasibility, with its violations
  (:func:`finest_shared`: its search on the finest grid, shared among processes).
- Singular crossings (:func:`singular_crossings`): row ranges where every state has
  (practically) zero dexterity, which no choice avoids.
- Baselines (:func:`compare_baselines`): the chosen solution against the per-pose greedy
  best and the best single fixed alpha, on the same knots.

Angles rad (degrees in the metrics named ``_deg``), lengths in the machine unit.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from pmcam.machine import constraints
from pmcam.machine.frames import wrap_angle
from pmcam.machine.kinematics import inverse_kinematics
from pmcam.resolve.dp import trapezoid_weights
from pmcam.resolve.grid import StateSpace
from pmcam.resolve.path import PathPoses
from pmcam.resolve.results import RowReport, SegmentKnots
from pmcam.resolve.segment import runs
from pmcam.resolve.settings import NEAR_MISS, SEARCH_BLOCK, SINGULAR_DEXTERITY, ResolutionSettings


def _pick(grid, k: int, machine_mode: float):
    """Per row (k,): feasible in the machine's mode, the working modes with a feasible
    state, and the flat state to report: the best feasible one in the machine's mode,
    else the best feasible one in the other mode, else the nearest to feasible."""
    score = grid.score.reshape(k, -1)
    either = grid.either.reshape(k, -1) >= 0
    mode = grid.mode.reshape(k, -1)
    feasible = np.isfinite(score).any(axis=1)
    modes = [tuple(s for s in (1, -1) if (either[r] & (mode[r] == s)).any()) for r in range(k)]
    other = np.where(either & (mode == -machine_mode), np.nan_to_num(grid.dex.reshape(k, -1), nan=0.0), -np.inf)
    pick = np.where(feasible, np.where(np.isfinite(score), score, -np.inf).argmax(axis=1),
                    np.where(np.isfinite(other).any(axis=1), other.argmax(axis=1),
                             grid.worst.reshape(k, -1).argmax(axis=1)))
    return feasible, modes, pick


#: Grids the existence screen tries first, as multiples of the settings' steps (whole
#: numbers, so that their states are states of the settings' grid too).
SCREEN_FACTORS = (8, 4, 2)


def feasible_rows(space: StateSpace, settings: ResolutionSettings, rows) -> np.ndarray:
    """(len(rows),) True where some state of a grid SCREEN_FACTORS times sparser than
    ``settings``' is feasible in the machine's mode: a proof that the row is feasible on
    ``settings``' grid too (its states are among those), found for most rows of a real
    path at a fraction of the full grid's work; False proves nothing."""
    rows = np.asarray(rows, dtype=int)
    found = np.zeros(len(rows), dtype=bool)
    path = space.path
    for factor in SCREEN_FACTORS:
        sparse = StateSpace(space.machine, path, dataclasses.replace(
            settings, alpha_step_deg=settings.alpha_step_deg * factor,
            torsion_step_deg=settings.torsion_step_deg * factor))
        todo = np.flatnonzero(~found)
        for start in range(0, len(todo), SEARCH_BLOCK):
            at = todo[start:start + SEARCH_BLOCK]
            chunk = rows[at]
            grid = sparse.grid(path.positions[chunk], path.rotations[chunk],
                               None if path.pinned is None else path.pinned[chunk])
            found[at] = np.isfinite(grid.score).reshape(len(chunk), -1).any(axis=1)
    return found


#: Share of :func:`search_rows`' progress for the search on the settings' grid (the
#: finer grid's has 16 times the states on seed's defaults).
FIRST_SEARCH_SHARE = 0.1


def search_rows(space: StateSpace, rows, finer: StateSpace | None = None, progress=None,
                again=None) -> list[RowReport]:
    """Full-grid search at toolpath rows (0-based): is some state feasible, in which
    working modes, and which is best (highest dexterity if feasible in the machine's
    mode; else the best of the other mode, reported as violating ``working_mode`` alone;
    else the nearest to feasible)? Rows infeasible on ``space``'s grid are searched again
    on ``finer``'s, where given and they miss by less than NEAR_MISS (a band thinner than
    a cell; a pose that misses by more is not one a finer grid finds). ``progress(fraction)``
    hears each block of rows searched. ``again`` (rows (k,) -> their reports on ``finer``),
    where given, makes that second search instead (shared among processes, say: each of
    those rows has a state within the tilt and torsion limits, so its report does not
    depend on the rows searched with it)."""
    hear = progress or (lambda fraction: None)
    out = _search(space, np.asarray(rows, dtype=int), lambda f: hear(FIRST_SEARCH_SHARE * f))
    if finer is not None and finer is not space:
        near = np.asarray([r.row for r in out if not r.feasible and r.margin > -NEAR_MISS], dtype=int)
        if len(near):
            found = (again(near) if again is not None else
                     _search(finer, near, lambda f: hear(FIRST_SEARCH_SHARE + (1 - FIRST_SEARCH_SHARE) * f)))
            better = {r.row: r for r in found}
            out = [better.get(r.row, r) for r in out]
    hear(1.0)
    return out


def check_rows(space: StateSpace, settings: ResolutionSettings, rows, screen: bool = True,
               progress=None, again=None) -> list[RowReport]:
    """``pmcam check``'s search of toolpath rows (0-based): the reports of the rows that the
    sparser grids do not prove feasible (with ``screen``; else of every row), each searched
    on ``settings``' grid, then on its finest where it misses by little (:func:`search_rows`,
    ``again`` its)."""
    rows = np.asarray(rows, dtype=int)
    if screen:
        rows = rows[~feasible_rows(space, settings, rows)]
    finest = StateSpace(space.machine, space.path, settings.finest(space.machine.geometry.r))
    return search_rows(space, rows, finest, progress, again)


#: The fewest rows a worker searches in :func:`finest_shared`.
SHARED_PART = 64


def finest_shared(pool, machine, toolpath, settings: ResolutionSettings, rows) -> list[RowReport]:
    """The reports of ``toolpath``'s rows ``rows`` on the settings' finest grid, the rows
    shared among the workers of ``pool`` (a :class:`pmcam.batch.executors.Mapper`): the second
    search of :func:`check_rows` (its ``again``), where each row's report is its own."""
    parts = np.array_split(rows, max(1, min(4 * pool.workers, len(rows) // SHARED_PART)))
    found = pool.map(functools.partial(_finest_part, machine, toolpath, settings), parts)
    return [r for part in found for r in part]


def _finest_part(machine, toolpath, settings: ResolutionSettings, rows) -> list[RowReport]:
    path = PathPoses(machine, toolpath)
    return search_rows(StateSpace(machine, path, settings.finest(machine.geometry.r)), rows)


def _search(space: StateSpace, rows: np.ndarray, hear) -> list[RowReport]:
    path = space.path
    machine_mode = constraints.machine_mode(space.machine)
    out = []
    for start in range(0, len(rows), SEARCH_BLOCK):
        chunk = rows[start:start + SEARCH_BLOCK]
        pins = None if path.pinned is None else path.pinned[chunk]
        grid = space.grid(path.positions[chunk], path.rotations[chunk], pins, modes=True)
        k = len(chunk)
        feasible, modes, pick = _pick(grid, k, machine_mode)
        margin = grid.either.reshape(k, -1).max(axis=1)
        jt, ia = np.unravel_index(pick, grid.score.shape[1:])
        taus = grid.taus[jt]
        if pins is not None:
            taus = np.where(np.isnan(pins), taus, pins)
        poses = path.platform_poses(path.positions[chunk], path.rotations[chunk], taus)
        values = constraints.evaluate_constraints(space.machine, poses, space.alphas[ia][:, None])
        for r in range(k):
            out.append(RowReport(int(chunk[r]), bool(feasible[r]), float(space.alphas[ia[r]]), float(taus[r]),
                                 float(values.dexterity.kappa_v[r, 0]), float(values.dexterity.kappa_w[r, 0]),
                                 values.violations(r, 0), modes[r], float(margin[r])))
        hear((start + k) / len(rows))
    return out


def singular_crossings(s: np.ndarray, segments: list[SegmentKnots]) -> list[tuple[int, int]]:
    """Row ranges (first, last; 0-based) where knots of a segment have (practically) zero
    dexterity for every state: a singular crossing no choice avoids. s (n,): the samples'
    path parameter."""
    out = []
    for seg in segments:
        singular = seg.summary.best_dex < SINGULAR_DEXTERITY     # (inf where nothing was evaluated)
        for a, b in runs(singular):
            s_seg = s[seg.lo:seg.hi]           # (non-decreasing: the samples inside are a run)
            first = int(np.searchsorted(s_seg, seg.s[a] - 1e-12, side="left"))
            last = int(np.searchsorted(s_seg, seg.s[b - 1] + 1e-12, side="right")) - 1
            if last < first:          # between two samples: name the pair around it
                j = int(np.clip(np.searchsorted(s_seg, seg.s[a]), 1, len(s_seg) - 1))
                first, last = j - 1, j
            out.append((seg.lo + first, seg.lo + last))
    return out


def compare_baselines(space: StateSpace, settings: ResolutionSettings, segments: list[SegmentKnots]) -> dict:
    """Metrics of the chosen solution (its curve at the knots, not the B-spline's control
    points), the per-pose greedy best and the best single fixed alpha, all on the same knots: min and mean dexterity, max |d alpha / ds| (deg per
    length unit) and the travel of L6 and L7. Infeasible knots count as dexterity 0.
    The fixed alpha is one of the settings' grid, which every segment's (finer) grid holds."""
    m = len(space.alphas)
    # the best fixed alpha over the whole path: most feasible knots, then highest mean
    counts = np.zeros(m)
    sums = np.zeros(m)
    for seg in segments:
        best = np.nan_to_num(seg.best_over_tau[:, ::len(seg.alphas) // m], nan=-1.0)
        counts += (best >= 0).sum(axis=0)
        sums += np.clip(best, 0, None).sum(axis=0)
    fixed_index = int(np.lexsort((sums, counts))[-1])
    choices = {"chosen": [], "greedy": [], "fixed_alpha": []}
    for seg in segments:
        k = len(seg.s)
        summary = seg.summary
        jt, ia = np.unravel_index(summary.greedy, (len(summary.taus), len(seg.alphas)))
        choices["greedy"].append((seg, seg.alphas[ia], summary.taus[jt]))
        column = fixed_index * (len(seg.alphas) // m)
        choices["fixed_alpha"].append((seg, np.full(k, space.alphas[fixed_index]),
                                       summary.taus[summary.tau_at_alpha[:, column]]))
        choices["chosen"].append((seg, *seg.curves(seg.s)))
    out = {name: _metrics(space, settings, parts) for name, parts in choices.items()}
    out["fixed_alpha"]["alpha_deg"] = float(np.degrees(space.alphas[fixed_index]))
    return out


def _metrics(space: StateSpace, settings: ResolutionSettings, parts) -> dict:
    """Metrics of one choice; ``objective`` is the discretised objective of
    :mod:`pmcam.resolve` (None where the choice is infeasible somewhere)."""
    dex_all, w_all, rate, travel6, travel7 = [], [], 0.0, 0.0, 0.0
    objective, feasible = 0.0, True
    lam = settings.lam(space.machine.geometry.r)
    for seg, alpha, tau in parts:
        pinned = seg.frames.pinned
        tau = tau if pinned is None else np.where(np.isnan(pinned), tau, pinned)
        poses = space.path.platform_poses(seg.frames.positions, seg.frames.rotations, tau)
        dex, worst = space.evaluate(poses, alpha[:, None])
        feasible &= bool(np.all(worst[:, 0] >= 0))
        dex = np.where(worst[:, 0] >= 0, dex[:, 0], 0.0)
        ds = np.diff(seg.s)
        dex_all.append(dex)
        w_all.append(trapezoid_weights(ds))
        penalty = (wrap_angle(np.diff(alpha)) ** 2
                   + settings.torsion_weight * wrap_angle(np.diff(tau)) ** 2)
        objective += float(np.sum(w_all[-1] * dex) - lam * np.sum(penalty / np.maximum(ds, 1e-300)))
        if len(ds):
            dalpha = np.abs(wrap_angle(np.diff(alpha)))
            rate = max(rate, float(np.max(dalpha / np.maximum(ds, 1e-300))))
            act = inverse_kinematics(space.machine.geometry, poses, alpha[:, None]).actuators[:, 0]
            travel6 += float(np.nansum(np.abs(np.diff(act[:, 5]))))
            travel7 += float(np.nansum(np.abs(np.diff(act[:, 6]))))
    dex = np.concatenate(dex_all)
    w = np.concatenate(w_all)
    return {"min_dexterity": float(dex.min()),
            "mean_dexterity": float(np.sum(dex * w) / np.sum(w)) if np.sum(w) > 0 else float(dex.mean()),
            "max_dalpha_ds_deg": float(np.degrees(rate)),
            "travel_L6": travel6, "travel_L7": travel7,
            "objective": objective if feasible else None}
