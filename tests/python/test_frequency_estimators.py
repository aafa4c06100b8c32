"""Frequency-estimator bindings: SignalFrequencyEstimator (adaptive lattice notch),
RotorSpeedFrequencyEstimator (w0 = ratio x mean rotor speed) and FrequencyLockDetector.

The C++ suite (tests/cpp/observers/test_frequency_*_test.cpp) tests the numerics in depth;
here we check the Python surface (keyword construction, errors naming the field, reprs,
pickling, copies, array shapes) and the research workflow: track() a recorded signal,
with numpy's seeded noise, converges, reports lock on a sinusoid and not on noise, and
repeats exactly for the same seed.
"""

import copy
import math
import pickle

import numpy as np
import pytest

import quadrobust as q

DT = 1e-3


def harmonic_signal(n, seed, noise_std=0.3, w0=15.0):
    """sin(w0 t) + 0.5 sin(2 w0 t + 1) + 0.25 sin(3 w0 t + 2) + N(0, noise_std^2)."""
    t = np.arange(n) * DT
    clean = np.sin(w0 * t) + 0.5 * np.sin(2 * w0 * t + 1.0) + 0.25 * np.sin(3 * w0 * t + 2.0)
    return clean + noise_std * np.random.default_rng(seed).standard_normal(n)


# ---- parameters ---------------------------------------------------------------------


def test_params_defaults_keywords_and_nested_lock():
    p = q.SignalFrequencyEstimatorParams()
    assert (p.initial_frequency, p.min_frequency, p.max_frequency) == (15.0, 10.0, 20.0)
    assert (p.n_harmonics, p.channels, p.notch_bandwidth, p.adaptation_time) == (1, 3, 5.0, 0.5)
    assert isinstance(p.lock, q.FrequencyLockDetectorParams)
    assert (p.lock.lock_ratio, p.lock.unlock_ratio, p.lock.window_time) == (0.6, 0.4, 1.0)
    p2 = q.SignalFrequencyEstimatorParams(channels=1, lock=q.FrequencyLockDetectorParams(window_time=2.0))
    assert p2.channels == 1 and p2.lock.window_time == 2.0
    assert q.RotorSpeedFrequencyEstimatorParams(ratio=2.0).ratio == 2.0
    with pytest.raises(TypeError, match="unexpected keyword 'bandwidth'"):
        q.SignalFrequencyEstimatorParams(bandwidth=3.0)


@pytest.mark.parametrize(
    "cls, field, value, message",
    [
        (q.SignalFrequencyEstimatorParams, "min_frequency", -1.0,
         r"SignalFrequencyEstimatorParams\.min_frequency \(-1\)"),
        (q.SignalFrequencyEstimatorParams, "max_frequency", 5.0, r"max_frequency \(5\) must be > min_frequency"),
        (q.SignalFrequencyEstimatorParams, "initial_frequency", 30.0, r"initial_frequency \(30\) must lie in"),
        (q.SignalFrequencyEstimatorParams, "n_harmonics", 0, r"n_harmonics \(0\) must be in \[1, 8\]"),
        (q.SignalFrequencyEstimatorParams, "channels", 4, r"channels \(4\) must be in \[1, 3\]"),
        (q.SignalFrequencyEstimatorParams, "notch_bandwidth", 0.0, r"notch_bandwidth \(0\)"),
        (q.SignalFrequencyEstimatorParams, "adaptation_time", math.nan, r"adaptation_time \(nan\)"),
        (q.FrequencyLockDetectorParams, "window_time", 0.0, r"FrequencyLockDetectorParams\.window_time \(0\)"),
        (q.FrequencyLockDetectorParams, "lock_ratio", 1.5, r"lock_ratio \(1\.5\)"),
        (q.FrequencyLockDetectorParams, "unlock_ratio", 0.7, r"unlock_ratio \(0\.7\) must be < lock_ratio"),
        (q.FrequencyLockDetectorParams, "min_input_power", -1.0, r"min_input_power \(-1\)"),
        (q.RotorSpeedFrequencyEstimatorParams, "ratio", 0.0,
         r"RotorSpeedFrequencyEstimatorParams\.ratio \(0\)"),
        (q.RotorSpeedFrequencyEstimatorParams, "time_constant", -1.0, r"time_constant \(-1\)"),
        (q.RotorSpeedFrequencyEstimatorParams, "min_frequency", 0.0, r"min_frequency \(0\)"),
        (q.RotorSpeedFrequencyEstimatorParams, "max_frequency", 0.5, r"max_frequency \(0\.5\)"),
    ],
)
def test_bad_params_raise_value_error_naming_the_field(cls, field, value, message):
    with pytest.raises(ValueError, match=message):
        cls(**{field: value})


def test_nested_lock_params_are_validated_and_sampling_rule():
    lock = q.SignalFrequencyEstimatorParams(lock=q.FrequencyLockDetectorParams(lock_ratio=0.2, unlock_ratio=0.1)).lock
    with pytest.raises(ValueError, match=r"FrequencyLockDetectorParams\.unlock_ratio \(0\.3\)"):
        lock.__setstate__({"unlock_ratio": 0.3})
    p = q.SignalFrequencyEstimatorParams()
    p.lock.window_time = -1.0  # the nested object is live; validate() of the owner checks it
    assert p.lock.window_time == -1.0
    with pytest.raises(ValueError, match=r"FrequencyLockDetectorParams\.window_time \(-1\)"):
        p.validate()
    with pytest.raises(ValueError, match=r"FrequencyLockDetectorParams\.window_time \(-1\)"):
        q.SignalFrequencyEstimator(p, DT)
    with pytest.raises(ValueError, match=r"max_frequency \(20\) must keep the top notch"):
        q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(n_harmonics=8), 0.02)
    with pytest.raises(ValueError, match=r"SignalFrequencyEstimator\.dt \(0\)"):
        q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(), 0.0)


@pytest.mark.parametrize(
    "params",
    [
        q.SignalFrequencyEstimatorParams(channels=2, n_harmonics=3,
                                         lock=q.FrequencyLockDetectorParams(window_time=0.5)),
        q.FrequencyLockDetectorParams(lock_ratio=0.7),
        q.RotorSpeedFrequencyEstimatorParams(ratio=0.025, time_constant=0.0),
    ],
)
def test_params_repr_eval_pickle_and_copy_round_trip(params):
    assert eval(repr(params), vars(q)) == params
    assert pickle.loads(pickle.dumps(params)) == params
    assert copy.deepcopy(params) == params


# ---- signal estimator ---------------------------------------------------------------------


def test_track_equals_update_loop_and_accepts_the_shapes():
    u = harmonic_signal(3000, seed=1)
    p = q.SignalFrequencyEstimatorParams(channels=1)
    by_update = q.SignalFrequencyEstimator(p, DT)
    loop = np.array([by_update.update(float(x)) for x in u])
    for shaped in (u, u[:, None], np.asfortranarray(np.column_stack([u, np.zeros_like(u)])), u.tolist()):
        est = q.SignalFrequencyEstimator(p, DT)
        out = est.track(shaped)
        assert set(out) == {"frequency", "locked", "lock_ratio"}
        assert out["frequency"].shape == (3000,) and out["locked"].dtype == bool
        np.testing.assert_array_equal(out["frequency"], loop)
        assert est.frequency == loop[-1]
    # a 3-vector sample, in any of the shapes of a 3-vector
    est3 = q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(), DT)
    for sample in ([1.0, 2.0, 3.0], np.ones((3, 1)), np.ones((1, 3))):
        assert 10.0 <= est3.update(sample) <= 20.0
    with pytest.raises(ValueError, match=r"SignalFrequencyEstimator\.track\.signal \(shape \(10, 4\)\)"):
        est3.track(np.zeros((10, 4)))
    with pytest.raises(ValueError, match=r"SignalFrequencyEstimator\.update\.signal"):
        est3.update(np.zeros(4))
    with pytest.raises(ValueError, match=r"signal\[0\] \(nan\) must be finite"):
        est3.update(math.nan)


def test_converges_on_harmonics_in_noise_and_same_seed_same_numbers():
    p = q.SignalFrequencyEstimatorParams(channels=1, initial_frequency=11.0)
    runs = [q.SignalFrequencyEstimator(p, DT).track(harmonic_signal(20000, seed=s)) for s in (3, 3, 4)]
    np.testing.assert_array_equal(runs[0]["frequency"], runs[1]["frequency"])
    assert not np.array_equal(runs[0]["frequency"], runs[2]["frequency"])
    w = runs[0]["frequency"]
    t = np.arange(w.size) * DT
    assert np.all(np.abs(w[t >= 2.5] - 15.0) < 0.75)  # within 5 % after the stated 2.5 s
    assert np.sqrt(np.mean((w[t >= 10.0] - 15.0) ** 2)) < 0.2
    assert runs[0]["locked"][t >= 5.0].all()


def test_tracks_a_ramp_with_the_stated_lag():
    t = np.arange(20000) * DT
    u = np.sin(12.0 * t + 0.2 * t**2) + 0.3 * np.random.default_rng(2).standard_normal(t.size)
    p = q.SignalFrequencyEstimatorParams(channels=1, initial_frequency=12.0, max_frequency=22.0)
    w = q.SignalFrequencyEstimator(p, DT).track(u)["frequency"]
    error = (w - (12.0 + 0.4 * t))[t >= 5.0]
    assert 0.3 < -error.mean() / 0.4 < 0.7  # lag ~ adaptation_time = 0.5 s
    assert np.abs(error).max() < 0.5


def test_lock_on_sinusoid_not_on_broadband_noise():
    t = np.arange(10000) * DT
    est = q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(), DT)
    sine = est.track(np.column_stack([np.sin(15.5 * t), 0.5 * np.sin(15.5 * t + 1.0)]))
    assert sine["locked"][t >= 2.0].all() and est.lock_ratio > 0.95
    assert est.lock_detector.locked and isinstance(est.lock_detector, q.FrequencyLockDetector)
    noise = q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(), DT).track(
        np.random.default_rng(9).standard_normal((30000, 3)))
    assert not noise["locked"].any()
    assert noise["lock_ratio"].max() < 0.05


def test_limits_reset_copy_and_pickle():
    est = q.SignalFrequencyEstimator(q.SignalFrequencyEstimatorParams(channels=1), DT)
    est.track(np.sin(26.0 * np.arange(10000) * DT))  # above max_frequency = 20
    assert est.frequency == 20.0 and est.at_limit and not est.locked
    twin = copy.copy(est)
    assert twin.frequency == 20.0 and twin.update(0.1) == est.update(0.1)
    fresh = pickle.loads(pickle.dumps(est))
    assert fresh.frequency == 15.0 and fresh.params == est.params and fresh.dt == DT
    est.reset(12.5)
    assert est.frequency == 12.5 and not est.locked and est.residual.tolist() == [0.0, 0.0, 0.0]
    est.reset()
    assert est.frequency == 15.0
    with pytest.raises(ValueError, match=r"SignalFrequencyEstimator\.reset\.frequency \(25\)"):
        est.reset(25.0)
    assert "SignalFrequencyEstimator(params=SignalFrequencyEstimatorParams(" in repr(est)


# ---- lock detector, rotor-speed estimator --------------------------------------------------------


def test_lock_detector_surface():
    d = q.FrequencyLockDetector(q.FrequencyLockDetectorParams(window_time=0.1), DT)
    for _ in range(200):
        d.update(1.0, 0.2)
    assert d.locked and d.ratio == pytest.approx(0.8) and d.input_power == pytest.approx(1.0)
    assert d.residual_power == pytest.approx(0.2)
    with pytest.raises(ValueError, match=r"input_square \(-1\)"):
        d.update(-1.0, 0.0)
    assert not pickle.loads(pickle.dumps(d)).locked
    d.reset()
    assert not d.locked


def test_rotor_speed_estimator():
    p = q.RotorSpeedFrequencyEstimatorParams(ratio=0.025, time_constant=0.1, min_frequency=10.0,
                                             max_frequency=30.0)
    est = q.RotorSpeedFrequencyEstimator(p, DT)
    assert est.update([600.0, -600.0, 590.0, 610.0]) == pytest.approx(15.0)
    assert est.in_range
    speeds = np.full((300, 4), 800.0)
    w = est.track(speeds)
    expected = 20.0 - 5.0 * np.exp(-np.arange(1, 301) * DT / 0.1)
    np.testing.assert_allclose(w, expected, rtol=0, atol=1e-9)
    est.update(np.zeros(4))  # rotors stopping: filtered value falls, output limited
    est.reset(0.0)
    assert est.frequency == 10.0 and not est.in_range and est.unlimited_frequency == 0.0
    with pytest.raises(ValueError, match=r"rotor_speeds \(shape \(3,\)\) must have 4 entries"):
        est.update([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"track\.rotor_speeds \(shape \(5, 3\)\) must be \(n, 4\)"):
        est.track(np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"rotor_speeds\[1\] \(nan\) must be finite"):
        est.update([1.0, math.nan, 1.0, 1.0])
    clone = pickle.loads(pickle.dumps(est))
    assert clone.params == p and not clone.in_range


def test_every_new_name_has_a_docstring():
    for name in ("SignalFrequencyEstimator", "SignalFrequencyEstimatorParams", "RotorSpeedFrequencyEstimator",
                 "RotorSpeedFrequencyEstimatorParams", "FrequencyLockDetector", "FrequencyLockDetectorParams"):
        cls = getattr(q, name)
        assert (cls.__doc__ or "").strip(), name
        for attr, member in vars(cls).items():
            if attr.startswith("_") or attr == "field_names":
                continue
            doc = getattr(member, "__doc__", None)
            if not doc and isinstance(member, property) and member.fget:
                doc = member.fget.__doc__
            assert (doc or "").strip(), f"{name}.{attr}"
