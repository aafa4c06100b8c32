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
        q.WindParams(mean_velocity=[1.0, -2.0, 0.5], turbulence_enabled=True,
                     turbulence=q.DrydenParams(altitude=30.0, airspeed=4.0)),
        q.HarmonicSeries(fundamental=3.0, amplitudes=[1.0, 2.0], phases=[0.1, 0.2]),
        q.PeriodicDisturbance.thesis() + q.PeriodicDisturbance.constant(np.arange(6.0)),
    ],
    ids=["DrydenParams", "WindParams", "HarmonicSeries", "PeriodicDisturbance"],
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
    assert set(q.DrydenParams.field_names) == {"altitude", "wind_speed_at_20ft", "airspeed", "min_advection_speed"}


# ------------------------------------------------------------- docstrings


ENVIRONMENT_CLASSES = [q.DrydenParams, q.DrydenTurbulence, q.HarmonicSeries, q.PeriodicDisturbance,
                       q.WindParams, q.WindField]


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
