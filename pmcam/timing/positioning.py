"""Positioning moves: from rest to the first row, between segments at rapids, back to rest.

A move is first tried as ruckig's jerk-limited, time-synchronised move of all seven
actuators (straight in joint space), checked along the way by forward kinematics
against every workspace constraint. One that leaves the workspace is planned in the
machine's configuration space by OMPL (:mod:`pmcam.timing.ompl_moves`), timed jerk-limited
and checked by forward kinematics at every output sample; should that fail, a straight
path in tilt-and-torsion pose coordinates, its centre-limb angle resolved like a
toolpath (either way round the tilt azimuth), or legs through one via pose with the
centre limb turned at a fixed pose where legs meet. Units: seconds, the machine length
unit, rad; poses (6,) platform poses in the base frame.
"""

from __future__ import annotations

import math

import numpy as np

from pmcam.machine.constraints import evaluate_constraints
from pmcam.errors import RefusedError
from pmcam.machine.frames import interpolate_pose, wrap_angle
from pmcam.machine.kinematics import forward_kinematics, inverse_kinematics
from pmcam.machine.model import Machine
from pmcam.resolve import ResolutionSettings, resolve_poses
from pmcam.timing.results import Samples, Timed, TimingSettings
from pmcam.timing.path_timing import ruckig_move, time_path

#: Pose-path samples per platform radius r of travel.
PATH_SAMPLES_PER_R = 100
#: A turn of the centre limb alone is sampled every this many degrees.
TURN_STEP_DEG = 1.0
#: Via poses tried: (tilt change deg, height change in units of c), tilt kept this far
#: (deg) inside its limit.
VIA_OFFSETS = ((0, 0), (10, 0), (20, 0), (0, 0.05), (10, 0.05), (0, -0.05), (-10, 0))
VIA_TILT_MARGIN_DEG = 2.0
#: How far an executed sample may pass a limit, in normalised margin: forward kinematics'
#: round-off and the actuator spline between points on a limit (a state at the torsion
#: limit passes it by about 1e-8 between points; 1e-6 of 60 deg is 6e-5 deg).
FK_SLACK = 1e-6


def check_move(machine: Machine, samples: Samples, start_pose, end_pose, step: int, keep=None):
    """Forward kinematics at every ``step``-th sample of a positioning move (warm-started
    along it, so one after another) and every workspace constraint there (all at once),
    and ``keep`` (platform poses (k, 6) to (k,) bool) where given. Returns (ok, first
    failing sample, the constraint that fails there)."""
    g = machine.geometry
    idx = np.unique(np.append(np.arange(0, len(samples.t), step), len(samples.t) - 1))
    poses, alphas = np.empty((len(idx), 6)), np.empty(len(idx))
    guess = np.asarray(start_pose, dtype=float)
    lost = None                                  # (sample, reason) where FK does not converge
    for n, i in enumerate(idx):
        frac = i / max(len(samples.t) - 1, 1)
        fk = forward_kinematics(g, samples.position[i:i + 1], guess)
        if not fk.converged[0]:
            # restart from the straight-line pose guess once before giving up
            fk = forward_kinematics(g, samples.position[i:i + 1], interpolate_pose(start_pose, end_pose, frac))
            if not fk.converged[0]:
                lost = (int(i), "forward kinematics: " + fk.reason[0])
                poses, alphas, idx = poses[:n], alphas[:n], idx[:n]
                break
        guess = poses[n] = fk.poses[0]
        alphas[n] = fk.alphas[0]
    if not len(poses):                           # (forward kinematics lost at the first sample)
        return False, lost[0], lost[1]
    result = evaluate_constraints(machine, poses, alphas[:, None])
    failing = result.worst[:, 0] < -FK_SLACK
    if keep is not None:
        failing = failing | ~keep(poses)
    if failing.any():
        n = int(np.argmax(failing))
        if result.worst[n, 0] < -FK_SLACK:
            v = result.violations(n, 0)
            return False, int(idx[n]), (v[0]["constraint"] + (f" ({v[0]['pair']})" if "pair" in v[0] else "")) if v else "?"
        return False, int(idx[n]), "retract plane"
    if lost is not None:
        return False, lost[0], lost[1]
    return True, None, None


def _pose_line(machine: Machine, a, b, long_way: bool):
    """Poses (n, 6) straight from pose a to b in position, tilt, tilt azimuth and torsion
    (angles the short way round; the azimuth the long way with ``long_way``), and the
    distance they travel (length unit, rotations weighted by r)."""
    ta, tb = a[3] + a[5], b[3] + b[5]                     # torsion
    d_phi, d_tau = wrap_angle(b[3] - a[3]), wrap_angle(tb - ta)
    if long_way:                                          # sweep the tilt azimuth the other way round
        d_phi -= math.copysign(2 * math.pi, d_phi)
    r = machine.geometry.r
    distance = (np.linalg.norm(b[:3] - a[:3]) + r * (abs(d_phi) * math.sin(max(a[4], b[4])) + abs(b[4] - a[4])
                                                     + abs(d_tau)))
    n = max(3, int(math.ceil(distance / (r / PATH_SAMPLES_PER_R))) + 1)
    u = np.linspace(0.0, 1.0, n)[:, None]
    phi = a[3] + u[:, 0] * d_phi
    tau = ta + u[:, 0] * d_tau
    return np.column_stack([a[:3] + u * (b[:3] - a[:3]), phi, a[4] + u[:, 0] * (b[4] - a[4]), tau - phi]), distance


def timed_move(machine: Machine, s, q, settings: TimingSettings) -> Timed:
    """A positioning path (path parameter s (k,), actuators q (k, 7)) timed rest to rest
    without a feed; its samples cut no row (NaN)."""
    n = len(s)
    timed = time_path(machine, s, q, np.zeros(n), np.full(n, np.inf), np.full(n, np.nan), settings)
    timed.samples.row[:] = np.nan
    return timed


def pose_path_move(machine: Machine, start_pose, start_alpha, end_pose, end_alpha, settings: TimingSettings,
                   resolution_settings: ResolutionSettings, long_way: bool = False) -> Timed | None:
    """A positioning move along a straight path in tilt-and-torsion coordinates
    (:func:`_pose_line`), so the platform sweeps around its cone instead of passing
    through the level pose as the rotation's geodesic may; its centre-limb angle is
    resolved like a toolpath, pinned to the configurations at the ends (an end alpha of
    None leaves that end free). None where no feasible choice exists."""
    a, b = np.asarray(start_pose, dtype=float), np.asarray(end_pose, dtype=float)
    poses, distance = _pose_line(machine, a, b, long_way)
    res = resolve_poses(machine, poses, distance, resolution_settings, (start_alpha, end_alpha))
    if not res.ok:
        return None
    timed = timed_move(machine, res.s, res.actuators, settings)
    timed.alpha_ends = (float(res.alpha[0]), float(res.alpha[-1]))
    return timed


def alpha_move(machine: Machine, pose, alpha_from: float, alpha_to: float, settings: TimingSettings) -> Timed | None:
    """Turn the centre limb alone at a fixed platform pose: L1..L5 stay, the sliders L6, L7
    follow the circle of radius rho from alpha_from to alpha_to, the way round along which
    every angle is feasible. None if neither way is."""
    short = float(wrap_angle(alpha_to - alpha_from))
    for sweep in (short, short - math.copysign(2 * math.pi, short) if short else 0.0):
        n = max(3, int(math.ceil(abs(sweep) / math.radians(TURN_STEP_DEG))) + 1)
        alphas = alpha_from + np.linspace(0.0, sweep, n)
        poses = np.repeat(np.asarray(pose, dtype=float)[None, :], n, axis=0)
        if not evaluate_constraints(machine, poses, alphas[:, None]).feasible.all():
            continue
        if abs(sweep) < 1e-12:
            return None
        q = inverse_kinematics(machine.geometry, poses, alphas[:, None]).actuators[:, 0]
        rho = float(np.hypot(q[0, 5] - q[-1, 5], q[0, 6] - q[-1, 6])) or 1.0
        s = np.abs(alphas - alpha_from) * max(rho, machine.geometry.r)
        return timed_move(machine, s, q, settings)
    return None


def ompl_move(machine: Machine, start_pose, start_alpha, end_pose, end_alpha, settings: TimingSettings,
              keep=None) -> Timed | None:
    """A positioning move planned in configuration space by OMPL
    (:mod:`pmcam.timing.ompl_moves`; ``keep`` a further validity test of platform poses) and
    timed as a path without a feed; None where no path is found."""
    from pmcam.timing.ompl_moves import configuration, distance, plan_configurations, poses_of
    configs = plan_configurations(machine, configuration(start_pose, start_alpha), configuration(end_pose, end_alpha),
                                  keep)
    if configs is None:
        return None
    steps = np.array([distance(machine, a, b) for a, b in zip(configs[:-1], configs[1:])])
    moving = np.concatenate([[True], steps > 1e-12])
    configs, s = configs[moving], np.concatenate([[0.0], np.cumsum(steps[moving[1:]])])
    poses, alphas = poses_of(configs)
    q = inverse_kinematics(machine.geometry, poses, alphas[:, None]).actuators[:, 0]
    return timed_move(machine, s, q, settings)


def positioning(machine: Machine, start_q, start_pose, start_alpha, target_q, target_pose, target_alpha,
                settings: TimingSettings, resolution_settings: ResolutionSettings, label="a positioning move",
                keep=None):
    """The positioning move between two configurations (actuators (7,), poses (6,),
    alpha): its samples, whether it was replaced by a path through feasible poses, and
    its velocity- and acceleration-limited duration (s). ``keep``: platform poses (k, 6)
    to (k,) bool, a further test every sample must pass (a retract plane)."""
    move = ruckig_move(machine, start_q, target_q, settings.rate, margin=settings.margin)
    step = max(1, int(round(settings.check_step * settings.rate)))

    def valid(samples):              # the executed move, by forward kinematics, not the plan
        return check_move(machine, samples, start_pose, target_pose, step, keep)[0]
    if np.allclose(start_q, target_q) or valid(move):
        return move, False, float(move.t[-1])
    planned = ompl_move(machine, start_pose, start_alpha, target_pose, target_alpha, settings, keep)
    if planned is not None and valid(planned.samples):
        return planned.samples, True, planned.optimum
    for long_way in (False, True):
        timed = pose_path_move(machine, start_pose, start_alpha, target_pose, target_alpha, settings,
                               resolution_settings, long_way)
        if timed is not None and valid(timed.samples):
            return timed.samples, True, timed.optimum
    route = _via_route(machine, start_pose, start_alpha, target_pose, target_alpha, settings,
                       resolution_settings, valid)
    if route is not None:
        return route
    from pmcam.timing.ompl_moves import PLAN_CHECKS
    raise RefusedError(f"{label} leaves the workspace in joint space, and no path through feasible "
                       f"states joins its ends: OMPL's search of the configuration space found none in "
                       f"{PLAN_CHECKS:,} edge checks, nor does a path straight in position, tilt and torsion, directly "
                       "or by one via pose, with the centre limb turned where the legs meet")


def _via_poses(machine: Machine, a, b) -> list:
    """None (no via pose) and the via poses tried between poses a and b: the midpoint,
    tilted or raised a little, either way round the tilt azimuth."""
    vias = [None]
    for long_way in (False, True):
        d_phi = wrap_angle(b[3] - a[3])
        if long_way:
            d_phi -= math.copysign(2 * math.pi, d_phi)
        # the torsion halfway, unwrapped from the start's (phi + psi, not wrapped to one turn)
        tau = a[3] + a[5] + wrap_angle(b[3] + b[5] - a[3] - a[5]) / 2
        phi = a[3] + d_phi / 2
        for d_tilt, d_z in VIA_OFFSETS:
            tilt = min((a[4] + b[4]) / 2 + math.radians(d_tilt), machine.tilt_max - math.radians(VIA_TILT_MARGIN_DEG))
            vias.append(np.concatenate([(a[:3] + b[:3]) / 2 + [0, 0, d_z * machine.geometry.c],
                                        [phi, tilt, tau - phi]]))
    return vias


def _legs(machine, stops, settings, resolution_settings) -> list | None:
    """A pose path between each pair of consecutive stops (either way round), or None."""
    legs = []
    for p, q in zip(stops[:-1], stops[1:]):
        leg = None
        for long_way in (False, True):
            leg = pose_path_move(machine, p, None, q, None, settings, resolution_settings, long_way)
            if leg is not None:
                break
        if leg is None:
            return None
        legs.append(leg)
    return legs


def _via_route(machine, start_pose, start_alpha, target_pose, target_alpha, settings, resolution_settings,
               valid=lambda samples: True):
    """Legs of straight tilt-and-torsion pose paths, directly or through one via pose,
    each leg with its own best centre-limb angles, and the centre limb turned at a fixed
    pose wherever consecutive legs meet with different angles. Samples of the first route
    that works and that ``valid`` accepts (the forward-kinematics check of the executed
    samples), with True and its optimum duration, or None."""
    a, b = np.asarray(start_pose, dtype=float), np.asarray(target_pose, dtype=float)
    for via in _via_poses(machine, a, b):
        stops = [a] + ([] if via is None else [via]) + [b]
        legs = _legs(machine, stops, settings, resolution_settings)
        if legs is None:
            continue
        alphas = [start_alpha] + [x for leg in legs for x in leg.alpha_ends] + [target_alpha]
        parts, ok = [], True
        for k, pose in enumerate(stops):
            frm, to = alphas[2 * k], alphas[2 * k + 1]
            if abs(float(wrap_angle(to - frm))) > 1e-9:
                turn = alpha_move(machine, pose, frm, to, settings)
                if turn is None:
                    ok = False
                    break
                parts.append(turn)
            if k < len(legs):
                parts.append(legs[k])
        if ok:
            samples = Samples.concatenate([p.samples for p in parts])
            if valid(samples):
                return samples, True, float(sum(p.optimum for p in parts))
    return None
