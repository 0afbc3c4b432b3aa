"""Workpiece placement (``pmcam setup``): where a part sits on the machine so that its toolpath
can be cut.

A placement is six numbers q = (cx, cy, cz, yaw, tx, ty), the part's centre and turn
(:mod:`pmcam.placement.frame`: the workpiece frame they give, the search box).

The search (:func:`find_placement`) is scipy's differential evolution over the machine's
``[setup]`` bounds (narrowed by the caller), seeded for reproducibility. It scores a placement
on a sample of the cut rows: the share of them feasible on a grid four times sparser than the
resolution's (a proof for those rows: their states are states of the full grid), each row
it misses credited with up to half a row by how near it comes (its largest normalised
margin), ties broken by the smallest of their best dexterities, and the share corrected by
:class:`pmcam.placement.row_bounds.OrientationBound`: the rows whose tool orientation alone the tilt and torsion limits
allow, counted on every row in closed form (the sample estimates only the rows that fail by
their position). The search runs in three stages, each starting from the last one's
population: over the turn of the part alone, by the bound (no inverse kinematics, the
positions spread over their box); then over everything, two thirds of the evaluations,
by the share of 256 rows that the alpha-free constraints allow (the peripheral limbs:
a sixth of the grid's work, and within a point of the feasible share on most parts),
corrected by the bound; then by the score above. The best few placements are then checked on every cut row as ``pmcam
check`` checks rows, and ranked by the rows feasible, then (among those that hold every
row) whether one continuous choice reaches them all, as a setup's rows are resolved
(:func:`pmcam.placement.continuity.plannable_rows`), then the least dexterity, then the mean.

:func:`orientation_limit` is the most rows the tilt and torsion limits allow at any turn of
the part, the bound that no placement's share passes. Several setups, when one placement
cannot hold a toolpath: :mod:`pmcam.placement.setups`; the machine file a placement writes:
:mod:`pmcam.placement.setup_file`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pmcam.machine.model import Machine
from pmcam.batch.executors import mapper
from pmcam.placement.frame import Bounds, bounding_centre, cut_rows, placement_transform
from pmcam.resolve import PathPoses, ResolutionSettings, StateSpace
from pmcam.resolve.diagnostics import check_rows, feasible_rows, finest_shared
from pmcam.placement.row_bounds import OrientationBound, free_rows
from pmcam.toolpath import Toolpath

#: The search's sparse grid, as a multiple of the resolution's steps.
SPARSE = 4


def _sparse(settings: ResolutionSettings) -> ResolutionSettings:
    return dataclasses.replace(settings, alpha_step_deg=settings.alpha_step_deg * SPARSE,
                               torsion_step_deg=settings.torsion_step_deg * SPARSE)


def _best_dexterity(machine: Machine, toolpath: Toolpath, settings: ResolutionSettings,
                    modes: str = "rest") -> np.ndarray:
    """(n,) each row's best dexterity on the settings' grid in the machine's mode (``modes``
    "rest") or in either working mode ("either"), -inf where no state is feasible."""
    return _rows_on_grid(machine, toolpath, settings, modes)[0]


def _rows_on_grid(machine: Machine, toolpath: Toolpath, settings: ResolutionSettings, modes: str):
    """Each row's best dexterity (as :func:`_best_dexterity`) and the largest worst
    normalised margin of its states (>= 0 where feasible; -inf where the tilt or torsion
    limit rules out every state), both (n,)."""
    path = PathPoses(machine, toolpath)
    space = StateSpace(machine, path, settings)
    either = _either(modes)
    best, margin = np.empty(len(toolpath)), np.empty(len(toolpath))
    for a in range(0, len(toolpath), 256):
        grid = space.grid(path.positions[a:a + 256], path.rotations[a:a + 256],
                          None if path.pinned is None else path.pinned[a:a + 256], modes=either)
        worst = grid.either if either else grid.worst
        score = np.where(worst >= 0, np.nan_to_num(grid.dex, nan=0.0), -np.inf) if either else grid.score
        best[a:a + 256] = score.reshape(len(score), -1).max(axis=1)
        margin[a:a + 256] = worst.reshape(len(worst), -1).max(axis=1)
    return best, margin


def _either(modes: str) -> bool:
    if modes not in ("rest", "either"):
        raise ValueError(f"modes must be 'rest' or 'either', got {modes!r}")
    return modes == "either"


def screen_score(q, machine: Machine, middle: Toolpath, centre, tilt_max: float, settings: ResolutionSettings,
                 bound: OrientationBound, in_bound) -> float:
    """The first search's energy: minus the share of the ``middle`` sample (the bound's rows
    ``in_bound``) that :func:`free_rows` allows, corrected by the bound on every row as
    :func:`score` corrects its sample's share."""
    transform = placement_transform(q, centre, tilt_max)
    allowed = bound.allowed(transform[:3, :3])
    free = free_rows(machine.with_workpiece(transform), middle, settings)
    return -float(free.mean() + allowed.mean() - allowed[in_bound].mean())


#: The search's credit for a row it misses by a normalised margin m < 0 is
#: NEAR_MISS_CREDIT * exp(m / NEAR_MISS_SCALE) (a feasible row counts 1): placements that
#: make as many rows feasible are ordered by how near the rest come, so that the search
#: moves across the plateaus of the count. Margins of misses are a few hundredths.
NEAR_MISS_CREDIT = 0.5
NEAR_MISS_SCALE = 0.02


def score(q, machine: Machine, sample: Toolpath, centre, tilt_max: float, settings: ResolutionSettings,
          modes: str = "rest", bound: OrientationBound | None = None, picked=None) -> float:
    """The search's energy (lower is better): minus the sample's feasible share on the sparse
    grid (in ``modes``) with the near misses' credit, less a tie-break below one row's
    worth by the least best dexterity. With ``bound`` (an :class:`OrientationBound` of
    every row asked about, ``picked`` the sample's indices among them) the share is
    corrected by the bound as a control variate: plus the share of all rows whose
    orientation the limits allow, less that share in the sample. That is the sample's
    estimate of the rows that fail by their position alone, and the exact count of those
    that fail by their orientation (an unbiased estimate of the share, and a far better one
    where the orientation binds: the tilt and torsion limits leave 70 to 80 % of a real
    part's rows at most turns of it, and the sample sees a few rows of the difference)."""
    transform = placement_transform(q, centre, tilt_max)
    placed = machine.with_workpiece(transform)
    best, margin = _rows_on_grid(placed, sample, settings, modes)
    ok = np.isfinite(best)
    near = NEAR_MISS_CREDIT * np.exp(np.clip(margin[~ok], -50 * NEAR_MISS_SCALE, 0.0) / NEAR_MISS_SCALE).sum()
    tie = float(np.clip(best[ok].min(), 0.0, 0.999)) if ok.any() else 0.0
    correction = 0.0
    if bound is not None:
        allowed = bound.allowed(transform[:3, :3])
        correction = float(allowed.mean() - allowed[picked].mean())
    return -(ok.sum() + near + 0.5 * tie) / len(sample) - correction


@dataclass
class Placement:
    """A placement and what it does: ``q`` (6,), ``workpiece_in_base`` (4, 4), ``rows`` the
    rows asked about, ``feasible`` (len(rows),) each one's verdict by the full check, the
    least and mean best dexterity of the feasible ones."""
    q: np.ndarray
    workpiece_in_base: np.ndarray
    rows: np.ndarray
    feasible: np.ndarray
    min_dexterity: float
    mean_dexterity: float
    reports: list = field(default_factory=list)     # the infeasible rows' RowReports
    continuous: bool | None = None     # one continuous choice reaches every row (None: not asked)

    @property
    def share(self) -> float:
        return float(self.feasible.mean()) if len(self.feasible) else 0.0

    @property
    def share_either_mode(self) -> float:
        """The share feasible in either working mode (the rows infeasible in the rest's mode
        but feasible in the other count too): a plan cannot use them, a reference model that
        ignores the modes does."""
        other = sum(1 for r in self.reports if r.modes)
        return float((self.feasible.sum() + other) / len(self.feasible)) if len(self.feasible) else 0.0

    def rank(self) -> tuple:
        """The order: the rows feasible, then (where every row is) whether one
        continuous choice reaches them all, then the least and the mean dexterity."""
        return (int(self.feasible.sum()), bool(self.continuous), self.min_dexterity, self.mean_dexterity)


def verify(machine: Machine, toolpath: Toolpath, rows, q, centre, tilt_max, settings: ResolutionSettings,
           detail: bool = True, modes: str = "rest", pool=None) -> Placement:
    """The per-row check of ``rows`` at placement q: with ``detail`` exactly as ``pmcam
    check`` (the rows the sparser grids do not prove searched on the full grid, then on the
    finest where they miss by little, that search shared among ``pool``'s workers (a
    :class:`pmcam.batch.executors.Mapper`) where given, each infeasible row's report kept, with
    the modes it is feasible in); without, the full grid's verdict alone in ``modes`` (for
    ranking candidates)."""
    transform = placement_transform(q, centre, tilt_max)
    placed = machine.with_workpiece(transform)
    sub = toolpath.take(rows)
    path = PathPoses(placed, sub)
    space = StateSpace(placed, path, settings)
    order = np.arange(len(sub))
    reports = []
    if detail:
        shared = pool is not None and pool.workers > 1
        reports = check_rows(space, settings, order,
                             again=functools.partial(finest_shared, pool, placed, sub, settings) if shared else None)
        feasible = np.ones(len(sub), dtype=bool)
        for r in reports:
            feasible[r.row] = r.feasible
    else:
        feasible = feasible_rows(space, settings, order)
        todo = order[~feasible]
        feasible[todo] = np.isfinite(_best_dexterity(placed, sub.take(todo), settings, modes)) if len(todo) else []
    best = _best_dexterity(placed, sub.take(np.flatnonzero(feasible)), _sparse(settings),
                           modes if not detail else "rest") if feasible.any() else []
    best = np.asarray(best)[np.isfinite(best)] if len(best) else np.zeros(0)
    return Placement(np.asarray(q, float), transform, np.asarray(rows), feasible,
                     float(best.min()) if len(best) else 0.0, float(best.mean()) if len(best) else 0.0,
                     [r for r in reports if not r.feasible])


def find_placement(machine: Machine, toolpath: Toolpath, rows=None, bounds: Bounds | None = None,
                   settings: ResolutionSettings = ResolutionSettings(), *, sample: int = 64, seed: int = 0,
                   evaluations: int = 3000, seconds: float | None = None, jobs: int = 1, scheduler: str | None = None,
                   candidates: int = 3, popsize: int = 16, modes: str = "rest", staged: bool = True,
                   progress=None) -> Placement:
    """The best placement for ``rows`` (default: every cut row) within ``bounds`` (module
    docstring). ``evaluations`` bounds the search (the same seed and evaluations, the same
    placement); ``seconds``, where given, stops it sooner on a slow machine, at the price of
    that reproducibility. ``modes``: count the rows feasible in the rest configuration's
    working mode (the default: the rows a plan can cut) or in either mode ("either": the
    count of a model that ignores the modes, to compare searches with; the result's
    ``share_either_mode``). ``progress`` is called with (evaluations done, evaluations at most)."""
    from scipy.optimize import differential_evolution

    _either(modes)
    rows = cut_rows(toolpath) if rows is None else np.asarray(rows, dtype=int)
    bounds = bounds or Bounds.of(machine)
    centre = bounding_centre(toolpath, rows)
    where = _spread(len(rows), sample)
    picked = rows[where]
    sparse = _sparse(settings)
    bound = OrientationBound.of(machine, toolpath.take(rows), sparse) if staged else None
    energy = functools.partial(score, machine=machine, sample=toolpath.take(picked), centre=centre,
                               tilt_max=bounds.tilt_max, settings=sparse, modes=modes, bound=bound, picked=where)
    free = bounds.high > bounds.low
    fixed = bounds.low.copy()
    objective = functools.partial(_energy_of, energy, fixed, free)
    started = time.perf_counter()
    # scipy's Sobol start rounds the population up to a power of two
    per_generation = 2 ** math.ceil(math.log2(max(2, popsize * int(free.sum()))))
    screened = round(evaluations * SCREEN_SHARE) if bound is not None else 0
    generations = max(1, (evaluations - screened) // max(per_generation, 1) - 1)
    # the part centred over the machine's axis at the paper's mid height, untilted: a start
    # the search keeps among its candidates, so that it never ends below it
    start = np.clip([0.0, 0.0, 2.1 * machine.geometry.c / 2.0, 0.0, 0.0, 0.0], bounds.low, bounds.high)
    stop = _stopper(per_generation, evaluations, seconds, started, progress)
    if free.any():
        box = list(zip(bounds.low[free], bounds.high[free]))
        common = dict(seed=seed, polish=False, tol=0.0, atol=0.0, updating="deferred", callback=stop)
        with mapper(jobs, scheduler) as pool:
            population, first = _first_population(per_generation, box, seed), _inside(start[free], box)
            if bound is not None:
                population = _screened(machine, toolpath, rows, bound, centre, bounds, fixed, free, sparse, pool,
                                       population, first, box, max(1, screened // per_generation - 1), common)
                first = None
            result = differential_evolution(objective, box, maxiter=generations, init=population, x0=first,
                                            workers=pool.map, **common)
            order = np.argsort(result.population_energies, kind="stable")
            tops = [_full(fixed, free, result.population[i]) for i in order[:candidates]] + [start]
            return _best_of(machine, toolpath, rows, tops, centre, bounds.tilt_max, settings, modes, pool)
    return verify(machine, toolpath, rows, fixed, centre, bounds.tilt_max, settings)


def _spread(n: int, count: int) -> np.ndarray:
    """Indices of ``count`` (at most n) of n rows spread evenly along them, ends included."""
    return np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int))


#: The share of the evaluations that the first search spends (on :func:`screen_score`),
#: and the rows of its sample at most.
SCREEN_SHARE = 2 / 3
MIDDLE_ROWS = 256


def _inside(x, box) -> np.ndarray:
    """x (d,) moved a billionth of the box inwards where it lies on a bound: scipy scales
    x0 to the unit box and refuses it at 1 + 1e-15 (the start clipped onto ``--z 1.85,1.95``
    did that)."""
    low, high = np.array(box, dtype=float).T
    margin = 1e-9 * (high - low)
    return np.clip(x, low + margin, high - margin)


def _first_population(size: int, box, seed: int) -> np.ndarray:
    """A scrambled Sobol population (size, len(box)) over the box, as scipy's own start."""
    from scipy.stats import qmc
    unit = qmc.Sobol(len(box), scramble=True, seed=seed).random(size)
    low, high = np.array(box, dtype=float).T
    return low + unit * (high - low)


#: Generations of the search over the part's turn alone (:func:`_turns`), and the rows
#: (spread along the path) it counts at most.
TURN_GENERATIONS = 20
TURN_ROWS = 1024
#: :func:`orientation_limit`'s search over the turn: its population and generations.
LIMIT_POPULATION = 96
LIMIT_GENERATIONS = 60


def _turns(bound: OrientationBound, centre, bounds: Bounds, fixed, free, size: int, seed: int,
           rows=None, generations: int = TURN_GENERATIONS, workers=1):
    """The turns of the part (the free ones of yaw, tx, ty) that the tilt and torsion limits
    allow the most rows at, best first: the final population of a search over them alone
    by :class:`OrientationBound` (no inverse kinematics: a millisecond or so an
    evaluation) for ``generations``, counting the bound's ``rows`` (default: TURN_ROWS of
    them spread along the path), each generation mapped by ``workers`` (as scipy's); None
    where no turn is free."""
    from scipy.optimize import differential_evolution
    turn = free.copy()
    turn[:3] = False
    if not turn.any():
        return None
    if rows is None:
        rows = _spread(len(bound.flat), TURN_ROWS)
    energy = functools.partial(_turn_energy, bound, centre, bounds.tilt_max, fixed, turn, rows)
    result = differential_evolution(energy, list(zip(bounds.low[turn], bounds.high[turn])),
                                    popsize=max(1, size // int(turn.sum())),
                                    maxiter=generations, seed=seed, polish=False, tol=0.0, atol=0.0,
                                    init="sobol", updating="deferred", workers=workers)
    return result.population[np.argsort(result.population_energies, kind="stable")]


def orientation_limit(machine: Machine, toolpath: Toolpath, rows=None, bounds: Bounds | None = None,
                      torsion_step_deg: float | None = None, seed: int = 0, generations: int = LIMIT_GENERATIONS):
    """The largest share of ``rows`` (default: every cut row) whose tool orientation the
    tilt and torsion limits allow at some torsion of a grid of ``torsion_step_deg``
    (default: the resolution's), over the turns of the part within ``bounds``, and a
    placement q (6,) at that turn (its position the box's low corner: the bound does not
    depend on it); (None, None) where the file pins some torsion. No placement's share in
    either mode on that grid passes the share at its turn; the turns are searched (by
    :class:`OrientationBound` on every row, no inverse kinematics), not enumerated, so the
    figure is the most that search found (in ``generations`` of it)."""
    rows = cut_rows(toolpath) if rows is None else np.asarray(rows, dtype=int)
    bounds = bounds or Bounds.of(machine)
    settings = ResolutionSettings()
    if torsion_step_deg is not None:
        settings = dataclasses.replace(settings, torsion_step_deg=torsion_step_deg)
    bound = OrientationBound.of(machine, toolpath.take(rows), settings)
    if bound is None:
        return None, None
    centre, q = bounding_centre(toolpath, rows), bounds.low.copy()
    free = bounds.high > bounds.low
    turned = _turns(bound, centre, bounds, q, free, LIMIT_POPULATION, seed, rows=slice(None),
                    generations=generations)
    if turned is not None:
        q[3:][free[3:]] = turned[0]
    return float(bound.allowed(placement_transform(q, centre, bounds.tilt_max)[:3, :3]).mean()), q


def _turn_energy(bound: OrientationBound, centre, tilt_max: float, fixed, turn, rows, x) -> float:
    q = fixed.copy()
    q[turn] = x
    return -float(bound.allowed(placement_transform(q, centre, tilt_max)[:3, :3], rows).mean())


def _energy_of(energy, fixed, free, x):
    q = fixed.copy()
    q[free] = x
    return energy(q)


def _screened(machine, toolpath, rows, bound, centre, bounds, fixed, free, sparse, pool, population, first, box,
              maxiter, common):
    """The first stage of the search: the population turned to the orientation bound's best
    turns, then evolved on the screen's cheap score of the middle rows."""
    from scipy.optimize import differential_evolution

    per_generation = len(population)
    turned = _turns(bound, centre, bounds, fixed, free, per_generation, common["seed"], workers=pool.map)
    if turned is not None:
        population[:, int(free[:3].sum()):] = turned[:per_generation]
    in_bound = _spread(len(rows), MIDDLE_ROWS)
    screen = functools.partial(screen_score, machine=machine, middle=toolpath.take(rows[in_bound]),
                               centre=centre, tilt_max=bounds.tilt_max, settings=sparse, bound=bound,
                               in_bound=in_bound)
    return differential_evolution(functools.partial(_energy_of, screen, fixed, free), box, init=population,
                                  x0=first, maxiter=maxiter, workers=pool.map, **common).population


def _best_of(machine, toolpath, rows, tops, centre, tilt_max, settings, modes, pool) -> Placement:
    """The candidates ``tops`` checked on every row (on the pool), ranked, the winner verified."""
    ranked = pool.map(functools.partial(verify, machine, toolpath, rows, centre=centre, tilt_max=tilt_max,
                                        settings=settings, detail=False, modes=modes), tops)
    whole = [p for p in ranked if p.feasible.all()]
    if len(whole) > 1:          # the next key: one continuous choice through the whole path
        from pmcam.placement.continuity import plannable_rows
        for p in whole:
            placed = machine.with_workpiece(p.workpiece_in_base)
            p.continuous = len(plannable_rows(placed, toolpath, rows, settings)[0]) == len(rows)
    winner = max(ranked, key=lambda p: p.rank())
    return dataclasses.replace(verify(machine, toolpath, rows, winner.q, centre, tilt_max, settings, pool=pool),
                               continuous=winner.continuous)


def _full(fixed, free, x) -> np.ndarray:
    """The placement (6,) with the search's free coordinates ``x`` filled in."""
    q = fixed.copy()
    q[free] = x
    return q


def _stopper(per_generation: int, evaluations: int, seconds, started: float, progress):
    """The search's callback: counts a generation, reports progress, stops past ``seconds``."""
    done = [0]

    def stop(intermediate_result=None):
        done[0] += per_generation
        if progress is not None:
            progress(min(done[0], evaluations), evaluations)
        return seconds is not None and time.perf_counter() - started > seconds
    return stop
