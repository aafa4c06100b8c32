"""The user's sampled six-channel disturbance (Scenario.sampled_disturbance): linear
between samples, zero outside, added to D(t) at the RK4 stage times, validated with the
sample named."""

import math

import numpy as np
import pytest

from quadrobust import _core


def params(time, values):
    return _core.SampledDisturbanceParams(time=np.asarray(time, float), values=np.asarray(values, float))


def test_linear_between_samples_zero_outside():
    values = np.arange(18.0).reshape(3, 6)
    d = _core.SampledDisturbance(params([1.0, 2.0, 4.0], values))
    np.testing.assert_array_equal(d.at(0.999), np.zeros(6))
    np.testing.assert_array_equal(d.at(1.0), values[0])
    np.testing.assert_allclose(d.at(1.25), 0.75 * values[0] + 0.25 * values[1], rtol=1e-15)
    np.testing.assert_allclose(d.at(3.0), 0.5 * (values[1] + values[2]), rtol=1e-15)
    np.testing.assert_array_equal(d.at(4.0), values[2])
    np.testing.assert_array_equal(d.at(4.001), np.zeros(6))
    # backwards in time (the cursor restarts) and far ahead (binary search) agree
    np.testing.assert_allclose(d.at(1.5), 0.5 * (values[0] + values[1]), rtol=1e-15)
    t = np.sort(np.random.default_rng(3).uniform(0.0, 100.0, 2000))
    long = _core.SampledDisturbance(params(t, np.outer(np.sin(t), np.ones(6))))
    probe = np.random.default_rng(4).uniform(t[0], t[-1], 300)
    expected = np.interp(probe, t, np.sin(t))
    got = np.array([long.at(x)[0] for x in probe])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_a_constant_series_flies_as_the_constant_periodic_offset_bit_for_bit():
    c = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    base = _core.Scenario.hover()
    base.duration = 1.0
    base.wind = _core.WindParams()
    offset = _core.Scenario(**{n: getattr(base, n) for n in _core.Scenario.field_names})
    offset.periodic = _core.PeriodicDisturbance.constant(c)
    sampled = _core.Scenario(**{n: getattr(base, n) for n in _core.Scenario.field_names})
    sampled.periodic = _core.PeriodicDisturbance()
    sampled.sampled_disturbance = params([0.0, 2.0], [c, c])
    a, b = _core.simulate(offset), _core.simulate(sampled)
    for name in ("position", "euler", "disturbance", "disturbance_estimate", "controls"):
        assert np.asarray(getattr(a, name)).tobytes() == np.asarray(getattr(b, name)).tobytes(), name


def test_a_series_adds_to_the_periodic_disturbance():
    s = _core.Scenario.hover()
    s.duration = 1.0
    s.wind = _core.WindParams()
    plain = _core.simulate(s)
    s.sampled_disturbance = params([0.3, 0.5], [[0.0] * 6, [2.0, 0, 0, 0, 0, 0]])
    pushed = _core.simulate(s)
    d0, d1 = np.asarray(plain.disturbance), np.asarray(pushed.disturbance)
    assert d0[:301].tobytes() == d1[:301].tobytes()  # zero before the series starts
    # the lumped X disturbance carries the ramp (linear in t) at the step times
    k = np.arange(320, 500)
    jump = d1[k, 0] - d0[k, 0]
    np.testing.assert_allclose(jump, 2.0 * (k * 1e-3 - 0.3) / 0.2, atol=0.05)
    assert not np.allclose(d1[501:], d0[501:])  # and the flight differs afterwards


@pytest.mark.parametrize("time, values, message", [
    ([0.0], [[0.0] * 6], r"time has 1 sample"),
    ([0.0, 1.0], [[0.0] * 6], r"values has 1 rows; it must have one per entry of time \(2\)"),
    ([0.0, 0.0], [[0.0] * 6] * 2, r"time\[1\] \(0\) must be > time\[0\]"),
    ([0.0, math.nan], [[0.0] * 6] * 2, r"time\[1\] \(nan\)"),
    ([0.0, 1.0], [[0.0] * 6, [0, 0, math.inf, 0, 0, 0]], r"values\[1, 2\] \(inf\)"),
])
def test_bad_series_are_refused_with_the_sample_named(time, values, message):
    with pytest.raises(ValueError, match="SampledDisturbanceParams." + message):
        params(time, values)
    s = _core.Scenario.hover()
    with pytest.raises(ValueError, match="SampledDisturbanceParams"):
        s.sampled_disturbance = params(time, values)
        s.validate()


def test_values_take_rows_or_flat_and_read_back_flat():
    p = params([0.0, 1.0], np.arange(12.0).reshape(2, 6))
    np.testing.assert_array_equal(p.values, np.arange(12.0))
    p.values = np.arange(12.0) * 2
    np.testing.assert_array_equal(p.values, np.arange(12.0) * 2)
    with pytest.raises(ValueError, match=r"must have shape \(N, 6\) or \(6N,\)"):
        p.values = np.zeros((2, 5))
