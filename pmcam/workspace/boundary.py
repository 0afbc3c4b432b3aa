"""The boundary of a region of positions, found on a lattice that grows and refines itself.

A region is given by a predicate on positions: ``evaluate(points (p, 3), need (p, g) bool)
-> (p, f) bool``, f flags at once in g groups of f / g (say, one group per workspace kind, its
flags the adaptive and the fixed-alpha workspace in each working mode), so that one
evaluation serves them all; ``need`` says which groups each point needs (the flags of the
others are ignored). Positions are in the machine unit, in the base frame.

The search (:func:`search`):

1. Growth. The lattice points of a start box, ``step`` apart, are evaluated. While some flag
   holds at a point on a face of the box, that face moves out by a quarter of the box's
   extent (at least two steps), and the new points are evaluated, up to ``limit`` (a box no
   region of the machine can leave). A box the user fixed does not grow: the result then
   names the faces that the region runs past.
2. Refinement, ``levels`` times. Each lattice cell whose eight corners disagree on some flag
   of a group is split in two along each axis and its new points are evaluated for that
   group; a cell whose corners agree is taken as uniform for the group, its new points given
   the corners' flags. The final lattice is ``step / 2**levels`` apart.

Each lattice point stands for the cube of side h (the final spacing) around it: a region's
volume is its number of points times h^3, stated with an error of half the volume of its
boundary points (those with a 6-neighbour of the other kind), the band where the true surface
lies. A feature thinner than ``step`` that no corner of the first lattice touches is missed;
that is the resolution the report states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Lattice:
    """Flags (nx, ny, nz, f) bool at the points ``origin + h * (i, j, k)``; ``evaluated``
    (nx, ny, nz) marks the points the predicate was called on (the rest were inferred)."""
    origin: np.ndarray
    h: float
    flags: np.ndarray
    evaluated: np.ndarray
    grown: list = field(default_factory=list)       # faces moved out, in order ("x-", "z+", ...)
    runs_past: list = field(default_factory=list)   # faces of the final box where a flag holds

    @property
    def shape(self) -> tuple:
        return self.flags.shape[:3]

    def points(self) -> np.ndarray:
        """(nx * ny * nz, 3) lattice points, z fastest (C order of the flag arrays)."""
        axes = [self.origin[a] + self.h * np.arange(n) for a, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) the lattice's lowest and highest point."""
        return np.array([self.origin, self.origin + self.h * (np.array(self.shape) - 1)])

    def volume(self, flag: int) -> float:
        return float(self.flags[..., flag].sum() * self.h ** 3)

    def boundary(self, flag: int) -> np.ndarray:
        """(nx, ny, nz) bool: points with a 6-neighbour of the other kind (outside the lattice
        counts as outside the region)."""
        v = np.pad(self.flags[..., flag], 1)
        out = np.zeros(v.shape, dtype=bool)
        for axis in range(3):
            for shift in (1, -1):
                out |= v != np.roll(v, shift, axis=axis)
        return out[1:-1, 1:-1, 1:-1]

    def volume_error(self, flag: int) -> float:
        """Half the volume of the boundary band: the volume's stated error."""
        return float(0.5 * self.boundary(flag).sum() * self.h ** 3)


def _faces(flags: np.ndarray) -> dict:
    """{face: whether some flag holds on it} for the six faces of a (nx, ny, nz, f) block."""
    out = {}
    for axis, name in enumerate("xyz"):
        out[f"{name}-"] = bool(np.take(flags, 0, axis=axis).any())
        out[f"{name}+"] = bool(np.take(flags, -1, axis=axis).any())
    return out


def _evaluate_missing(evaluate, origin, h, flags, known, progress):
    """Evaluate the (point, group) pairs not yet known (``known`` (nx, ny, nz, g)), in place."""
    todo = np.argwhere(~known.all(axis=-1))
    if len(todo):
        need = ~known[tuple(todo.T)]
        values = np.asarray(evaluate(origin + h * todo, need), dtype=bool)
        per = flags.shape[-1] // known.shape[-1]
        current = flags[tuple(todo.T)]
        wanted = np.repeat(need, per, axis=1)
        flags[tuple(todo.T)] = np.where(wanted, values, current)
        known[tuple(todo.T)] = True
        if progress is not None:
            progress(len(todo))


def search(evaluate, box, step: float, nflags: int, *, groups: int = 1, levels: int = 1, grow: bool = True,
           limit=None, progress=None) -> Lattice:
    """The region of :func:`evaluate` (module docstring). ``box`` (2, 3) lowest and highest
    corner of the start box; ``limit`` (2, 3) the box growth stops at; ``progress`` is called
    with the number of points evaluated at each call of ``evaluate``."""
    box = np.asarray(box, dtype=float)
    limit = np.asarray(limit, dtype=float) if limit is not None else None
    origin = box[0].copy()
    counts = np.maximum(2, np.floor((box[1] - box[0]) / step + 1e-9).astype(int) + 1)
    flags = np.zeros((*counts, nflags), dtype=bool)
    known = np.zeros((*counts, groups), dtype=bool)
    grown = []
    while True:
        _evaluate_missing(evaluate, origin, step, flags, known, progress)
        if not grow:
            break
        moved = False
        for face, holds in _faces(flags).items():
            axis, side = "xyz".index(face[0]), face[1]
            if not holds:
                continue
            n = flags.shape[axis]
            add = max(2, int(math.ceil(0.25 * (n - 1))))
            if limit is not None:
                room = (origin[axis] - limit[0, axis] if side == "-"
                        else limit[1, axis] - (origin[axis] + step * (n - 1)))
                add = min(add, int(math.floor(room / step + 1e-9)))
            if add <= 0:
                continue
            pad = [(0, 0)] * 4
            pad[axis] = (add, 0) if side == "-" else (0, add)
            flags = np.pad(flags, pad)
            known = np.pad(known, pad)
            if side == "-":
                origin[axis] -= add * step
            grown.append(face)
            moved = True
        if not moved:
            break
    evaluated = known.all(axis=-1)
    h = step
    for _ in range(levels):
        flags, evaluated, known = _refine(flags, evaluated, groups)
        h /= 2
        missing = ~known.all(axis=-1)
        _evaluate_missing(evaluate, origin, h, flags, known, progress)
        evaluated |= missing
    runs_past = [face for face, holds in _faces(flags).items() if holds]
    return Lattice(origin, h, flags, evaluated, grown, runs_past)


def _refine(flags: np.ndarray, evaluated: np.ndarray, groups: int):
    """Halve the spacing: (flags, evaluated, known (..., groups)) on the finer lattice, each
    group's points known where its cells are uniform (inferred from their corners), not
    known where they are mixed."""
    n = np.array(flags.shape[:3])
    fine = 2 * (n - 1) + 1
    # a cell is mixed for a group when its 8 corners disagree on some flag of the group
    lo = hi = flags[:-1, :-1, :-1]
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                corner = flags[dx:n[0] - 1 + dx, dy:n[1] - 1 + dy, dz:n[2] - 1 + dz]
                lo, hi = lo & corner, hi | corner
    mixed = (lo != hi).reshape(*(n - 1), groups, -1).any(axis=-1)
    # each fine point's containing cells: indices (q - 1) // 2 and q // 2 along each axis
    index = [[np.clip((np.arange(m) - 1) // 2, 0, k - 2), np.clip(np.arange(m) // 2, 0, k - 2)]
             for m, k in zip(fine, n)]
    in_mixed = np.zeros((*fine, groups), dtype=bool)
    for ix in index[0]:
        for iy in index[1]:
            for iz in index[2]:
                in_mixed |= mixed[np.ix_(ix, iy, iz)]
    # values from the nearest lower corner (exact for uniform cells and for old points)
    nearest = [np.minimum(np.arange(m) // 2, k - 1) for m, k in zip(fine, n)]
    out = flags[np.ix_(*nearest)]
    old = np.zeros(tuple(fine), dtype=bool)
    old[::2, ::2, ::2] = True
    was_evaluated = np.zeros(tuple(fine), dtype=bool)
    was_evaluated[::2, ::2, ::2] = evaluated
    known = old[..., None] | ~in_mixed
    out = out & np.repeat(known, flags.shape[-1] // groups, axis=-1)
    return out, was_evaluated, known
