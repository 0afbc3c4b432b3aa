"""The filtered optimum (pmcam.timing.filtered): the moving average's exact derivatives,
its window, and the fast way through a stretch that takes it."""

import numpy as np
import pytest

from pmcam.machine.rest import load_machine
from pmcam.timing import TimingSettings
from pmcam.timing.filtered import Profile, filtered, filtered_samples, smallest_window
from pmcam.timing.path_timing import _Stretch, time_stretch


def _trapezoid(length=1.0, v=2.0, a=10.0, k=401):
    """s_dot (k,) of the rest-to-rest trapezoid over [0, length] on k gridpoints."""
    s0 = np.linspace(0.0, length, k)
    sd = np.minimum(v, np.sqrt(2 * a * np.minimum(s0, length - s0)))
    return s0, sd


def test_profile_integrates_its_own_speeds():
    """The profile's s and S at times t agree with the integrals of its s_dot and s."""
    s0, sd = _trapezoid()
    p = Profile(s0, sd)
    t = np.linspace(-0.1, p.duration + 0.2, 20001)
    area, s, v, _ = p.at(t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.diff(s), (v[1:] + v[:-1]) / 2 * dt, atol=2e-6)
    np.testing.assert_allclose(np.diff(area), (s[1:] + s[:-1]) / 2 * dt, atol=1e-8)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0) and v[0] == v[-1] == 0.0
    # the trapezoid's duration: length / v + v / a
    assert p.duration == pytest.approx(1.0 / 2.0 + 2.0 / 10.0, rel=1e-3)


def test_the_average_is_the_window_mean_and_its_derivatives_are_differences():
    s0, sd = _trapezoid()
    p, window = Profile(s0, sd), 0.05
    t = np.linspace(0.0, p.duration + window, 3001)
    s_f, v_f, a_f = filtered(p, window, t)
    for ti, si in zip(t[::300], s_f[::300]):           # the mean of s over [t - T, t]
        tau = np.linspace(ti - window, ti, 4001)
        assert si == pytest.approx(np.trapezoid(p.at(tau)[1], tau) / window, abs=1e-9)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(s_f, dt)[1:-1], v_f[1:-1], atol=1e-4)
    np.testing.assert_allclose(np.gradient(v_f, dt)[2:-2], a_f[2:-2], atol=0.2)
    # starts and ends at rest, lasts a window longer, and never outruns the original's top speed
    assert s_f[0] == 0.0 and s_f[-1] == pytest.approx(1.0) and v_f[0] == pytest.approx(0.0)
    assert v_f[-1] == pytest.approx(0.0, abs=1e-12) and v_f.max() <= 2.0 + 1e-12
    # its jerk: the jump of the original's acceleration (0 to 10) over the window
    jerk = np.diff(a_f) / dt
    assert np.abs(jerk).max() == pytest.approx(10.0 / window, rel=1e-6)


@pytest.mark.parametrize("v, expected", [(2.0, 10.0 / 200.0), (20.0, 2 * 10.0 / 200.0)])
def test_the_smallest_window_is_the_largest_jump_over_the_jerk(v, expected):
    """On a straight line (first order exact), the window is the largest jump of the
    acceleration over the jerk limit: a / j for a trapezoid (0 to a), 2 a / j for a
    triangle (a to -a at the top)."""
    s0, sd = _trapezoid(v=v)
    p = Profile(s0, sd)
    jerk = np.full(7, 200.0)

    def accelerations(t):
        return np.repeat(p.at(t)[3][:, None], 7, axis=1)
    window = smallest_window(p, accelerations, jerk, 2 * 10.0 / 200.0)
    step = 0.125 * 0.1 / 8
    assert expected - step <= window <= expected + step
    t, s, sd_t, sdd = filtered_samples(p, window, 1000.0)
    assert np.all(np.abs(np.diff(sdd)) * 1000.0 <= 200.0 * (1 + 1e-9) * max(1.0, expected / window))
    np.testing.assert_allclose(np.diff(t), 1e-3, atol=1e-12)
    assert s[-1] == 1.0 and sd_t[-1] == 0.0 and sd_t[0] == 0.0


def _line(machine, k=200, length=0.1):
    """A straight stretch in joint space through the machine's rest, on k gridpoints."""
    from pmcam.machine.rest import rest_actuators
    q0 = rest_actuators(machine)
    direction = np.array([1.0, -0.5, 0.3, 0.8, -0.2, 0.4, 0.6])
    s = np.linspace(0.0, length, k)
    return s, q0 + np.outer(s, direction / np.linalg.norm(direction))


def test_a_straight_stretch_takes_the_filter_and_holds_every_limit():
    machine = load_machine("seed")
    settings = TimingSettings()
    s, q = _line(machine)
    sigma = s.copy()
    feed = np.full(len(s), 30.0 / 60.0)
    st = _Stretch(machine, s, q, sigma, feed, np.arange(len(s), dtype=float), settings)
    fast = st.filtered()
    assert fast is not None
    (t, s_t, sd_t, _), (position, velocity, acceleration, ratios) = fast
    act = machine.actuators
    v = np.diff(position, axis=0) * 1000.0
    a = np.diff(v, axis=0) * 1000.0
    j = np.diff(a, axis=0) * 1000.0
    assert np.all(np.abs(v) <= act.velocity_max) and np.all(np.abs(a) <= act.acceleration_max * (1 + 1e-3))
    assert np.all(np.abs(j) <= act.jerk_max * (1 + 1e-3))
    assert np.all(sd_t <= 0.5 * 1.001)                        # the feed (sigma = s)
    # and costs no more than the largest a / j over the velocity- and acceleration-limited optimum
    natural = float(np.max(act.acceleration_max / act.jerk_max))
    assert st.optimum < t[-1] <= st.optimum * 1.01 + natural + 1e-3
    timed = time_stretch(machine, s, q, sigma, feed, np.arange(len(s), dtype=float), settings)
    np.testing.assert_array_equal(timed.samples.position, position)


def test_a_stretch_too_long_for_the_window_search_goes_to_the_jerk_program(monkeypatch):
    """Past MOST_CHECKS check times (the window search's arrays stay small) the stretch is
    timed by the jerk program, within the same limits."""
    import pmcam.timing.filtered as filtered_module
    machine = load_machine("seed")
    s, q = _line(machine)
    feed = np.full(len(s), 30.0 / 60.0)
    rows = np.arange(len(s), dtype=float)
    monkeypatch.setattr(filtered_module, "MOST_CHECKS", 16)
    st = _Stretch(machine, s, q, s.copy(), feed, rows, TimingSettings())
    assert st.filtered() is None
    timed = time_stretch(machine, s, q, s.copy(), feed, rows, TimingSettings())
    j = np.diff(np.asarray(timed.samples.acceleration), axis=0) * 1000.0
    assert np.all(np.abs(j) <= machine.actuators.jerk_max * (1 + 1e-3)) and timed.duration > st.optimum
