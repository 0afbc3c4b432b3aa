"""Positioning moves planned in the machine's configuration space with OMPL.

Configuration (7,): the platform position x, y, z (base frame, length unit), its tilt
theta and torsion tau (rad, within the machine's limits), its tilt azimuth phi and the
centre-limb angle alpha (rad; both wrap, SO(2)). The platform pose is
``R = Rz(phi) Ry(theta) Rz(tau - phi)`` (docs/model.md).

A state is valid where every workspace constraint of :mod:`pmcam.machine.constraints` holds,
the working mode included, so a move never leaves the rest configuration's mode. An
edge is valid where the states interpolated along it (positions and tilt and torsion
linearly, phi and alpha the short way round, as OMPL interpolates) at most
``MOTION_STEP_R * r`` apart (rotations weighted by the platform radius r) are all valid:
one batch of constraint evaluations per edge. Where the straight edge from start to goal
is valid it is the path; else OMPL's RRT-Connect (its range RANGE_R * r, at most
PLAN_CHECKS edge checks) finds one, its simplifier shortens and smooths it
(``simplifyMax``: to completion, not for a time), and the path is timed on points between
its corners. OMPL's generator is seeded afresh before every move, and the search is
bounded by a count, not a time, so the same move is planned the same way whatever was
planned before it in the process (a batch, a test run) and however busy the machine is.
"""

from __future__ import annotations

import gc
import itertools
import math

import numpy as np

from pmcam.machine.state_check import StateChecker
from pmcam.machine.frames import torsion, wrap_angle
from pmcam.machine.model import Machine

#: OMPL's random number generator seed, set before every move.
SEED = 20261216
#: Edge checks RRT-Connect may make before it gives up (it stops at its first path, so the
#: budget does not change a path it finds). A count, not a time, so that whether a move is
#: found does not depend on the machine's speed or load: with a limit of 10 s, a move of a
#: setup of the LinuxCNC boat was found on a quiet machine and refused under load (1,841
#: checks in its 10 s there; it is found at the 3,091st). About 300 checks a second on the
#: quiet 2-core machine, 200 under load: the budget is about 20 to 30 s.
PLAN_CHECKS = 6000
#: Polls of the termination condition allowed per check of the budget: a guard for a wait
#: that makes no check (RRT-Connect polls about once an iteration, which checks an edge).
POLLS_PER_CHECK = 20
#: States along an edge are checked at most this many platform radii apart, every
#: COARSE_FIRST-th first (an invalid edge is usually found there); the path is timed on
#: points about TIMING_STEP_R * r apart.
MOTION_STEP_R, COARSE_FIRST, TIMING_STEP_R = 1 / 200, 16, 1 / 50
#: The searched box reaches this share of the link length c beyond the move's ends.
BOX_MARGIN_C = 0.5
#: RRT-Connect's range (the longest step its trees take), in platform radii r. OMPL's
#: default, a fifth of the space's extent (1.7, or 3.4 r, on the boat's first move), steps over
#: the narrow passages of real parts' moves: of the 22 moves (not straight) of the setups
#: of the NX variable axis and the tilted LinuxCNC boat, it found 14 within 10 s each, a
#: range of 2 r 18, a range of r all 22 (in 1 to 9 s).
RANGE_R = 1.0

def _ompl():
    """ompl's base, geometric and util modules, its generator seeded afresh with SEED.
    (OMPL logs an error when the seed is set after the first draw, yet reseeds: the
    message is silenced, and tests plan the same move twice in one process.)"""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(SEED)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    return ob, og, ou


def _so2(angle: float) -> float:
    """An angle in OMPL's SO(2) range [-pi, pi)."""
    return float((angle + math.pi) % (2 * math.pi) - math.pi)


def configuration(pose, alpha: float) -> np.ndarray:
    """The configuration (7,) of a platform pose (6,) (ZYZ, rad) and centre-limb angle."""
    pose = np.asarray(pose, dtype=float)
    return np.array([*pose[:3], pose[4], float(torsion(pose[3], pose[5])), _so2(pose[3]), _so2(alpha)])


def poses_of(configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform poses (k, 6) and centre-limb angles (k,) of configurations (k, 7)."""
    phi = configs[:, 5]
    return np.column_stack([configs[:, :3], phi, configs[:, 3], configs[:, 4] - phi]), configs[:, 6]


def interpolated(a: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    """``count`` configurations (count, 7) from a to b, ends included (angles phi and alpha
    the short way round)."""
    u = np.linspace(0.0, 1.0, count)[:, None]
    d = b - a
    d[5:] = wrap_angle(d[5:])
    out = a + u * d
    out[:, 5:] = wrap_angle(out[:, 5:])
    return out


def distance(machine: Machine, a: np.ndarray, b: np.ndarray) -> float:
    """Length (machine unit) of the edge a-b: position, plus r times each angle's change."""
    d = b - a
    d[5:] = wrap_angle(d[5:])
    return float(np.linalg.norm(d[:3]) + machine.geometry.r * np.abs(d[3:]).sum())


class _Space:
    """The OMPL setup of one move: state space, validity, motion check."""

    def __init__(self, machine: Machine, start: np.ndarray, goal: np.ndarray, keep=None):
        ob, og, _ = _ompl()
        self.ob, self.checks = ob, 0
        self.machine, self.keep = machine, keep
        self.checker = StateChecker(machine)
        self.step = MOTION_STEP_R * machine.geometry.r
        space = ob.CompoundStateSpace()
        position = ob.RealVectorStateSpace(3)
        low = np.minimum(start[:3], goal[:3]) - BOX_MARGIN_C * machine.geometry.c
        high = np.maximum(start[:3], goal[:3]) + BOX_MARGIN_C * machine.geometry.c
        bounds = ob.RealVectorBounds(3)
        for i in range(3):
            bounds.setLow(i, float(low[i]))
            bounds.setHigh(i, float(high[i]))
        position.setBounds(bounds)
        angles = ob.RealVectorStateSpace(2)
        limits = ob.RealVectorBounds(2)
        limits.setLow(0, 0.0)
        limits.setHigh(0, machine.tilt_max)
        limits.setLow(1, -machine.torsion_max)
        limits.setHigh(1, machine.torsion_max)
        angles.setBounds(limits)
        r = machine.geometry.r
        for sub, weight in ((position, 1.0), (angles, r), (ob.SO2StateSpace(), r), (ob.SO2StateSpace(), r)):
            space.addSubspace(sub, weight)
        self.space = space
        self.setup = og.SimpleSetup(space)
        self.setup.setStateValidityChecker(lambda state: bool(self.valid(self.config(state)[None])[0]))
        outer = self

        class Motion(ob.MotionValidator):
            def checkMotion(self, s1, s2):
                return outer.valid_edge(outer.config(s1), outer.config(s2))
        self.setup.getSpaceInformation().setMotionValidator(Motion(self.setup.getSpaceInformation()))
        self.start, self.goal = self.state(start), self.state(goal)
        self.setup.setStartAndGoalStates(self.start, self.goal)
        planner = og.RRTConnect(self.setup.getSpaceInformation())
        planner.setRange(RANGE_R * r)
        self.setup.setPlanner(planner)

    def state(self, config: np.ndarray):
        s = self.space.allocState()
        for i in range(3):
            s[0][i] = float(config[i])
        s[1][0], s[1][1] = float(config[3]), float(config[4])
        s[2].value, s[3].value = float(config[5]), float(config[6])
        return s

    @staticmethod
    def config(state) -> np.ndarray:
        return np.array([state[0][0], state[0][1], state[0][2], state[1][0], state[1][1], state[2].value,
                         state[3].value])

    def valid(self, configs: np.ndarray) -> np.ndarray:
        """Every constraint holds at each configuration (k, 7): the compiled check, a state
        at a time with early exit (:mod:`pmcam.machine.state_check`)."""
        poses, alphas = poses_of(configs)
        ok = self.checker.valid(poses, alphas)
        return ok & self.keep(poses) if self.keep is not None else ok

    def dense(self, a: np.ndarray, b: np.ndarray, step: float | None = None) -> np.ndarray:
        step = step or self.step
        return interpolated(a, b, max(2, int(math.ceil(distance(self.machine, a, b) / step)) + 1))

    def solve(self) -> bool:
        """RRT-Connect's search, stopped after PLAN_CHECKS edge checks (polled about once an
        iteration; and after POLLS_PER_CHECK times as many polls, should it wait on
        something that makes no check). An invalid end needs no search."""
        if not self.valid(np.array([self.config(self.start), self.config(self.goal)])).all():
            return False
        self.checks, polls = 0, itertools.count(1)
        return bool(self.setup.solve(self.ob.PlannerTerminationCondition(
            lambda: self.checks >= PLAN_CHECKS or next(polls) >= POLLS_PER_CHECK * PLAN_CHECKS)))

    def valid_edge(self, a: np.ndarray, b: np.ndarray) -> bool:
        self.checks += 1
        states = self.dense(a, b)
        coarse = np.zeros(len(states), dtype=bool)
        coarse[::COARSE_FIRST] = coarse[-1] = True
        return bool(self.valid(states[coarse]).all() and self.valid(states[~coarse]).all())

    def close(self):
        """Release the Python callbacks OMPL holds (else nanobind reports them at exit)."""
        self.setup.setStateValidityChecker(lambda state: True)
        del self.setup, self.start, self.goal, self.space
        gc.collect()


def plan_configurations(machine: Machine, start: np.ndarray, goal: np.ndarray, keep=None) -> np.ndarray | None:
    """A path of configurations (k, 7) from ``start`` to ``goal`` (each (7,)) whose every
    state, MOTION_STEP_R * r apart, is valid (and passes ``keep``, platform poses (k, 6)
    to (k,) bool, where given), given as the simplified path's corners and
    points about TIMING_STEP_R * r apart between them; None where OMPL finds no path
    within PLAN_CHECKS edge checks."""
    space = _Space(machine, start, goal, keep)
    try:
        if space.valid_edge(start, goal):
            # the straight edge is the shortest path there is: what the simplifier makes of
            # any path the planner finds where it is valid (no search needed)
            corners = np.array([start, goal])
        elif not space.solve() or not space.setup.haveExactSolutionPath():
            return None
        else:
            path = space.setup.getSolutionPath()
            # reduce vertices, shortcut, collapse, smooth: to completion, not for a time
            space.setup.getPathSimplifier().simplifyMax(path)
            corners = np.array([space.config(path.getState(i)) for i in range(path.getStateCount())])
    finally:
        space.close()
    corners[0], corners[-1] = start, goal
    edges = list(zip(corners[:-1], corners[1:]))
    if not all(space.valid_edge(a, b) for a, b in edges):
        return None
    step = TIMING_STEP_R * machine.geometry.r
    return np.concatenate([space.dense(a, b, step)[(1 if i else 0):] for i, (a, b) in enumerate(edges)])
