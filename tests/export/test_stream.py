"""The servo stream's checks: spacing, rest at both ends, and LinuxCNC limit3's own
pass-through test, each where it must and must not hold."""

import numpy as np
import pytest

from pmcam.errors import RefusedError
from pmcam.timing import Samples
from pmcam.export import ServoStream, limiter_check, limiter_passes, peak_shares, refuse_limited, servo_stream

NAMES = tuple(f"L{i}" for i in range(1, 8))
T = 1e-3


def ramp(vpeak, seconds=1.0):
    """Rest-to-rest cosine moves of all joints, peak velocity vpeak (mm/s)."""
    t = np.arange(0.0, seconds + T / 2, T)
    s = (1 - np.cos(np.pi * t / seconds)) / 2                   # peak ds/dt = pi / (2 seconds)
    amplitude = vpeak * 2 * seconds / np.pi
    return t, 1.0 + np.arange(7) * 0.1 + amplitude * s[:, None]


def test_a_stream_within_its_limits_passes_and_one_over_them_is_named_at_its_first_sample():
    t, x = ramp(4.0)
    stream = ServoStream(T, x, NAMES, "mm", 0)
    assert limiter_check(stream, np.full(7, 5.0), np.full(7, 50.0)) == []
    over = limiter_check(stream, np.array([5.0, 5.0, 3.9, 5, 5, 5, 5]), np.full(7, 50.0))
    v = np.diff(x[:, 2]) / T
    assert [(c.joint, c.limit) for c in over] == [(2, "velocity")]
    assert over[0].sample == int(np.flatnonzero(np.abs(v) > 3.9)[0]) + 1
    with pytest.raises(RefusedError, match=r"the stream would be limited by the controller: L3 at t = 0\.\d+ s "
                                           r"\(velocity 3\.9\d* against 3\.9 mm/s\)"):
        refuse_limited(stream, over, "the stream")


def test_an_acceleration_step_is_caught_where_the_velocity_jumps():
    x = np.zeros((50, 7))
    x[20:, 0] = (np.arange(30) + 1) * 0.004              # 4 mm/s from sample 20: a jump of 4000 mm/s^2
    passes = limiter_passes(x, T, np.full(7, 5.0), np.full(7, 50.0))
    assert np.flatnonzero(~passes[:, 0]).tolist()[0] == 20
    assert passes[:, 1:].all()
    assert limiter_passes(x, T, np.full(7, 5.0), np.full(7, 4001.0))[:, 0].all()


def test_the_limiters_boundary_is_its_own_arithmetic():
    """A velocity exactly at the limit passes; one ulp of position beyond it does not."""
    x = np.zeros((4, 7))
    x[2, 0] = 0.0
    x[3, 0] = 50.0 * T * T                   # acceleration exactly amax over one period
    vmax, amax = np.full(7, 5.0), np.full(7, 50.0)
    assert limiter_passes(x, T, vmax, amax)[3, 0]
    x[3, 0] = np.nextafter(x[3, 0], 1.0) * (1 + 1e-12)
    assert not limiter_passes(x, T, vmax, amax)[3, 0]


def test_peak_shares_are_the_finite_differences_against_the_limits():
    t, x = ramp(4.0)
    v, a = peak_shares(ServoStream(T, x, NAMES, "mm", 0), np.full(7, 5.0), np.full(7, 50.0))
    assert v == pytest.approx(np.full(7, 0.8), rel=1e-5)
    assert a == pytest.approx(np.full(7, 4.0 * np.pi / 50.0), rel=1e-3)   # a peak = vpeak pi / seconds


def test_servo_stream_holds_rest_at_the_end_and_refuses_what_does_not_start_or_end_there():
    t, x = ramp(4.0)
    x = np.concatenate([x, x[::-1]])             # there and back: rest at both ends
    t = np.arange(len(x)) * T
    rest = x[0].copy()
    x[-1] += 1e-12
    v = np.gradient(x, T, axis=0)
    stream = servo_stream(Samples(t, x, v, v, t), T, rest, NAMES, "mm", 7)
    assert np.array_equal(stream.position[-1], rest) and stream.start_ns == 7 and stream.period_ns == 1_000_000
    assert np.array_equal(stream.velocity[:-1], v[:-1]) and not stream.velocity[-1].any()
    with pytest.raises(RefusedError, match="first sample is not the rest configuration: L1 is 1.001, rest 1"):
        servo_stream(Samples(t, x + np.array([1e-3] + [0] * 6), v, v, t), T, rest, NAMES, "mm", 0)
    with pytest.raises(RefusedError, match="not 0.5 ms apart"):
        servo_stream(Samples(t, x, v, v, t), 5e-4, rest, NAMES, "mm", 0)
