"""The whole usable workspace of a machine, with its boundary: every kind of
:mod:`.kinds` searched at once on one lattice (:mod:`.boundary`), so that the kinds share
their points and nest exactly.

Positions in the machine unit, base frame; volumes in the unit cubed. The best fixed alpha of
each kind is the alpha of the alpha grid at which the kind holds at the most points of a pilot
lattice over the paper's box (x, y in [-0.4, 0.4], z in [1.9, 2.3], scaled by the machine's
size), which lies inside the workspace of ``seed``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pmcam.machine.model import Machine
from pmcam.batch.executors import mapper
from pmcam.workspace.boundary import Lattice, search
from pmcam.workspace.kinds import FLAGS, Kind, best_fixed_alpha, default_kinds, kind_flags
from pmcam.workspace.pose_grid import axis_values


@dataclass(frozen=True)
class SurveySettings:
    """What the survey samples. ``step`` the first lattice's spacing (default 0.2 of the
    machine's size, R / 1.5 of ``seed``), refined ``levels`` times near the boundary; ``box``
    ((2, 3) lowest and highest corner) a start box that then does not grow (default: the
    paper's box, grown); ``orientation_step_deg`` the maximal kind's orientation grid;
    ``constant`` ((c, 3) tilt, azimuth, torsion deg) and ``total`` ((t, 3)) the other kinds'
    orientations (defaults in :func:`.kinds.default_kinds`)."""
    step: float | None = None
    levels: int = 1
    box: tuple | None = None
    alpha_step_deg: float = 10.0
    orientation_step_deg: float = 30.0
    constant: tuple | None = None
    total: tuple | None = None
    jobs: int = 1
    scheduler: str | None = None


@dataclass
class Survey:
    machine: str
    settings: SurveySettings
    kinds: list
    alphas: np.ndarray             # (m,) rad
    fixed: list                    # per kind, the index of its best fixed alpha
    lattice: Lattice               # flags (nx, ny, nz, 7 * kinds): FLAGS of each kind in turn
    evaluated: int                 # positions the predicates were called on
    seconds: float
    grown: bool = True

    def flag(self, kind: int, name: str) -> int:
        return len(FLAGS) * kind + FLAGS.index(name)

    def summary(self) -> dict:
        lat = self.lattice
        kinds = {}
        for i, kind in enumerate(self.kinds):
            entry = {"label": kind.label, "orientations": len(kind.orientations),
                     "fixed_alpha_deg": float(np.degrees(self.alphas[self.fixed[i]]))}
            for name in FLAGS:
                f = self.flag(i, name)
                entry[name] = {"volume": lat.volume(f), "error": lat.volume_error(f)}
            fixed = entry["fixed_alpha"]["volume"]
            entry["adaptive_over_fixed"] = entry["adaptive"]["volume"] / fixed if fixed > 0 else None
            extent = _extent(lat, self.flag(i, "adaptive"))
            entry["extent"] = extent
            kinds[kind.name] = entry
        return {"machine": self.machine, "resolution": lat.h, "first_step": lat.h * 2 ** self.settings.levels,
                "levels": self.settings.levels, "alpha_step_deg": self.settings.alpha_step_deg,
                "box": lat.bounds.tolist(), "box_grown": self.grown, "faces_grown": lat.grown,
                "runs_past_box": lat.runs_past, "positions_evaluated": self.evaluated,
                "lattice_points": int(np.prod(lat.shape)), "seconds": self.seconds, "kinds": kinds}


def _extent(lattice: Lattice, flag: int):
    """[[x, y, z] lowest, [x, y, z] highest] of a region's points, or None if empty."""
    at = np.argwhere(lattice.flags[..., flag])
    if not len(at):
        return None
    return (lattice.origin + lattice.h * np.array([at.min(axis=0), at.max(axis=0)])).tolist()


def paper_box(machine: Machine) -> np.ndarray:
    """(2, 3) the paper's box, scaled by the machine's size."""
    size, height = machine.geometry.R / 1.5, machine.geometry.c / 2.0
    return np.array([[-0.4 * size, -0.4 * size, 1.9 * height], [0.4 * size, 0.4 * size, 2.3 * height]])


def reach(machine: Machine) -> np.ndarray:
    """(2, 3) a box no feasible position leaves: the platform centre within R + a + r of the
    axis, its height within the strokes and the limbs' lengths."""
    g, act = machine.geometry, machine.actuators
    side = g.R + g.a + g.r
    return np.array([[-side, -side, float(np.min(act.stroke_min)) - g.r - g.b],
                     [side, side, float(np.max(act.stroke_max)) + g.a + g.r + g.b]])


def _flags(machine, kinds, alphas, fixed, points, need) -> np.ndarray:
    """(p, 7 * kinds) flags of every kind at the points (p, 3) that need it (need (p, kinds))."""
    out = np.zeros((len(points), len(FLAGS) * len(kinds)), dtype=bool)
    for i, (kind, f) in enumerate(zip(kinds, fixed)):
        at = np.flatnonzero(need[:, i])
        if len(at):
            out[at, len(FLAGS) * i:len(FLAGS) * (i + 1)] = kind_flags(machine, kind, points[at], alphas, f)
    return out


def survey(machine: Machine, settings: SurveySettings = SurveySettings(), progress=None) -> Survey:
    """Search every kind's region (module docstring). ``progress`` is called with the number
    of positions evaluated so far."""
    import functools

    started = time.perf_counter()
    size = machine.geometry.R / 1.5
    step = settings.step or 0.2 * size
    if abs(360.0 / settings.alpha_step_deg - round(360.0 / settings.alpha_step_deg)) > 1e-9:
        raise ValueError(f"the alpha step must divide 360, got {settings.alpha_step_deg}")
    alphas = np.radians(np.arange(-180.0, 180.0, settings.alpha_step_deg))
    kinds: list[Kind] = default_kinds(machine, settings.orientation_step_deg, settings.constant, settings.total)
    box = paper_box(machine)
    pilot = np.stack(np.meshgrid(*[axis_values(box[0, a], box[1, a], 0.2 * size) for a in range(3)], indexing="ij"),
                     axis=-1).reshape(-1, 3)
    fixed = [best_fixed_alpha(machine, k, pilot, alphas) for k in kinds]
    work = functools.partial(_flags, machine, kinds, alphas, fixed)
    done = [0]

    def counted(n):
        done[0] += n
        if progress is not None:
            progress(done[0])
    with mapper(settings.jobs, settings.scheduler) as pool:
        def evaluate(points, need):
            if pool.workers <= 1:
                return work(points, need)
            k = max(1, min(len(points) // 32, 4 * pool.workers))
            return np.concatenate(pool.map(work, np.array_split(points, k), np.array_split(need, k)))
        start = np.asarray(settings.box, dtype=float) if settings.box is not None else box
        lattice = search(evaluate, start, step, len(FLAGS) * len(kinds), groups=len(kinds), levels=settings.levels,
                         grow=settings.box is None, limit=reach(machine), progress=counted)
    return Survey(machine.name, settings, kinds, alphas, fixed, lattice, done[0],
                  time.perf_counter() - started, grown=settings.box is None)


def sections(survey: Survey, kind: int, heights, name: str = "adaptive") -> list[tuple]:
    """Sections of a kind's region (flag ``name``) at given heights: (z, x (nx,), y (ny,),
    region (ny, nx) bool) at the lattice plane nearest each height."""
    lat = survey.lattice
    f = survey.flag(kind, name)
    x = lat.origin[0] + lat.h * np.arange(lat.shape[0])
    y = lat.origin[1] + lat.h * np.arange(lat.shape[1])
    out = []
    for z in heights:
        k = int(np.clip(round((z - lat.origin[2]) / lat.h), 0, lat.shape[2] - 1))
        out.append((float(lat.origin[2] + k * lat.h), x, y, lat.flags[:, :, k, f].T))
    return out


def resolution_statement(survey: Survey) -> str:
    lat = survey.lattice
    return (f"lattice {lat.h:g} (first {lat.h * 2 ** survey.settings.levels:g}, refined {survey.settings.levels} "
            f"time(s) near the boundary); alpha every {survey.settings.alpha_step_deg:g} deg; a region thinner "
            f"than {lat.h * 2 ** survey.settings.levels:g} that no first-lattice point touches can be missed")

