"""The seven actuator positions at a controller's servo period, and what a controller's
own limiter would make of them.

Units: the machine's length unit (the unit its limits are given in), seconds. A stream of
n samples holds ``position`` (n, 7), sample k at ``k * period`` from the plan's start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmcam.errors import RefusedError

#: The first sample may differ from the rest configuration by this much (machine unit)
#: before the stream is refused as not starting at rest (the plan's forward
#: kinematics chain leaves rounding of a few ulps).
REST_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ServoStream:
    """Positions (n, 7) a servo period (s) apart, in ``unit``, joints ``names``;
    ``start_ns``: the plan's start, ns since the epoch (the log's time base); the plan's
    own velocities and accelerations (n, 7) at the samples, where known."""
    period: float
    position: np.ndarray
    names: tuple
    unit: str
    start_ns: int
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None

    @property
    def t(self) -> np.ndarray:
        return np.arange(len(self.position)) * self.period

    @property
    def period_ns(self) -> int:
        return int(round(self.period * 1e9))


def servo_stream(samples, period: float, rest: np.ndarray, names, unit: str, start_ns: int) -> ServoStream:
    """A plan's samples (:class:`pmcam.timing.Samples`) as a stream, after checking that
    they are a period apart and begin at rest; the last sample is set to rest exactly, at
    rest (a controller holds it), after checking it is there."""
    t = np.asarray(samples.t)
    position = np.array(samples.position, dtype=float)
    velocity, acceleration = np.array(samples.velocity, dtype=float), np.array(samples.acceleration, dtype=float)
    steps = np.diff(t)
    if len(t) < 2 or np.max(np.abs(steps - period)) > 1e-9 * max(period, 1.0) + 1e-12:
        raise RefusedError(f"the plan's samples are not {period * 1e3:g} ms apart "
                           f"(steps {steps.min() * 1e3:.6g} to {steps.max() * 1e3:.6g} ms)")
    for at, label in ((0, "first"), (-1, "last")):
        off = np.abs(position[at] - rest)
        if off.max() > REST_TOLERANCE:
            j = int(np.argmax(off))
            raise RefusedError(f"the plan's {label} sample is not the rest configuration: {names[j]} is "
                               f"{position[at, j]:.9g}, rest {rest[j]:.9g}")
    position[-1], velocity[-1], acceleration[-1] = rest, 0.0, 0.0
    return ServoStream(period, position, tuple(names), unit, start_ns, velocity, acceleration)


@dataclass(frozen=True)
class Limited:
    """A sample a limiter would change: its index, the joint, and which limit (the
    velocity or acceleration over the last period, against the limit)."""
    sample: int
    joint: int
    limit: str
    value: float
    bound: float


def limiter_passes(position: np.ndarray, period: float, vmax: np.ndarray, amax: np.ndarray) -> np.ndarray:
    """(n, 7) bools: where LinuxCNC's ``limit3`` passes its input straight through, by
    its own test in its own arithmetic. With the output equal to the input so far, the
    next input passes when it lies within one period's reach: out + v * T with
    v in [max(v_prev - amax T, -vmax), min(v_prev + amax T, vmax)], v_prev the last
    period's velocity. The first two samples pass (``limit3`` is loaded with them)."""
    x = np.asarray(position, dtype=float)
    ok = np.ones(x.shape, dtype=bool)
    if len(x) < 3:
        return ok
    out, old = x[1:-1], x[:-2]
    out_vel = (out - old) / period
    min_vel = np.fmax(out_vel + (-amax) * period, -vmax)
    max_vel = np.fmin(out_vel + amax * period, vmax)
    nxt = x[2:]
    ok[2:] = (nxt <= out + max_vel * period) & (nxt >= out + min_vel * period)
    return ok


def limiter_check(stream: ServoStream, vmax: np.ndarray, amax: np.ndarray) -> list[Limited]:
    """The samples a controller's limiter at ``vmax``, ``amax`` would change (at most one
    per joint, the first), with the velocity or acceleration there."""
    x, T = stream.position, stream.period
    ok = limiter_passes(x, T, vmax, amax)
    found = []
    for j in range(x.shape[1]):
        bad = np.flatnonzero(~ok[:, j])
        if len(bad):
            k = int(bad[0])
            v = (x[k, j] - x[k - 1, j]) / T
            a = (v - (x[k - 1, j] - x[k - 2, j]) / T) / T
            found.append(Limited(k, j, "velocity", v, float(vmax[j])) if abs(v) > vmax[j]
                         else Limited(k, j, "acceleration", a, float(amax[j])))
    return found


def refuse_limited(stream: ServoStream, limited: list[Limited], what: str) -> None:
    """Raise a :class:`RefusedError` naming each joint the limiter would change."""
    if limited:
        parts = [f"{stream.names[c.joint]} at t = {c.sample * stream.period:.6f} s ({c.limit} "
                 f"{c.value:.6g} against {c.bound:g} {stream.unit}/s" + ("^2)" if c.limit == "acceleration" else ")")
                 for c in limited]
        raise RefusedError(f"{what} would be limited by the controller: " + "; ".join(parts))


def peak_shares(stream: ServoStream, vmax: np.ndarray, amax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's largest finite-difference velocity and acceleration over the stream,
    as shares of its limits ((7,), (7,)): what a controller differentiating it sees."""
    v = np.diff(stream.position, axis=0) / stream.period
    a = np.diff(v, axis=0) / stream.period
    vs = np.abs(v).max(axis=0) / vmax if len(v) else np.zeros(len(vmax))
    as_ = np.abs(a).max(axis=0) / amax if len(a) else np.zeros(len(amax))
    return vs, as_
