"""Frequency tracking of the position DOB (issue 14; closed_loop.hpp "Frequency
tracking"): tracking 'none' changes nothing, signal tracking follows the drifting
fundamental of hover_drifting, rotor-speed tracking follows the rotor-locked one, the
classical fallback flies while the estimator is not locked, same seed same numbers,
and bad settings are refused naming the field."""

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import _core

TRACKING_LOCKED = 8  # SimulationLog.status bit


def notch_scenario(base="hover_drifting", tracking="none", seed=1, duration=None):
    """The preset with a notch position DOB (N = 5, 2 sigma = 20 rad/s, the experiments'
    notch variant) tuned to the ramp's initial 12 rad/s, estimators limited to [11, 22]."""
    s = getattr(qr.Scenario, base)()
    q = s.position_dob.q
    q.kind, q.n_bandpass, q.bandwidth, q.fundamental, q.lower_corner_floor = "notch", 5, 20.0, 12.0, 0.0
    s.position_dob.q = q
    st = s.position_dob.signal_tracking
    st.n_harmonics, st.min_frequency, st.max_frequency, st.initial_frequency = 3, 11.0, 22.0, 12.0
    s.position_dob.signal_tracking = st
    r = s.position_dob.rotor_speed_tracking
    r.ratio, r.min_frequency, r.max_frequency = 0.05, 11.0, 22.0
    s.position_dob.rotor_speed_tracking = r
    s.position_dob.tracking = tracking
    s.seed = seed
    if duration is not None:
        s.duration = duration
    return s


def locked(log):
    return (np.asarray(log.status) & TRACKING_LOCKED) != 0


def series_bytes(log):
    names = ["position", "velocity", "euler", "controls", "disturbance_estimate", "status"]
    return {n: np.asarray(getattr(log, n)).tobytes() for n in names}


def test_tracking_none_ignores_the_estimator_settings_and_logs_nan():
    plain = notch_scenario()
    changed = notch_scenario()
    st = changed.position_dob.signal_tracking
    st.n_harmonics, st.adaptation_time = 1, 0.1
    changed.position_dob.signal_tracking = st
    changed.position_dob.retune_threshold = 0.0
    a, b = _core.simulate(plain), _core.simulate(changed)
    assert series_bytes(a) == series_bytes(b)
    assert np.all(np.isnan(a.fundamental_estimate))
    assert not locked(a).any()
    # the truth is logged whatever the tracking: the 12 -> 20 rad/s ramp over 20 s
    assert np.allclose(a.fundamental_true, 12.0 + 0.4 * np.asarray(a.time), atol=1e-9)


def test_tracking_none_is_the_preset_run():
    # the default DobSettings flies exactly what it flew before tracking existed (the
    # presets' numbers are pinned in test_thesis_regression.py)
    s = qr.Scenario.hover_drifting()
    assert s.position_dob.tracking.name == "none" and s.attitude_dob.tracking.name == "none"
    explicit = qr.Scenario.hover_drifting()
    explicit.position_dob.tracking = "none"
    assert series_bytes(_core.simulate(s)) == series_bytes(_core.simulate(explicit))
    assert np.all(np.isnan(_core.simulate(qr.Scenario.helix_af()).fundamental_true[:10]))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_signal_tracking_follows_the_drifting_fundamental(seed):
    """Stated error: after t = 3 s the run is locked >= 90 % of the steps and, where
    locked, |estimate - truth| has RMS <= 0.5 rad/s and max <= 1.5 rad/s. The ramp is
    0.4 rad/s^2; the estimator lags it by about its adaptation_time (0.5 s: 0.2 rad/s)
    plus its ripple (0.1-0.2 rad/s, frequency_estimator_signal.hpp)."""
    log = _core.simulate(notch_scenario(tracking="signal", seed=seed))
    assert log.message == "ok"
    t = np.asarray(log.time)
    est, true = np.asarray(log.fundamental_estimate), np.asarray(log.fundamental_true)
    after = t >= 3.0
    lk = locked(log)
    assert lk[after].mean() >= 0.9
    err = (est - true)[after & lk]
    assert np.sqrt(np.mean(err ** 2)) <= 0.5
    assert np.abs(err).max() <= 1.5
    # the estimate went where the truth went: from ~12 to ~20 rad/s
    assert abs(est[-1] - true[-1]) <= 0.5 and est[-1] > 19.0


def test_rotor_speed_tracking_follows_the_rotor_locked_truth():
    """Without the low-pass (time_constant 0) the telemetry estimate is the rotor-locked
    fundamental of the same step wherever it lies inside the limits; with the default
    0.05 s it is a smoothed version, and outside [11, 22] rad/s it is not trusted."""
    s = notch_scenario("hover_rotor_locked", "rotor_speed", duration=5.0)
    r = s.position_dob.rotor_speed_tracking
    r.time_constant = 0.0
    s.position_dob.rotor_speed_tracking = r
    log = _core.simulate(s)
    est, true, lk = np.asarray(log.fundamental_estimate), np.asarray(log.fundamental_true), locked(log)
    assert lk.mean() > 0.5
    assert np.allclose(est[lk], true[lk], rtol=0, atol=1e-9)
    inside = (true >= 11.0) & (true <= 22.0)
    assert np.array_equal(lk, inside)


def test_the_classical_fallback_flies_while_unlocked_on_broadband_disturbance():
    """hover_drifting without its periodic term (gusts and sensor noise only): the signal
    estimator must not lock, and the fed-forward estimate is then the classical DOB's, so
    the run is the classical-Q run bit for bit up to the first lock (if any)."""
    s = notch_scenario(tracking="signal")
    s.periodic = qr.PeriodicDisturbance()
    classical = notch_scenario()
    classical.periodic = qr.PeriodicDisturbance()
    q = classical.position_dob.q
    q.kind, q.order, q.n_bandpass = "binomial", 1, 0
    classical.position_dob.q = q
    a, b = _core.simulate(s), _core.simulate(classical)
    lk = locked(a)
    assert lk.mean() <= 0.05  # measured 0 % on seed 1
    first = int(np.argmax(lk)) if lk.any() else len(lk)
    assert first > 1000
    for name in ("position", "disturbance_estimate", "controls"):
        assert np.asarray(getattr(a, name))[:first].tobytes() == np.asarray(getattr(b, name))[:first].tobytes(), name
    assert np.all(np.isnan(a.fundamental_true))
    assert np.all(np.isfinite(a.fundamental_estimate))


@pytest.mark.parametrize("mode", ["signal", "rotor_speed"])
def test_same_seed_same_numbers(mode):
    base = "hover_drifting" if mode == "signal" else "hover_rotor_locked"
    a = _core.simulate(notch_scenario(base, mode, seed=4, duration=3.0))
    b = _core.simulate(notch_scenario(base, mode, seed=4, duration=3.0))
    assert series_bytes(a) == series_bytes(b)
    assert np.asarray(a.fundamental_estimate).tobytes() == np.asarray(b.fundamental_estimate).tobytes()
    c = _core.simulate(notch_scenario(base, mode, seed=5, duration=3.0))
    assert series_bytes(a) != series_bytes(c)


def _refused(scenario, *fragments):
    with pytest.raises(ValueError) as info:
        scenario.validate()
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)
    with pytest.raises(ValueError):
        _core.simulate(scenario)


def test_bad_tracking_settings_name_the_field():
    s = notch_scenario(tracking="signal")
    s.position_dob.mode = "oracle"
    _refused(s, "Scenario.position_dob.tracking", "'observer'")

    s = notch_scenario(tracking="signal")
    q = s.position_dob.q
    q.kind, q.order = "binomial", 2
    s.position_dob.q = q
    _refused(s, "Scenario.position_dob.tracking", "'thesis' or 'notch'", "binomial")

    s = notch_scenario(tracking="rotor_speed")
    r = s.position_dob.rotor_speed_tracking
    r.ratio = 0.0
    s.position_dob.rotor_speed_tracking = r
    _refused(s, "Scenario.position_dob.rotor_speed_tracking", "ratio")

    s = notch_scenario(tracking="signal")  # the notch needs sigma = 10 < w0
    st = s.position_dob.signal_tracking
    st.min_frequency, st.initial_frequency = 9.0, 12.0
    s.position_dob.signal_tracking = st
    _refused(s, "Scenario.position_dob.signal_tracking.min_frequency", "9")

    s = notch_scenario(tracking="signal")
    st = s.position_dob.signal_tracking
    st.initial_frequency = 30.0
    s.position_dob.signal_tracking = st
    _refused(s, "Scenario.position_dob.signal_tracking", "initial_frequency")

    s = notch_scenario(tracking="signal")
    s.position_dob.retune_threshold = -1.0
    _refused(s, "Scenario.position_dob.retune_threshold", "-1")

    s = notch_scenario()
    s.attitude_dob.tracking = "signal"
    _refused(s, "Scenario.attitude_dob.tracking", "position DOB only")

    with pytest.raises(ValueError):
        s.position_dob.tracking = "telemetry"


def test_stepping_a_tracking_run_in_pieces_is_simulate():
    s = notch_scenario(tracking="signal", duration=3.0)
    whole = _core.simulate(s)
    loop = qr.ClosedLoop(s)
    while not loop.done:
        loop.step(777)
    pieces = loop.log()
    assert series_bytes(whole) == series_bytes(pieces)
    assert np.asarray(whole.fundamental_estimate).tobytes() == np.asarray(pieces.fundamental_estimate).tobytes()


def test_a_run_file_saved_before_the_tracking_series_still_loads(tmp_path):
    import json
    import zipfile

    from quadrobust import results

    s = qr.Scenario.hover_drifting()
    s.duration = 0.05
    result = qr.run(s)
    path = result.save(tmp_path / "new.npz")
    with np.load(path) as z:
        members = {k: z[k] for k in z.files}
    meta = json.loads(members.pop("meta").tobytes())
    for name in results._LATER_ARRAYS:  # what a file written before them holds
        del meta["arrays"][name]
        members.pop(name)
    meta["sha256"] = results._digest(meta, members)
    old = tmp_path / "old.npz"
    np.savez_compressed(old, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **members)
    assert zipfile.is_zipfile(old)
    loaded = qr.RunResult.load(old)
    assert np.all(np.isnan(loaded.log.fundamental_estimate)) and np.all(np.isnan(loaded.log.fundamental_true))
    assert loaded.log.fundamental_true.shape == result.log.time.shape
    assert np.asarray(loaded.log.position).tobytes() == np.asarray(result.log.position).tobytes()
