"""Linear analysis of the closed loop (quadrobust.analysis) against the simulator: the
discrete Q it uses is the simulator's, a small reference step flown by ClosedLoop follows
the model's step response, a small sinusoidal disturbance gives the predicted steady-state
amplitude and phase, the stable/unstable verdict matches the nonlinear loop on part of the
regime-map grid (the whole grid: tests/tools/analysis_regime_agreement.py), and the
margins mean what they say."""

import copy
import math

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import analysis, experiments

control = pytest.importorskip("control")

DT = 1e-3


def quiet(scenario):
    """The scenario with noise, biases, wind and the periodic terms off (a deterministic
    loop about hover); parameter error and every controller as they were."""
    s = copy.deepcopy(scenario)
    imu = s.imu
    imu.accel_noise_density = imu.gyro_noise_density = 0.0
    imu.accel_bias_random_walk = imu.gyro_bias_random_walk = 0.0
    imu.accel_bias = imu.gyro_bias = [0.0, 0.0, 0.0]
    s.imu = imu
    sensor = s.position_sensor
    sensor.noise_std = [0.0, 0.0, 0.0]
    s.position_sensor = sensor
    est = s.estimator
    est.attitude_noise_std = 0.0
    est.attitude_bias = [0.0, 0.0, 0.0]
    s.estimator = est
    wind = s.wind
    wind.turbulence_enabled = False
    wind.mean_velocity = [0.0, 0.0, 0.0]
    s.wind = wind
    s.periodic = qr.PeriodicDisturbance()
    return s


def variant(dob=None, **kw):
    base = qr.Scenario.hover()
    return base if dob is None else experiments.configure(base, dob, **kw)


# ---- the pieces -----------------------------------------------------------------------------

Q_DESIGNS = {
    "classical": qr.QFilterParams(kind="thesis", n_bandpass=0),
    "thesis N=5 2s=30": qr.QFilterParams(kind="thesis", n_bandpass=5, bandwidth=30.0,
                                         lower_corner_floor=1.0),
    "attitude thesis": qr.QFilterParams(kind="thesis", cutoff=30.0, fundamental=30 * np.pi,
                                        n_bandpass=5, bandwidth=30.0, lower_corner_floor=1.0),
    "notch N=5 2s=20": qr.QFilterParams(kind="notch", n_bandpass=5, bandwidth=20.0),
    "binomial k=3": qr.QFilterParams(kind="binomial", order=3, cutoff=20.0),
    "transfer function": qr.QFilterParams(kind="transfer_function", numerator=[30.0, 100.0],
                                          denominator=[1.0, 12.0, 100.0]),
    "transfer function, double pole": qr.QFilterParams(kind="transfer_function",
                                                       numerator=[100.0],
                                                       denominator=[1.0, 20.0, 100.0]),
}


@pytest.mark.parametrize("derivative", [False, True])
@pytest.mark.parametrize("name", Q_DESIGNS)
def test_discrete_q_is_the_simulators_filter(name, derivative):
    q = qr.QFilter(Q_DESIGNS[name], DT, derivative)
    sys = analysis.q_state_space(q)
    assert sys.dt == DT
    w = np.array([0.0, 0.3, 3.0, 15.0, 150.0, 1000.0])
    ours = analysis._response(sys, w, DT)
    theirs = np.asarray(q.discrete_response(w))
    scale = np.maximum(1.0, np.abs(theirs))
    assert np.max(np.abs(ours - theirs) / scale) < 1e-9
    # and the continuous realisation is the design
    cont = analysis.q_state_space(Q_DESIGNS[name], derivative=derivative)
    np.testing.assert_allclose(cont(1j * w[1:]), np.asarray(q.response(w[1:])), rtol=1e-9)


def test_describing_gains_are_the_first_harmonic_and_the_mean_slope():
    ups, eta, amp = 25.0, 1.2, 0.003
    k_e, k_rate = analysis.smc_describing_gains(ups, eta, amp)
    x = np.linspace(0, 2 * np.pi, 200001)[:-1]
    e = amp * np.sin(x)
    first_harmonic = 2 * np.mean(ups * np.abs(e) ** eta * np.sign(e) * np.sin(x)) / amp
    mean_slope = np.mean(ups * eta * np.abs(e) ** (eta - 1))
    assert k_e == pytest.approx(first_harmonic, rel=1e-4)
    assert k_rate == pytest.approx(mean_slope, rel=1e-3)
    assert analysis.smc_describing_gains(ups, eta, 0.0) == (0.0, 0.0)
    # eta = 1 is linear: both gains are upsilon
    assert analysis.smc_describing_gains(ups, 1.0, 0.4) == pytest.approx((ups, ups))


# ---- what the result holds -----------------------------------------------------------------

def test_result_is_python_control_with_consistent_loop_transfers():
    r = analysis.linearize(qr.Scenario.hover(), "x")
    for sys in (r.closed_loop, r.loop_gain, r.sensitivity, r.complementary_sensitivity,
                r.disturbance_to_position):
        assert isinstance(sys, control.StateSpace) and sys.dt == r.dt
    assert r.closed_loop.input_labels == list(analysis.CLOSED_LOOP_INPUTS)
    assert r.closed_loop.output_labels == list(analysis.CLOSED_LOOP_OUTPUTS)
    w = np.array([0.5, 2.0, 4.7, 10.0, 40.0])
    L = r.frequency_response("loop_gain", w)
    S = r.frequency_response("sensitivity", w)
    T = r.frequency_response("complementary_sensitivity", w)
    np.testing.assert_allclose(S, 1.0 / (1.0 + L), rtol=1e-7)
    np.testing.assert_allclose(S + T, 1.0, atol=1e-9)
    # python-control evaluates the same systems
    np.testing.assert_allclose(r.loop_gain(np.exp(1j * w * r.dt)), L, rtol=1e-8)
    text = repr(r)
    for part in ("axis='x'", "thesis N=5", "margins", "phase", "delay", "mass x1.15"):
        assert part in text


def test_margins_mean_what_they_say():
    r = analysis.linearize(variant("classical"), "x")
    assert r.stable and r.phase_margin > 0 and r.gain_margin > 1
    # |L| = 1 at the crossover, with the phase 180 deg - PM away from -180
    lc = r.frequency_response("loop_gain", [r.crossover_frequency])[0]
    assert abs(lc) == pytest.approx(1.0, abs=1e-6)
    assert math.degrees(abs(np.angle(-lc))) == pytest.approx(r.phase_margin, abs=1e-6)
    # the loop scaled by its gain margin touches -1 at the phase crossover
    lp = r.frequency_response("loop_gain", [r.phase_crossover_frequency])[0]
    assert abs(1.0 + r.gain_margin * lp) < 1e-3
    assert r.delay_margin == pytest.approx(math.radians(r.phase_margin) / r.crossover_frequency)
    # closing the loop with the gain scaled beyond the margin destabilises it
    a = np.asarray(r.loop_gain.A)
    b, c, d = (np.asarray(m) for m in (r.loop_gain.B, r.loop_gain.C, r.loop_gain.D))

    def closed_radius(k):
        kd = k * d[0, 0]
        acl = a - b @ (k * c) / (1.0 + kd)
        return np.max(np.abs(np.linalg.eigvals(acl)))

    assert closed_radius(1.0) == pytest.approx(r.spectral_radius, abs=1e-9)
    assert closed_radius(0.98 * r.gain_margin) < 1.0 < closed_radius(1.02 * r.gain_margin)


def test_model_error_enters_the_loop():
    s = qr.Scenario.hover()
    exact = copy.deepcopy(s)
    exact.parameter_error = qr.ParameterError()
    heavy = analysis.linearize(s, "z")
    nominal = analysis.linearize(exact, "z")
    assert heavy.model_error["mass"] == 1.15
    assert heavy.model_error["acceleration_per_mu"] == pytest.approx(1 / 1.15)
    assert nominal.model_error["acceleration_per_mu"] == pytest.approx(1.0)
    assert not np.allclose(np.sort_complex(heavy.poles), np.sort_complex(nominal.poles))


# ---- against the simulator -----------------------------------------------------------------

def flown_step(s, axis, step, t_step=2.0):
    """The axis's response to a reference step at t_step, minus the same run without the
    step (what is left of the start-up transient cancels)."""
    i = analysis.AXES.index(axis)
    k0 = int(round(t_step / s.dt))

    def fly(delta):
        loop = qr.ClosedLoop(s)
        loop.run_until(t_step)
        ref = copy.deepcopy(s.reference)  # the property is the scenario's own field
        moved = np.array(ref.center)
        moved[i] += delta
        ref.center = moved
        loop.set_reference(ref)
        loop.run()
        return np.asarray(loop.log().position)[k0:, i]

    return fly(step) - fly(0.0)


STEP_CASES = {  # variant, its options, axis, (mass, inertia, thrust factor) scales, dt [s]
    "preset x": (None, {}, "x", None, DT),
    "classical x": ("classical", {}, "x", None, DT),
    "classical x at 2 ms, 2 RK4 substeps": ("classical", {}, "x", None, 2e-3),
    "no DOB x": ("none", {}, "x", None, DT),
    "oracle x": ("oracle", {}, "x", None, DT),
    "notch y, inertia 1.3, thrust 0.9": ("notch", {}, "y", (1.15, 1.3, 0.9), DT),
    "binomial z, thrust 0.9": ("binomial", {}, "z", (1.15, 1.0, 0.9), DT),
}


@pytest.mark.parametrize("case", STEP_CASES)
def test_small_reference_step_of_the_cpp_loop_follows_the_model(case):
    """Small-signal identification of the C++ loop: a 5 cm reference step flown by
    ClosedLoop (noise, wind, periodic terms off) against the linear model's step response."""
    dob, kw, axis, error, dt = STEP_CASES[case]
    s = quiet(variant(dob, **kw))
    s.duration = 10.0
    if dt != DT:
        s.dt, s.substeps = dt, 2
    if error is not None:
        s.parameter_error = qr.ParameterError(mass_scale=error[0], inertia_scale=error[1],
                                              thrust_factor_scale=error[2])
    step = 0.05
    flown = flown_step(s, axis, step)
    r = analysis.linearize(s, axis)
    _, model = r.step_response((flown.size - 1) * s.dt, step)
    assert np.max(np.abs(flown - model)) < 0.01 * step, case
    # the step is not trivially matched: it overshoots and settles on the new point
    assert flown.max() > 1.1 * step and abs(flown[-1] - step) < 0.02 * step


def test_dominant_pole_identified_from_the_cpp_loop_is_the_models():
    """Small-signal identification of a pole: after a 5 cm step the preset's X loop (thesis
    bank) rings on its least-damped pair; its frequency (zero crossings) and decay rate
    (log of the half-period peaks, fitted over 4-12 s) as flown by ClosedLoop match the
    model's least-damped pole below 8 rad/s (the sliding pair sits at sqrt(alpha) = 10 rad/s)
    within 2 %."""
    s = quiet(qr.Scenario.hover())
    s.duration = 14.0
    ringing = flown_step(s, "x", 0.05) - 0.05
    t = np.arange(ringing.size) * s.dt
    sel = (t > 4.0) & (t < 12.0)
    t, y = t[sel], ringing[sel]
    crossings = t[1:][np.sign(y[1:]) != np.sign(y[:-1])]
    frequency = math.pi / np.mean(np.diff(crossings))
    peaks = [np.max(np.abs(y[(t >= a) & (t < b)])) for a, b in zip(crossings[:-1], crossings[1:])]
    decay = np.polyfit(0.5 * (crossings[:-1] + crossings[1:]), np.log(peaks), 1)[0]
    poles = analysis.linearize(s, "x").poles_continuous
    band = poles[(np.abs(poles.imag) < 8.0) & (poles.imag > 0)]
    pole = band[np.argmax(band.real)]
    assert frequency == pytest.approx(pole.imag, rel=0.02)
    assert decay == pytest.approx(pole.real, rel=0.02)
    assert -0.4 < pole.real < -0.25  # lightly damped: the bank's 6 deg of phase margin


def test_step_response_needs_every_piece_of_the_model():
    """The same comparison fails when a piece of the loop is left out of the model (here the
    reference-angle filter, pretended 10x faster): the match above is not loose."""
    s = quiet(qr.Scenario.hover())
    s.duration = 10.0
    flown = flown_step(s, "x", 0.05)
    wrong = copy.deepcopy(s)
    rf = wrong.reference_filter
    rf.natural_frequency *= 10.0
    wrong.reference_filter = rf
    _, model = analysis.linearize(wrong, "x").step_response((flown.size - 1) * s.dt, 0.05)
    assert np.max(np.abs(flown - model)) > 0.05 * 0.05


def test_motor_lag_and_hub_damping_are_in_the_model():
    """Motors with a 20 ms lag and the rotor-hub damping of rotational gusts (at a vanishing
    gust intensity): the Z step matches to 0.1 % of the step, and a model without the lag
    misses it by more than five times that; X matches to 1 %."""
    s = quiet(variant("classical"))
    s.duration = 10.0
    nominal = s.nominal
    nominal.motor_time_constant = 0.02
    s.nominal = nominal
    wind = s.wind
    wind.turbulence_enabled = True
    turbulence = wind.turbulence
    turbulence.rotational = True
    turbulence.wind_speed_at_20ft = 1e-9
    wind.turbulence = turbulence
    s.wind = wind
    ideal = copy.deepcopy(s)
    nominal = ideal.nominal
    nominal.motor_time_constant = 0.0
    ideal.nominal = nominal
    for axis, tolerance in (("z", 1e-3), ("x", 1e-2)):
        flown = flown_step(s, axis, 0.05)
        t_end = (flown.size - 1) * s.dt
        _, model = analysis.linearize(s, axis).step_response(t_end, 0.05)
        assert np.max(np.abs(flown - model)) < tolerance * 0.05, axis
        if axis == "z":
            _, without = analysis.linearize(ideal, axis).step_response(t_end, 0.05)
            assert np.max(np.abs(flown - without)) > 5 * tolerance * 0.05


def fit_phasor(t, y, w):
    """y ~ a sin(w t) + b cos(w t) + c: the phasor a + j b (y = Im(phasor e^{j w t}))."""
    m = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(m, y, rcond=None)
    return complex(c[0], c[1])


@pytest.mark.parametrize("dob", [None, "classical"])
def test_steady_state_response_to_a_small_sinusoidal_disturbance(dob):
    """D_X = 0.2 sin(w t) m/s^2 through the scenario's PeriodicDisturbance (a one-term
    harmonic series on X), noise and gusts off: amplitude and phase of the position error
    over the last whole periods of 30 s agree with the model's within 10 % (as a complex
    number: magnitude and phase together)."""
    s = quiet(variant(dob))
    s.duration = 30.0
    r = analysis.linearize(s, "x")
    amplitude = 0.2
    for w in (2.0, 4.5, 15.0):  # below, at and above the position loop's crossover
        s.periodic = qr.PeriodicDisturbance().add_series(
            0, qr.HarmonicSeries.sine(amplitude, w))
        log = qr.simulate(s)
        assert not log.diverged
        t = np.asarray(log.time)
        error = np.asarray(log.reference_position)[:, 0] - np.asarray(log.position)[:, 0]
        periods = math.floor(10.0 * w / (2 * math.pi))
        sel = t >= s.duration - s.dt - periods * 2 * math.pi / w
        measured = fit_phasor(t[sel], error[sel], w) / amplitude
        predicted = -r.frequency_response("disturbance_to_position", [w])[0]
        assert abs(measured - predicted) < 0.10 * abs(predicted), (w, measured, predicted)


REGIME_SUBSET = [(10.0, 2.0, "none"), (10.0, 2.0, "classical"), (10.0, 2.0, "thesis N=5 2s=30"),
                 (10.0, 2.0, "oracle"), (10.0, 3.0, "none"), (10.0, 3.0, "classical"),
                 (10.0, 3.0, "thesis N=5 2s=30"), (10.0, 3.0, "oracle")]


def test_stability_verdict_agrees_with_the_nonlinear_loop_on_part_of_the_regime_map():
    """At 2 rad/s every variant flies, at 3 rad/s only no-DOB does (README's regime map);
    the linear analysis says so before flying. Simulated: 60 s, seed 1, everything of the
    preset on; unstable (analysis.error_growth) = diverged, RMS e_X over 45-60 s > 3x that
    over 5-20 s, or > 1 m."""
    points = {(g, w, label): s for g, w, label, s in analysis.regime_scenarios(
        cutoffs=(10.0,), position_bandwidths=(2.0, 3.0))}
    for key in REGIME_SUBSET:
        s = copy.deepcopy(points[key])
        s.duration = 60.0
        predicted = analysis.linearize(s, "x").stable
        run = analysis.error_growth(s, early=(5.0, 20.0), late=(45.0, 60.0))
        assert predicted == run["stable"], (key, run)
    # and the prediction is not constant over the subset
    verdicts = {analysis.linearize(points[k], "x").stable for k in REGIME_SUBSET}
    assert verdicts == {True, False}


def test_regime_prediction_table():
    table = analysis.regime_prediction(cutoffs=(10.0,), position_bandwidths=(3.0,),
                                       variants=analysis.REGIME_VARIANTS[:2])
    assert list(table.variant) == ["none", "classical"]
    assert list(table.stable) == [True, False]
    assert (table.growth_rate < 0).tolist() == [True, False]


# ---- bad input -----------------------------------------------------------------------------

def test_bad_input_names_the_field():
    s = qr.Scenario.hover()
    with pytest.raises(ValueError, match=r"axis \('w'\)"):
        analysis.linearize(s, "w")
    with pytest.raises(ValueError, match="smc_error_amplitude"):
        analysis.linearize(s, "x", smc_error_amplitude=-1.0)
    with pytest.raises(ValueError, match="smc_error_amplitude"):
        analysis.linearize(s, "x", smc_error_amplitude=math.nan)
    with pytest.raises(TypeError, match="Scenario"):
        analysis.linearize("hover")
    with pytest.raises(ValueError, match="estimator_kind"):
        analysis.linearize(qr.Scenario.helix_af())
    smc = experiments.configure_stack(s, attitude="nested-af")
    with pytest.raises(ValueError, match="estimator_kind|attitude_controller"):
        analysis.linearize(smc)
    layer = copy.deepcopy(s)
    ac = layer.attitude_control
    ac.boundary_layer = 0.0
    layer.attitude_control = ac
    with pytest.raises(ValueError, match="boundary_layer"):
        analysis.linearize(layer)
    bad = copy.deepcopy(s)
    bad.dt = -1.0
    with pytest.raises(ValueError, match="dt"):
        analysis.linearize(bad)
    r = analysis.linearize(s, "z")
    with pytest.raises(ValueError, match="system"):
        r.frequency_response("open_loop", [1.0])
    with pytest.raises(ValueError, match="w must"):
        r.frequency_response("loop_gain", [1e6])
    with pytest.raises(ValueError, match="dt"):
        analysis.q_state_space(qr.QFilterParams(), dt=0.0)
    with pytest.raises(ValueError, match="late"):
        analysis.error_growth(s, early=(5.0, 10.0), late=(5.0, 99.0))
    with pytest.raises(ValueError, match="axis"):
        analysis.error_growth(s, axis="q")
