"""The bridge to toppra: the velocity- and acceleration-limited optimum along a path.

The path is the actuator spline ``q(s)`` (7 DOF) over the path parameter s with an eighth,
virtual DOF: the TCP arc length sigma(s), whose velocity limit is the feed, so
``|dp/dt| = sigma' s_dot <= feed``. TOPP-RA gives the optimum ``s_dot`` on the gridpoints:

    |q_i'(s) s_dot| <= v_i,   |q_i'(s) s_ddot + q_i''(s) s_dot^2| <= a_i,   sigma'(s) s_dot <= f(s)

Feeds are per second here; ``inf`` marks a gridpoint without a feed (a positioning path).
toppra fails quietly (it returns None); :func:`toppra_failure` turns that into our error.
"""

from __future__ import annotations

import functools

import numpy as np

from pmcam.errors import RefusedError
from pmcam.machine.model import ACTUATOR_NAMES, Machine

#: What toppra gets for a limit that does not bind (it needs finite numbers).
UNBOUNDED = 1e12
#: Index of the feed among the binding limits (0..6 velocity, 7..13 acceleration).
FEED_LIMIT = 14


@functools.lru_cache(maxsize=64)
def _acceleration_constraint(amax: tuple):
    """toppra's acceleration constraint for the 7 actuators' limits amax and the unbounded
    eighth DOF. It holds only the limits (the path comes with each use), and building one
    formats every limit into a description (about 1 ms), so one serves every call."""
    import toppra.constraint as constraint
    return constraint.JointAccelerationConstraint(
        np.vstack([np.column_stack([-np.array(amax), np.array(amax)]), [[-UNBOUNDED, UNBOUNDED]]]))


def toppra(path, s0, feed, vmax, amax):
    """TOPP-RA on the 8-DOF path (7 actuators, then the TCP arc length with the feed as its
    velocity limit) over the gridpoints s0 (k,); feed (k,) per second, inf for none.
    Returns the instance and s_dot (k,) (None where toppra found no parameterisation)."""
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    feed_limit = np.where(np.isfinite(feed), feed, UNBOUNDED)

    def velocity_limits(x):
        i = min(max(int(np.searchsorted(s0, x, side="left")), 1), len(s0) - 1)
        lim = np.full((8, 2), [-UNBOUNDED, UNBOUNDED])
        lim[:7, 0], lim[:7, 1] = -vmax, vmax
        lim[7, 1] = feed_limit[i]
        return lim
    instance = algo.TOPPRA([constraint.JointVelocityConstraintVarying(velocity_limits),
                            _acceleration_constraint(tuple(np.asarray(amax, dtype=float).tolist()))], path, gridpoints=s0,
                           parametrizer="ParametrizeConstAccel")
    _, sd, _, _ = instance.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):
        return instance, None
    return instance, np.maximum(sd, 0.0)


def optimum_duration(machine: Machine, path, s0, feed) -> float:
    """Duration (s) of the velocity- and acceleration-limited optimum at the full limits
    (the reference the jerk-limited trajectory is measured against)."""
    _, sd = toppra(path, s0, feed, machine.actuators.velocity_max, machine.actuators.acceleration_max)
    if sd is None:
        return float("nan")
    return float(np.sum(2.0 * np.diff(s0) / np.maximum(sd[:-1] + sd[1:], 1e-300)))


def toppra_failure(machine: Machine, instance, path, s0, rows) -> RefusedError:
    """Turn toppra's quiet failure into an error naming the region and the tightest limit."""
    try:
        sets = instance.compute_controllable_sets(0.0, 0.0)
        empty = np.flatnonzero(~np.isfinite(sets).all(axis=1) | (sets[:, 1] < sets[:, 0]))
    except Exception:  # noqa: BLE001 - toppra raises assorted errors here; the report stands
        empty = np.zeros(0, dtype=int)
    at = int(empty[-1]) if empty.size else 0
    d1 = np.abs(path(np.array([s0[at]]), 1)[0, :7])
    ratios = np.concatenate([d1 / machine.actuators.velocity_max,
                             np.abs(path(np.array([s0[at]]), 2)[0, :7]) / machine.actuators.acceleration_max])
    k = int(np.argmax(ratios))
    limit = f"{ACTUATOR_NAMES[k % 7]} {'velocity' if k < 7 else 'acceleration'}"
    row = rows[min(at, len(rows) - 1)]
    where = f"around row {int(row) + 1}" if np.isfinite(row) else "on a positioning move"
    return RefusedError(f"toppra found no time parameterisation {where} "
                        f"(path parameter {s0[at]:.6g}): the controllable set is empty there; "
                        f"the tightest limit is {limit}")


def binding_limits(machine: Machine, path, s0, sd, feed, margin: float) -> np.ndarray:
    """At each gridpoint (k,), which limit binds: 0..6 actuator velocity, 7..13
    acceleration, FEED_LIMIT the feed (the TCP runs at the commanded feed)."""
    d1 = path(s0, 1)
    d2 = path(s0, 2)
    sdd = np.zeros_like(sd)
    ds = np.diff(s0)
    sdd[:-1] = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * np.maximum(ds, 1e-300))
    sdd[-1] = sdd[-2] if len(sdd) > 1 else 0.0
    vel = np.abs(d1[:, :7] * sd[:, None]) / (machine.actuators.velocity_max * margin)
    acc = np.abs(d1[:, :7] * sdd[:, None] + d2[:, :7] * sd[:, None] ** 2) / (
        machine.actuators.acceleration_max * margin)
    fed = np.isfinite(feed)
    share = np.where(fed, d1[:, 7] * sd / np.where(fed, feed, 1.0), 0.0)
    return np.argmax(np.column_stack([vel, acc, share]), axis=1)
