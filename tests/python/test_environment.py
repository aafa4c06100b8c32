"""Environment bindings: Dryden gusts against MIL-F-8785C, periodic disturbances, wind field.

The C++ suite tests the numerics (exact discretisation, recurrences); here we check
the spectra the user will see through numpy/scipy, the binding surface (shapes,
errors, pickling, reproducibility) and the docstrings.
"""

import copy
import math
import pickle

import numpy as np
import pytest
from scipy import signal

import quadrobust as q

# 10 ft and a 10 m/s mean wind: corner frequencies V/L are 0.43 rad/s (u, v) and
# 3.3 rad/s (w), so a record of a few hours resolves a decade around each corner.
ALTITUDE = 10 * q.DrydenParams.FOOT
MEAN_WIND = 10.0
SEGMENT_SECONDS = 400.0  # Welch segment: 0.0025 Hz bins, 9 bins below the u band
SEGMENTS_PER_CHUNK = 4  # generate() this many segments per call, Welch each chunk
CHUNKS = 13  # 20800 s in all
BANDS_PER_DECADE = 5


def _gusts(dt, seed=7):
    return q.DrydenTurbulence(
        q.DrydenParams.moderate(ALTITUDE), mean_wind_speed=MEAN_WIND, dt=dt, seed=seed
    )


@pytest.fixture(scope="module", params=[0.001, 0.01], ids=["dt=1ms", "dt=10ms"])
def welch_record(request):
    """Welch PSD (one-sided, per rad/s) and rms of a long record, accumulated in chunks.

    Statistical error: the band average over T_rec with bandwidth B (Hz) has about
    2 T_rec B degrees of freedom. The narrowest band (the lowest fifth of the u/v
    decade, B = 0.0128 Hz) over 20800 s gives ~530, a relative std of ~6 % (0.27 dB),
    so 1.5 dB is a >4-sigma bound there and wider elsewhere. The rms has a relative
    error of sqrt(T_u / (2 T_rec)) ~ 0.7 % (T_u = L_u/V = 2.3 s).
    """
    dt = request.param
    gusts = _gusts(dt)
    nperseg = int(round(SEGMENT_SECONDS / dt))
    chunk = nperseg * SEGMENTS_PER_CHUNK
    segments = 2 * SEGMENTS_PER_CHUNK - 1  # Hann, 50 % overlap
    psd_sum = 0.0
    square_sum = np.zeros(3)
    for _ in range(CHUNKS):
        g = gusts.generate(chunk)
        freq, pxx = signal.welch(g, fs=1.0 / dt, window="hann", nperseg=nperseg, axis=0)
        psd_sum = psd_sum + pxx * segments
        square_sum += np.einsum("ij,ij->j", g, g)
    # One-sided in Hz -> one-sided in rad/s: Phi(omega) = P(f) / (2 pi), omega = 2 pi f.
    omega = 2.0 * np.pi * freq
    phi = psd_sum / (segments * CHUNKS) / (2.0 * np.pi)
    rms = np.sqrt(square_sum / (chunk * CHUNKS))
    return gusts, omega, phi, rms


def _band_errors_db(gusts, omega, phi, component):
    """Measured / analytic band means in dB over log bands of the decade around V/L."""
    corner = gusts.advection_speed / gusts.scale_lengths[component]
    edges = corner * np.logspace(-0.5, 0.5, BANDS_PER_DECADE + 1)
    analytic = gusts.psd(omega)[:, component]
    errors = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (omega >= lo) & (omega < hi)
        assert sel.sum() >= 2, "band narrower than two Welch bins"
        errors.append(10.0 * np.log10(phi[sel, component].mean() / analytic[sel].mean()))
    return np.array(errors)


@pytest.mark.parametrize("component", [0, 1, 2], ids=["u", "v", "w"])
def test_welch_psd_follows_mil_f_8785c_spectrum(welch_record, component):
    gusts, omega, phi, _ = welch_record
    errors = _band_errors_db(gusts, omega, phi, component)
    print(f"dt={gusts.dt} component {'uvw'[component]}: band errors [dB] {np.round(errors, 2)}")
    assert np.max(np.abs(errors)) < 1.5, errors


def test_rms_matches_sigma(welch_record):
    gusts, _, _, rms = welch_record
    ratio = rms / gusts.sigma
    print(f"dt={gusts.dt}: std/sigma {np.round(ratio, 4)}")
    np.testing.assert_allclose(ratio, 1.0, atol=0.05)


def test_psd_method_integrates_to_sigma_squared():
    gusts = _gusts(0.01)
    # omega = (V/L) tan(phi) turns the integral into a smooth one on [0, pi/2).
    for c in range(3):
        corner = gusts.advection_speed / gusts.scale_lengths[c]
        phi = np.linspace(0.0, 0.5 * np.pi, 20001)[:-1]
        omega = corner * np.tan(phi)
        integrand = gusts.psd(omega)[:, c] * corner / np.cos(phi) ** 2
        integral = np.sum(integrand) * (phi[1] - phi[0])
        assert integral == pytest.approx(gusts.sigma[c] ** 2, rel=1e-3)


# ------------------------------------------------------------ reproducibility


def test_same_seed_is_bit_identical_and_chunking_is_seamless():
    a = _gusts(0.001, seed=3).generate(20000)
    b = _gusts(0.001, seed=3).generate(20000)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _gusts(0.001, seed=4).generate(20000))
    g = _gusts(0.001, seed=3)
    halves = np.vstack([g.generate(5000), g.generate(15000)])
    assert np.array_equal(halves, a)
    g.reset(3)
    assert np.array_equal(g.generate(20000), a)
    g.reset(3)
    assert np.array_equal(np.array([g.step() for _ in range(10)]), a[:10])


def test_wind_field_reproducible_and_rotated():
    params = q.WindParams(mean_velocity=[0.0, 6.0, 0.0], turbulence_enabled=True)
    w1 = q.WindField(params, dt=0.01, seed=5)
    w2 = q.WindField(params, dt=0.01, seed=5)
    v1 = w1.generate(1000)
    assert np.array_equal(v1, w2.generate(1000))
    gust = q.DrydenTurbulence(params.turbulence, mean_wind_speed=6.0, dt=0.01, seed=5).generate(1000)
    # Wind towards +y: u (along wind) -> +y, v (lateral, left) -> -x, w -> z.
    np.testing.assert_allclose(v1[:, 0], -gust[:, 1], atol=1e-14)
    np.testing.assert_allclose(v1[:, 1], 6.0 + gust[:, 0], atol=1e-14)
    np.testing.assert_allclose(v1[:, 2], gust[:, 2], atol=1e-14)
    calm = q.WindField(q.WindParams(mean_velocity=[1.0, 2.0, 3.0]), dt=0.01)
    assert np.array_equal(calm.generate(4), np.tile([1.0, 2.0, 3.0], (4, 1)))


# --------------------------------------------------------------- shapes


def test_numpy_shapes_and_layouts():
    g = _gusts(0.001)
    out = g.generate(100_000)  # 100 s of gusts in one call
    assert out.shape == (100_000, 3) and out.dtype == np.float64 and out.flags.c_contiguous
    assert g.generate(0).shape == (0, 3)
    assert g.step().shape == (3,)
    assert g.sigma.shape == (3,) and g.scale_lengths.shape == (3,)
    omega = np.linspace(0.0, 50.0, 12)
    ref = g.psd(omega)
    assert ref.shape == (12, 3)
    strided = np.zeros(24)
    strided[::2] = omega
    for variant in (omega.reshape(12, 1), omega.reshape(1, 12), np.asfortranarray(omega.reshape(12, 1)),
                    strided[::2], list(omega)):
        np.testing.assert_array_equal(g.psd(variant), ref)
    with pytest.raises(ValueError, match=r"DrydenTurbulence.psd.omega \(shape \(3, 4\)\)"):
        g.psd(np.ones((3, 4)))

    d = q.PeriodicDisturbance.thesis()
    t = np.linspace(0.0, 1.0, 7)
    series = d.evaluate_series(t)
    assert series.shape == (7, 6)
    strided = np.zeros(14)
    strided[::2] = t
    for variant in (t.reshape(7, 1), t.reshape(1, 7), strided[::2], list(t)):
        np.testing.assert_array_equal(d.evaluate_series(variant), series)
    assert d.evaluate(0.3).shape == (6,)
    assert d.gains.shape == (6, 2) and d.offset.shape == (6,)
    w = q.WindField(q.WindParams(turbulence_enabled=True), dt=0.01)
    assert w.generate(5).shape == (5, 3) and w.wind_to_world.shape == (3, 3)
    ss = g.state_space
    assert ss["a"].shape == (5, 5) and ss["g"].shape == (5, 3) and ss["c"].shape == (3, 5)


# ------------------------------------------------------- periodic disturbances


def test_thesis_presets_match_eq_8_1_and_8_2():
    t = np.linspace(0.0, 3.0, 3001)
    pos = sum(np.sin(15.0 * j * t) for j in range(1, 11))
    att = sum(2.0 * np.sin(2.0 * np.pi * 15.0 * j * t) for j in range(1, 6))
    d = q.PeriodicDisturbance.thesis().evaluate_series(t)
    np.testing.assert_allclose(d[:, :3], np.column_stack([pos] * 3), atol=1e-12)
    np.testing.assert_allclose(d[:, 3:], np.column_stack([att] * 3), atol=1e-12)
    only_pos = q.PeriodicDisturbance.thesis_position().evaluate_series(t)
    assert np.all(only_pos[:, 3:] == 0.0)


def test_builders_composition_and_constant():
    d = q.PeriodicDisturbance.sum_of_sines(2, amplitudes=[1.0, 0.5], frequencies=[2.0, 9.0], phases=[0.0, 1.0])
    e = q.PeriodicDisturbance().add_sine(2, 1.0, 2.0).add_sine(2, 0.5, 9.0, phase=1.0)
    assert d == e
    t = np.linspace(0.0, 5.0, 101)
    np.testing.assert_allclose(d.evaluate_series(t)[:, 2], np.sin(2 * t) + 0.5 * np.sin(9 * t + 1.0), atol=1e-13)
    offset = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    total = d + q.PeriodicDisturbance.constant(offset)
    np.testing.assert_allclose(total.evaluate_series(t), d.evaluate_series(t) + offset, atol=1e-15)
    hs = q.HarmonicSeries(fundamental=3.0, amplitudes=[1.0, -2.0], phases=[0.5, 0.0])
    f = q.PeriodicDisturbance(series=[hs], gains=np.array([[1.0], [0], [0], [0], [0], [2.0]]))
    expected = np.sin(3 * t + 0.5) - 2.0 * np.sin(6 * t)
    np.testing.assert_allclose(f.evaluate_series(t)[:, 5], 2.0 * expected, atol=1e-13)
    assert hs.evaluate(1.25) == pytest.approx(expected[25], abs=1e-14)
    g = q.PeriodicDisturbance().add_series(hs, gains=[0, 1, 0, 0, 0, 0]).add_series(0, hs, gain=3.0)
    np.testing.assert_allclose(g.evaluate(0.7)[[0, 1]], [3.0 * hs.evaluate(0.7), hs.evaluate(0.7)], atol=1e-14)


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: q.DrydenParams(altitude=1.0), "DrydenParams.altitude (1)"),
        (lambda: q.DrydenParams(altitude=400.0), "DrydenParams.altitude (400)"),
        (lambda: q.DrydenParams(wind_speed_at_20ft=-1.0), "DrydenParams.wind_speed_at_20ft (-1)"),
        (lambda: q.DrydenParams(airspeed=float("nan")), "DrydenParams.airspeed (nan)"),
        (lambda: q.DrydenParams(min_advection_speed=0.0), "DrydenParams.min_advection_speed (0)"),
        (lambda: q.DrydenParams.severe(altitude=2.0), "DrydenParams.altitude (2)"),
        (lambda: q.DrydenTurbulence(q.DrydenParams(), mean_wind_speed=1.0, dt=0.0), "DrydenTurbulence.dt (0)"),
        (lambda: q.DrydenTurbulence(q.DrydenParams(), mean_wind_speed=-2.0, dt=0.01),
         "DrydenTurbulence.mean_wind_speed (-2)"),
        (lambda: _gusts(0.01).psd(np.array([1.0, -1.0])), "DrydenTurbulence.psd.omega[1] (-1)"),
        (lambda: _gusts(0.01).generate(-1), "DrydenTurbulence.generate.n (-1)"),
        (lambda: q.DrydenParams(span=0.0), "DrydenParams.span (0) must be finite and > 0"),
        (lambda: q.DrydenParams(span=float("nan")), "DrydenParams.span (nan)"),
        (lambda: q.DrydenParams(altitude=5.0, span=6.0), "DrydenParams.span (6) must be <= altitude (5 m"),
        (lambda: _gusts(0.01).rotational_psd(np.array([-2.0])), "DrydenTurbulence.rotational_psd.omega[0] (-2)"),
        (lambda: _gusts(0.01).generate_with_rotation(-1), "DrydenTurbulence.generate_with_rotation.n (-1)"),
        (lambda: q.HarmonicSeries(fundamental=-1.0), "HarmonicSeries.fundamental (-1)"),
        (lambda: q.HarmonicSeries(amplitudes=[1.0, float("inf")]), "HarmonicSeries.amplitudes[1] (inf)"),
        (lambda: q.HarmonicSeries(amplitudes=[1.0, 2.0], phases=[0.0]), "HarmonicSeries.phases (size 1)"),
        (lambda: q.PeriodicDisturbance().add_sine(7, 1.0, 1.0), "PeriodicDisturbance.channel (7)"),
        (lambda: q.PeriodicDisturbance().add_sine(0, 1.0, -1.0), "PeriodicDisturbance.frequency (-1)"),
        (lambda: q.PeriodicDisturbance(series=[q.HarmonicSeries()], gains=np.ones((5, 1))),
         "PeriodicDisturbance.gains (shape (5, 1)) must have 6 rows"),
        (lambda: q.PeriodicDisturbance(series=[q.HarmonicSeries()], gains=np.ones((6, 2))),
         "PeriodicDisturbance.gains (6 x 2) must have one column per series (1)"),
        (lambda: q.PeriodicDisturbance(series=[q.HarmonicSeries()]), "PeriodicDisturbance.gains (None)"),
        (lambda: q.PeriodicDisturbance.sum_of_sines(0, [1.0], [1.0, 2.0]), "PeriodicDisturbance.frequencies"),
        (lambda: q.WindParams(mean_velocity=[0.0, float("nan"), 0.0]), "WindParams.mean_velocity[1] (nan)"),
        (lambda: q.WindField(q.WindParams(), dt=-1.0), "WindField.dt (-1)"),
    ],
)
def test_bad_input_raises_value_error_naming_the_field(make, field):
    with pytest.raises(ValueError) as info:
        make()
    assert field in str(info.value)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="altitude"):
        q.DrydenParams(altitud=10.0)


# --------------------------------------------------------------- pickling


@pytest.mark.parametrize(
    "value",
    [
        q.DrydenParams.severe(50.0),
        q.DrydenParams(altitude=20.0, rotational=True, span=0.5),
        q.WindParams(mean_velocity=[1.0, -2.0, 0.5], turbulence_enabled=True,
                     turbulence=q.DrydenParams(altitude=30.0, airspeed=4.0)),
        q.HarmonicSeries(fundamental=3.0, amplitudes=[1.0, 2.0], phases=[0.1, 0.2]),
        q.PeriodicDisturbance.thesis() + q.PeriodicDisturbance.constant(np.arange(6.0)),
    ],
    ids=["DrydenParams", "DrydenParams-rotational", "WindParams", "HarmonicSeries", "PeriodicDisturbance"],
)
def test_pickle_and_copy_round_trip(value):
    for clone in (pickle.loads(pickle.dumps(value)), copy.deepcopy(value), copy.copy(value)):
        assert clone == value
        assert type(clone) is type(value)
        assert repr(clone) == repr(value)
    if isinstance(value, q.PeriodicDisturbance):
        t = np.linspace(0.0, 2.0, 50)
        assert np.array_equal(pickle.loads(pickle.dumps(value)).evaluate_series(t), value.evaluate_series(t))


def test_params_helpers():
    p = q.DrydenParams()
    assert p == q.DrydenParams.light(10.0)
    assert p.wind_speed_at_20ft == pytest.approx(15 * 0.514444)
    assert q.DrydenParams.moderate().wind_speed_at_20ft == pytest.approx(30 * q.DrydenParams.KNOT)
    assert p.advection_speed(0.0) == p.min_advection_speed
    assert q.DrydenParams(airspeed=12.0).advection_speed(7.0) == 12.0
    assert eval(repr(p), {"DrydenParams": q.DrydenParams}) == p
    assert q.WindParams(mean_velocity=[3.0, 4.0, 9.0]).horizontal_mean_speed() == pytest.approx(5.0)
    assert set(q.DrydenParams.field_names) == {"altitude", "wind_speed_at_20ft", "airspeed", "min_advection_speed",
                                               "rotational", "span"}
    assert p.rotational is False and p.span == pytest.approx(2 * (0.25 + 0.127))


# ------------------------------------------------------------- docstrings


ENVIRONMENT_CLASSES = [q.DrydenParams, q.DrydenTurbulence, q.HarmonicSeries, q.PeriodicDisturbance,
                       q.WindParams, q.WindField, q.FundamentalSchedule, q.PeriodicSampler]


@pytest.mark.parametrize("cls", ENVIRONMENT_CLASSES, ids=lambda c: c.__name__)
def test_every_public_symbol_has_a_docstring(cls):
    assert cls.__doc__ and cls.__doc__.strip()
    missing = []
    for name, member in vars(cls).items():
        if (name.startswith("_") and name != "__init__") or name == "field_names":
            continue  # field_names: a plain tuple of names, documented in ParamsClass
        doc = getattr(member, "__doc__", None)
        if isinstance(member, (int, float)):
            continue
        # pybind11 puts the signature on the first line; the description must follow.
        lines = [line for line in (doc or "").splitlines() if line.strip()]
        described = isinstance(member, property) and doc or any(
            not line.lstrip().startswith((name + "(", "Overloaded function", "1.", "2.")) for line in lines
        )
        if not described:
            missing.append(name)
    assert not missing, f"{cls.__name__}: no docstring on {missing}"


def test_generators_in_threads_are_independent_and_reproducible():
    import threading

    results = {}

    def work(seed):
        results[seed] = _gusts(0.001, seed=seed).generate(200_000)

    threads = [threading.Thread(target=work, args=(s,)) for s in (1, 2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert np.array_equal(results[1], _gusts(0.001, seed=1).generate(200_000))
    assert not math.isclose(results[1][0, 0], results[2][0, 0])


# ------------------------------------------------------------ rotational gusts
#
# Record: the rate spectra have their corners at pi V / (4 b) = 10.4 rad/s (V = 10 m/s,
# b = 0.754 m) and V / L_w = 3.3 rad/s, so 20 s Welch segments (0.31 rad/s bins) and
# 4000 s in all resolve the two decades 1..104 rad/s around them. The narrowest band
# (0.2 decade at 1 rad/s, B = 0.097 Hz) has about 2 T_rec B = 780 degrees of freedom,
# a relative std of 5 % (0.22 dB): the 1 dB bound is a 4.5-sigma test there, wider
# in the upper bands. The rms of the rates has a relative error below 1 %
# (correlation times <= L_w / V = 0.3 s over 4000 s).
ROT_SEGMENT_SECONDS = 20.0
ROT_RECORD_SECONDS = 4000.0
ROT_BAND_DB = 1.0


def _rotational_gusts(dt, seed=11, **params):
    p = q.DrydenParams.moderate(ALTITUDE)
    p.rotational = True
    for k, v in params.items():
        setattr(p, k, v)
    return q.DrydenTurbulence(p, mean_wind_speed=MEAN_WIND, dt=dt, seed=seed)


@pytest.fixture(scope="module", params=[0.001, 0.01], ids=["dt=1ms", "dt=10ms"])
def rotational_record(request):
    dt = request.param
    gusts = _rotational_gusts(dt)
    samples = gusts.generate_with_rotation(int(round(ROT_RECORD_SECONDS / dt)))
    rates = samples[:, 3:]
    freq, pxx = signal.welch(rates, fs=1.0 / dt, window="hann",
                             nperseg=int(round(ROT_SEGMENT_SECONDS / dt)), axis=0)
    return gusts, samples, 2.0 * np.pi * freq, pxx / (2.0 * np.pi)


@pytest.mark.parametrize("component", [0, 1, 2], ids=["p", "q", "r"])
def test_welch_psd_of_rotational_gusts_follows_mil_f_8785c(rotational_record, component):
    gusts, _, omega, phi = rotational_record
    corner = np.pi * gusts.advection_speed / (4.0 * gusts.params.span)
    edges = corner * np.logspace(-1.0, 1.0, 11)
    analytic = gusts.rotational_psd(omega)[:, component]
    errors = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (omega >= lo) & (omega < hi)
        assert sel.sum() >= 2, "band narrower than two Welch bins"
        errors.append(10.0 * np.log10(phi[sel, component].mean() / analytic[sel].mean()))
    errors = np.array(errors)
    print(f"dt={gusts.dt} {'pqr'[component]}: band errors [dB] {np.round(errors, 2)}")
    assert np.max(np.abs(errors)) < ROT_BAND_DB, errors


def test_rotational_rms_matches_the_integral_of_the_spectra(rotational_record):
    gusts, samples, _, _ = rotational_record
    rms = np.sqrt(np.mean(samples[:, 3:] ** 2, axis=0))
    # The analytic variance: int_0^inf Phi, with omega = c tan(theta) to make it smooth.
    theta = np.linspace(0.0, 0.5 * np.pi, 400001)[:-1]
    corner = np.pi * gusts.advection_speed / (4.0 * gusts.params.span)
    omega = corner * np.tan(theta)
    variance = (gusts.rotational_psd(omega) * (corner / np.cos(theta) ** 2)[:, None]).sum(axis=0) * theta[1]
    np.testing.assert_allclose(gusts.rotational_sigma(), np.sqrt(variance), rtol=1e-4)
    print(f"dt={gusts.dt}: rotational std/sigma {np.round(rms / gusts.rotational_sigma(), 4)}")
    np.testing.assert_allclose(rms / gusts.rotational_sigma(), 1.0, atol=0.03)


def test_rotational_gust_signs_follow_the_frozen_field(rotational_record):
    # q_g = -dw/dx = +(1/V) dw/dt and r_g = dv/dx = -(1/V) dv/dt (field carried along +x):
    # over a band well below the lag corner the rates track the scaled derivatives.
    gusts, samples, _, _ = rotational_record
    dt, v = gusts.dt, gusts.advection_speed
    sos = signal.butter(2, 1.0, fs=1.0 / dt, output="sos")  # 1 Hz = 6.3 rad/s, below pi V/(4 b)
    smooth = signal.sosfiltfilt(sos, samples, axis=0)
    dw = np.gradient(smooth[:, 2], dt) / v
    dv = np.gradient(smooth[:, 1], dt) / v
    assert np.corrcoef(smooth[:, 4], dw)[0, 1] > 0.9
    assert np.corrcoef(smooth[:, 5], -dv)[0, 1] > 0.9


def test_rotational_option_leaves_the_linear_gusts_bit_identical():
    plain = _gusts(0.001, seed=5)
    p = q.DrydenParams.moderate(ALTITUDE)
    p.rotational = True
    rot = q.DrydenTurbulence(p, mean_wind_speed=MEAN_WIND, dt=0.001, seed=5)
    a = plain.generate_with_rotation(20000)
    b = rot.generate_with_rotation(20000)
    assert np.array_equal(a[:, :3], b[:, :3])
    assert np.all(a[:, 3:] == 0.0) and np.all(np.std(b[:, 3:], axis=0) > 0.0)
    again = q.DrydenTurbulence(p, mean_wind_speed=MEAN_WIND, dt=0.001, seed=5).generate_with_rotation(20000)
    assert np.array_equal(again, b)
    other = q.DrydenTurbulence(p, mean_wind_speed=MEAN_WIND, dt=0.001, seed=6).generate_with_rotation(20000)
    assert not np.array_equal(other[:, 3], b[:, 3])
    rot.reset(5)
    assert np.array_equal(rot.generate_with_rotation(20000), b)


def test_wind_field_rotates_the_gust_rates_into_the_world():
    turbulence = q.DrydenParams(rotational=True)
    params = q.WindParams(mean_velocity=[0.0, 6.0, 0.0], turbulence_enabled=True, turbulence=turbulence)
    wind = q.WindField(params, dt=0.01, seed=5)
    assert wind.rotational
    reference = q.DrydenTurbulence(turbulence, mean_wind_speed=6.0, dt=0.01, seed=5)
    for _ in range(200):
        wind.step()
        reference.step()
        p_g, q_g, r_g = reference.rotational_gust
        # Wind towards +y: wind x -> world +y, wind y -> world -x, z up.
        np.testing.assert_allclose(wind.angular_velocity, [-q_g, p_g, r_g], atol=1e-15)
    off = q.WindField(q.WindParams(turbulence_enabled=True), dt=0.01, seed=5)
    off.generate(10)
    assert not off.rotational and np.all(off.angular_velocity == 0.0)


def _open_loop_body_rates(w20_knots, seconds=10.0, dt=0.01):
    """The plant alone at hover (rotors held), pushed only by the wind field."""
    plant = q.Quadrotor(q.QuadrotorParams())
    turbulence = q.DrydenParams(wind_speed_at_20ft=w20_knots * q.DrydenParams.KNOT, rotational=True)
    wind = q.WindField(q.WindParams(mean_velocity=[3.0, 0.0, 0.0], turbulence_enabled=True,
                                    turbulence=turbulence), dt=dt, seed=3)
    state = plant.hover_state([0.0, 0.0, 10.0])
    command = state.rotor_speeds.copy()
    rates = []
    for _ in range(int(round(seconds / dt))):
        air = wind.step()
        plant_input = q.PlantInput(rotor_speed_command=command, wind_velocity=air,
                                   wind_angular_velocity=wind.angular_velocity, hub_drag=True)
        state = plant.step(state, plant_input, dt)
        rates.append(state.body_rates)
    return np.array(rates)


def test_rotational_gusts_drive_the_body_rates_in_proportion_to_sigma():
    # Open loop at hover, the rates obey omega' = (D_hub / I) (omega_air_b - omega) (the
    # rotors are equal, so no gyroscopic term; the linear gusts' drag acts at the CoM):
    # a linear filter of the gust rates to first order, so doubling W20 (and with it every
    # sigma) doubles the rates' std, to the second-order terms (attitude in R', Euler
    # coupling). Weak winds (1.5 and 3 kn) over 10 s keep the attitude within ~0.02 rad,
    # where those terms stay below 1 %; at 15 kn the vehicle tumbles (rates of 0.15 rad/s
    # for 20 s) and the ratio is no longer 2.
    light, double = _open_loop_body_rates(1.5), _open_loop_body_rates(3.0)
    ratio = np.std(double, axis=0) / np.std(light, axis=0)
    print(f"open-loop body-rate std [rad/s] at 1.5 kn {np.std(light, axis=0)}, ratio 3/1.5 kn {ratio}")
    assert np.all(np.std(light, axis=0) > 1e-4)
    np.testing.assert_allclose(ratio, 2.0, rtol=1e-2)
    # Without hub drag the same gusts leave the rates at zero (the point-force model).
    plant = q.Quadrotor(q.QuadrotorParams())
    state = plant.hover_state([0.0, 0.0, 10.0])
    np.testing.assert_allclose(plant.hub_rotational_drag, [0.25 * 0.0625 * 0.5, 0.25 * 0.0625 * 0.5, 0.25 * 0.0625])
    still = plant.step(state, q.PlantInput(rotor_speed_command=state.rotor_speeds, wind_angular_velocity=[1.0, 2.0, 3.0]),
                       0.01)
    assert np.all(still.body_rates == 0.0)


def _hover_body_rates(w20_knots, rotational, seed=3):
    """Closed-loop hover (chapter 7 stack) with ideal sensors and no periodic disturbance,
    so that the gusts are the only input."""
    sc = q.Scenario.hover()
    sc.periodic = q.PeriodicDisturbance()
    sc.imu = q.ImuParams(accel_noise_density=0.0, accel_bias=[0, 0, 0], accel_bias_random_walk=0.0,
                         gyro_noise_density=0.0, gyro_bias=[0, 0, 0], gyro_bias_random_walk=0.0,
                         mag_noise_density=0.0, yaw_noise_std=0.0)
    sc.position_sensor = q.PositionSensorParams(noise_std=[0, 0, 0])
    sc.estimator = q.PassThroughEstimatorParams(attitude_noise_std=0.0, attitude_bias=[0, 0, 0])
    sc.seed = seed
    sc.wind = q.WindParams(mean_velocity=[3.0, 0.0, 0.0], turbulence_enabled=True,
                           turbulence=q.DrydenParams(wind_speed_at_20ft=w20_knots * q.DrydenParams.KNOT,
                                                     rotational=rotational))
    return np.asarray(q.simulate(sc).body_rates)


def test_rotational_gusts_reach_the_attitude_in_closed_loop():
    # Same seed, rotational on minus off: the linear gusts are bit-identical, so the
    # difference is the hub-drag torque D_hub (omega_air_b - omega). The attitude loop
    # rejects most of it (D_hub / I ~ 0.07 1/s against a loop of tens of rad/s); what is
    # left grows with sigma, not exactly in proportion: the rates the -D_hub omega part
    # acts on come from the linear gusts through the sliding-mode loop, which is not
    # linear in the gust size (their std grows 2.0x roll, 2.5x pitch from 15 to 30 kn).
    diff = {}
    for w20 in (15.0, 30.0):
        on, off = _hover_body_rates(w20, True), _hover_body_rates(w20, False)
        diff[w20] = np.std(on - off, axis=0)
    print(f"closed-loop body-rate std of (on - off) [rad/s]: 15 kn {diff[15.0]}, 30 kn {diff[30.0]}")
    assert np.all(diff[15.0] > 1e-5)
    np.testing.assert_allclose(diff[30.0] / diff[15.0], 2.0, rtol=0.15)


# ------------------------------------------------- drifting fundamental w0(t)

W0 = 12.0


def _eq81(schedule, w0=W0, harmonics=10):
    return q.HarmonicSeries(fundamental=w0, amplitudes=[1.0] * harmonics, schedule=schedule)


def _on_x(series):
    return q.PeriodicDisturbance().add_series(0, series)


def _direct(theta, harmonics=10):
    return sum(np.sin(j * theta) for j in range(1, harmonics + 1))


DRIFTS = {
    "ramp": (q.FundamentalSchedule.ramp(final=20.0, start=1.0, end=4.0),
             lambda t: np.interp(t, [1.0, 4.0], [W0, 20.0])),
    "steps": (q.FundamentalSchedule.steps(times=[0.7, 2.2], values=[18.0, 14.0]),
              lambda t: np.where(t < 0.7, W0, np.where(t < 2.2, 18.0, 14.0))),
    "wobble": (q.FundamentalSchedule.wobble(amplitude=3.0, rate=2.5, phase=0.3),
               lambda t: W0 + 3.0 * np.sin(2.5 * t + 0.3)),
}


@pytest.mark.parametrize("name", list(DRIFTS))
def test_drifting_series_integrates_w0_for_its_phase(name):
    from scipy import integrate
    schedule, w0 = DRIFTS[name]
    d = _on_x(_eq81(schedule))
    t = np.array([0.35, 1.9, 2.5, 3.99, 5.0])
    # phase = quadrature of w0(t) (an independent computation), never w0(t) t
    theta = np.array([integrate.quad(w0, 0.0, ti, points=[0.7, 1.0, 2.2, 4.0], limit=200, epsabs=1e-13)[0]
                      for ti in t])
    np.testing.assert_allclose(d.evaluate_series(t)[:, 0], _direct(theta), atol=1e-9)
    np.testing.assert_allclose([schedule.fundamental_at(W0, ti) for ti in t], w0(t), atol=1e-12)
    # the naive phase w0(t) t is a different signal (the comparison above can fail)
    assert np.max(np.abs(d.evaluate_series(t)[:, 0] - _direct(w0(t) * t))) > 0.5


@pytest.mark.parametrize("name", list(DRIFTS))
def test_sampler_equals_evaluate_on_the_stage_grid(name):
    schedule, _ = DRIFTS[name]
    d = _on_x(_eq81(schedule)) + q.PeriodicDisturbance.thesis_attitude()
    spacing, n = 5e-4, 40000  # 20 s of a 1 kHz loop's RK4 stage grid
    sampler = q.PeriodicSampler(d, spacing)
    values = np.vstack([sampler.value, sampler.generate(n)])
    expected = d.evaluate_series(np.arange(n + 1) * spacing)
    # measured worst 4e-12 here; bound: eps x phase x sum_j j |a_j|, times 10
    np.testing.assert_allclose(values, expected, rtol=0, atol=2e-11)
    assert sampler.index == n and sampler.time == pytest.approx(20.0)
    assert sampler.fundamental(0) == pytest.approx(schedule.fundamental_at(W0, 20.0))
    assert sampler.fundamental(1) == pytest.approx(30 * np.pi)


def test_rotor_locked_follows_the_supplied_speed():
    locked = _on_x(_eq81(q.FundamentalSchedule.rotor_locked(ratio=0.05), w0=1.0))
    assert locked.needs_rotor_speed()
    with pytest.raises(ValueError, match=r"series\[0\]\.schedule\.kind \(rotor_locked\)"):
        locked.evaluate(0.1)
    with pytest.raises(ValueError, match="rotor_speed_max"):
        q.PeriodicSampler(locked, 5e-4)
    sampler = q.PeriodicSampler(locked, 5e-4, max_rotor_speed=600.0)
    assert sampler.needs_rotor_speed and math.isnan(sampler.fundamental(0))
    with pytest.raises(RuntimeError, match="set_rotor_speed"):
        sampler.advance()
    with pytest.raises(ValueError, match=r"PeriodicSampler.rotor_speed \(-3\)"):
        sampler.set_rotor_speed(-3.0)
    constant = q.PeriodicSampler(_on_x(_eq81(q.FundamentalSchedule(), w0=15.0)), 5e-4)
    worst = 0.0
    for _ in range(5000):  # 5 s of a 1 kHz loop: one speed per step, two stage intervals
        sampler.set_rotor_speed(300.0)
        a = sampler.generate(2)
        b = constant.generate(2)
        worst = max(worst, np.max(np.abs(a - b)))
    assert worst < 1e-11
    assert sampler.fundamental(0) == pytest.approx(15.0) and sampler.rotor_speed == 300.0


def test_constant_schedule_is_the_default_and_unchanged():
    hs = q.HarmonicSeries(fundamental=15.0, amplitudes=[1.0] * 10)
    assert hs.schedule.kind == q.FundamentalKind.constant
    assert _on_x(hs) == q.PeriodicDisturbance().add_series(0, q.HarmonicSeries(fundamental=15.0, amplitudes=[1.0] * 10))
    t = np.linspace(0.0, 50.0, 2001)
    np.testing.assert_array_equal(q.PeriodicDisturbance.thesis().evaluate_series(t)[:, 0],
                                  _on_x(hs).evaluate_series(t)[:, 0])


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: q.FundamentalSchedule(kind="ramp", ramp_final=20.0, ramp_start=2.0, ramp_end=1.0),
         "FundamentalSchedule.ramp_end (1) must be finite and > ramp_start (2)"),
        (lambda: q.FundamentalSchedule.ramp(final=-1.0, start=0.0, end=1.0), "FundamentalSchedule.ramp_final (-1)"),
        (lambda: q.FundamentalSchedule.steps(times=[1.0, 0.5], values=[3.0, 4.0]),
         "FundamentalSchedule.step_times[1] (0.5) must be > step_times[0] (1)"),
        (lambda: q.FundamentalSchedule.steps(times=[1.0], values=[0.0]), "FundamentalSchedule.step_values[0] (0)"),
        (lambda: q.FundamentalSchedule.steps(times=[1.0], values=[]), "FundamentalSchedule.step_times (size 1)"),
        (lambda: q.FundamentalSchedule.wobble(amplitude=1.0, rate=-1.0), "FundamentalSchedule.wobble_rate (-1)"),
        (lambda: _eq81(q.FundamentalSchedule.wobble(amplitude=13.0, rate=1.0)),
         "HarmonicSeries.schedule.wobble_amplitude (13) must be < the series' fundamental (12"),
        (lambda: q.FundamentalSchedule.rotor_locked(ratio=0.0), "FundamentalSchedule.rotor_ratio (0)"),
        (lambda: q.FundamentalSchedule(kind="sweep"), "FundamentalKind ('sweep') must be one of"),
        (lambda: _on_x(_eq81(q.FundamentalSchedule.ramp(final=40.0, start=0.0, end=1.0))).validate_sampling(1e-2),
         "PeriodicDisturbance.series[0].schedule.ramp_final (40) must keep the highest harmonic 10"),
        (lambda: _on_x(_eq81(q.FundamentalSchedule.rotor_locked(ratio=0.1), w0=1.0)).validate_sampling(1e-2, 600.0),
         "PeriodicDisturbance.series[0].schedule.rotor_ratio (0.1)"),
    ],
)
def test_bad_schedules_raise_value_error_naming_the_field(make, field):
    with pytest.raises(ValueError) as info:
        make()
    assert field in str(info.value)


def test_drifting_series_round_trips_through_pickle_repr_and_scenario_json():
    from quadrobust import scenario_io
    ramp = _eq81(q.FundamentalSchedule.ramp(final=20.0, start=0.0, end=20.0))
    steps = q.HarmonicSeries(fundamental=30 * np.pi, amplitudes=[2.0] * 5,
                             schedule=q.FundamentalSchedule.steps(times=[3.0, 6.5], values=[90.0, 100.0]))
    locked = _eq81(q.FundamentalSchedule.rotor_locked(ratio=0.04), w0=1.0)
    for series in (ramp, steps, locked):
        for clone in (pickle.loads(pickle.dumps(series)), copy.deepcopy(series),
                      eval(repr(series), {n: getattr(q, n) for n in ("HarmonicSeries", "FundamentalSchedule",
                                                                      "FundamentalKind")})):
            assert clone == series and clone.schedule == series.schedule
    assert ramp != _eq81(q.FundamentalSchedule.ramp(final=20.0, start=0.0, end=21.0))
    periodic = (q.PeriodicDisturbance().add_series(ramp, gains=[1, 1, 1, 0, 0, 0])
                .add_series(steps, gains=[0, 0, 0, 1, 1, 1]).add_series(2, locked, 0.5))
    assert scenario_io.periodic_from_dict(scenario_io.periodic_to_dict(periodic)) == periodic
    sc = q.Scenario.hover()
    sc.periodic = q.PeriodicDisturbance().add_series(ramp, gains=[1, 1, 1, 0, 0, 0]).add_series(steps, [0, 0, 0, 1, 1, 1])
    text = scenario_io.scenario_to_json(sc)
    assert '"kind": "ramp"' in text and '"step_values"' in text
    back = scenario_io.scenario_from_json(text)
    assert back.periodic == sc.periodic
    # In-place edits through the nested attribute reach the series.
    ramp.schedule.ramp_end = 30.0
    assert ramp.schedule.ramp_end == 30.0


def test_drifting_ramp_flies_in_the_closed_loop():
    # The loop samples D with PeriodicSampler, so a ramp needs no loop change: before the
    # ramp starts the run is bit-identical to the constant-w0 one, after it it is not.
    base = q.Scenario.hover()
    base.duration = 1.0
    base.periodic = _on_x(_eq81(q.FundamentalSchedule()))
    drifting = copy.deepcopy(base)
    drifting.periodic = _on_x(_eq81(q.FundamentalSchedule.ramp(final=20.0, start=0.5, end=0.9)))
    a, b = q.simulate(base), q.simulate(drifting)
    t = np.asarray(a.time)
    before, after = t < 0.5, t > 0.6
    assert np.array_equal(np.asarray(a.position)[before], np.asarray(b.position)[before])
    assert np.array_equal(np.asarray(a.disturbance)[before], np.asarray(b.disturbance)[before])
    assert np.max(np.abs(np.asarray(a.disturbance)[after, 0] - np.asarray(b.disturbance)[after, 0])) > 1.0
