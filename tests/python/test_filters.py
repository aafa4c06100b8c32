"""Filter bindings: QFilterParams / QFilter / design_summary.

The C++ suite tests the numerics (realisation, first-order-hold discretisation,
time-domain behaviour, validation); here we check the Python surface (keyword
construction, kinds as strings, array shapes, pickling, copies) and compare the
analytic responses with transfer functions built independently from numpy
polynomials and evaluated by scipy.signal.freqs.
"""

import copy
import math
import pickle

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P
from scipy import signal

import quadrobust as q

W_ATT = 2 * math.pi * 15.0  # eq 8.2 fundamental [rad/s]

DESIGNS = {
    "classical": dict(kind="thesis", cutoff=10.0),
    "thesis N=5 2s=20": dict(kind="thesis", cutoff=10.0, fundamental=15.0, n_bandpass=5, bandwidth=20.0),
    "thesis N=3 2s=30 floor": dict(
        kind="thesis", cutoff=10.0, fundamental=15.0, n_bandpass=3, bandwidth=30.0, lower_corner_floor=2.0
    ),
    "thesis attitude": dict(kind="thesis", cutoff=20.0, fundamental=W_ATT, n_bandpass=5, bandwidth=30.0),
    "notch N=5": dict(kind="notch", cutoff=10.0, fundamental=15.0, n_bandpass=5, bandwidth=20.0),
    "notch attitude": dict(kind="notch", cutoff=10.0, fundamental=W_ATT, n_bandpass=5, bandwidth=20.0),
    "binomial k=1": dict(kind="binomial", cutoff=10.0, order=1),
    "binomial k=3": dict(kind="binomial", cutoff=25.0, order=3),
}


def _transfer_function(kind, cutoff, fundamental=15.0, n_bandpass=0, bandwidth=20.0, order=1,
                       lower_corner_floor=0.0):
    """(num, den) polynomials in s (numpy Polynomial, ascending) of Q, built from the formulas."""
    g, sigma = cutoff, bandwidth / 2
    s = P([0.0, 1.0])
    if kind == "thesis":
        terms = [(g, g)]  # (corner, signed gain): corner/(s+corner)
        for i in range(1, n_bandpass + 1):
            a = i * fundamental + sigma
            b = max(i * fundamental - sigma, lower_corner_floor)
            terms += [(a, a), (b, -b)]
        den = P([1.0])
        for c, _ in terms:
            den = den * P([c, 1.0])
        num = P([0.0])
        for k, (c, r) in enumerate(terms):
            part = P([r])
            for j, (cj, _) in enumerate(terms):
                if j != k:
                    part = part * P([cj, 1.0])
            num = num + part
        return num, den
    if kind == "notch":
        den, h_num = P([g, 1.0]), s
        for i in range(1, n_bandpass + 1):
            w = i * fundamental
            den = den * P([w * w, 2 * sigma, 1.0])
            h_num = h_num * P([w * w, 0.0, 1.0])
        return den - h_num, den
    den = P([g, 1.0]) ** order
    return den - s**order, den


def _freqs(num, den, w):
    # scipy wants descending coefficients
    _, h = signal.freqs(num.coef[::-1], den.coef[::-1], worN=w)
    return h


# ---------------------------------------------------------------- construction


def test_keyword_constructor_as_documented():
    f = q.QFilter(cutoff=10, fundamental=15, n_bandpass=5, bandwidth=30, order=1, kind="thesis",
                  dt=1e-3, lower_corner_floor=1.0)
    assert f.params.kind == "thesis"
    assert f.params.n_bandpass == 5 and f.params.bandwidth == 30.0 and f.params.lower_corner_floor == 1.0
    assert f.dt == 1e-3 and not f.is_derivative
    assert f.order == 5  # coincident corners of Table 8.5's 2 sigma = 30 cancel (see C++ tests)
    # keywords a kind does not use may be omitted; dt defaults to 1 ms
    b = q.QFilter(kind="binomial", cutoff=20.0, order=3)
    assert b.dt == 1e-3 and b.order == 3
    d = q.QFilter(kind="notch", n_bandpass=2, derivative=True)
    assert d.is_derivative and d.order == 5
    # the params form
    p = q.QFilterParams(kind="notch", n_bandpass=5)
    f2 = q.QFilter(p, 1e-3)
    f3 = q.QFilter(params=p, dt=1e-3, derivative=True)
    assert f2.params == p and f3.is_derivative
    assert np.allclose(f3.response(7.0), 7j * f2.response(7.0), rtol=1e-15)


def test_kind_is_a_string():
    p = q.QFilterParams(kind="notch")
    assert p.kind == "notch"
    assert "kind='notch'" in repr(p)
    p.kind = "binomial"
    assert p.kind == "binomial"
    assert q.QFilterParams().kind == "thesis"
    assert eval(repr(p), {"QFilterParams": q.QFilterParams}) == p
    assert p.to_dict()["kind"] == "binomial"
    assert "kind" in q.QFilterParams.field_names


@pytest.mark.parametrize("bad", ["lowpass", "Notch", "", 3, None])
def test_bad_kind_raises_value_error_naming_the_field(bad):
    with pytest.raises(ValueError, match=r"QFilterParams\.kind .* must be one of 'thesis', 'notch', 'binomial'"):
        q.QFilterParams(kind=bad)
    p = q.QFilterParams()
    with pytest.raises(ValueError, match=r"QFilterParams\.kind"):
        p.kind = bad
    with pytest.raises(ValueError, match=r"QFilterParams\.kind"):
        q.QFilter(kind=bad)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        (dict(n_bandpass=-1), r"QFilterParams\.n_bandpass \(-1\)"),
        (dict(bandwidth=0.0, n_bandpass=2), r"QFilterParams\.bandwidth \(0\)"),
        (dict(cutoff=float("nan")), r"QFilterParams\.cutoff \(nan\)"),
        (dict(dt=0.0), r"QFilter\.dt \(0\)"),
        (dict(fundamental=W_ATT, n_bandpass=5, dt=1e-2), r"n_bandpass.*harmonics above Nyquist"),
        (dict(n_bandpass=3, bandwidth=30.0), r"QFilterParams\.bandwidth \(30\).*lower_corner_floor"),
        (dict(kind="notch", n_bandpass=3, bandwidth=30.0), r"QFilterParams\.bandwidth \(30\).*complex"),
        (dict(kind="binomial", order=0), r"QFilterParams\.order \(0\)"),
    ],
)
def test_bad_values_raise_value_error(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        q.QFilter(**kwargs)


def test_params_keyword_errors():
    with pytest.raises(TypeError, match="unexpected keyword 'sigma'"):
        q.QFilterParams(sigma=3.0)
    with pytest.raises(ValueError, match=r"QFilterParams\.n_bandpass"):
        q.QFilterParams(n_bandpass=-2)
    p = q.QFilterParams(bandwidth=30.0)
    assert p.sigma() == 15.0
    with pytest.raises(ValueError, match="harmonics above Nyquist"):
        q.QFilterParams(n_bandpass=5, fundamental=W_ATT).validate_sampling(1e-2)


# ---------------------------------------------------------------- shapes


@pytest.fixture
def notch():
    return q.QFilter(**DESIGNS["notch N=5"])


@pytest.mark.parametrize("method", ["response", "discrete_response", "realised_response"])
def test_frequency_arguments(notch, method):
    f = getattr(notch, method)
    w = np.linspace(0.0, 300.0, 7)
    ref = np.array([f(float(x)) for x in w])
    assert isinstance(f(3.0), complex)
    assert isinstance(f(3), complex)
    assert isinstance(f(np.float64(3.0)), complex)
    assert f(3) == f(3.0)
    out = f(w)
    assert out.shape == (7,) and out.dtype == np.complex128
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(f(list(w)), ref)
    np.testing.assert_array_equal(f(w.reshape(7, 1)), ref.reshape(7, 1))
    np.testing.assert_array_equal(f(w.reshape(1, 7)), ref.reshape(1, 7))
    grid = np.asfortranarray(np.arange(12.0).reshape(3, 4))
    np.testing.assert_array_equal(f(grid), np.vectorize(lambda x: f(float(x)))(grid))
    np.testing.assert_array_equal(f(w[::2]), ref[::2])
    np.testing.assert_array_equal(f(np.arange(7)), np.array([f(float(x)) for x in range(7)]))
    assert f(np.array([])).shape == (0,)


def test_module_level_responses_and_bands():
    p = q.QFilterParams(**DESIGNS["thesis N=5 2s=20"])
    f = q.QFilter(p, 1e-3)
    w = np.logspace(-1, 3, 50)
    np.testing.assert_array_equal(q.q_filter_response(p, w), f.response(w))
    np.testing.assert_allclose(q.q_filter_sensitivity(p, w), 1 - f.response(w), rtol=0, atol=1e-15)
    bank = sum(f.band_response(i, w) for i in range(p.n_bandpass + 1))
    np.testing.assert_allclose(bank, f.response(w), rtol=0, atol=1e-14)
    assert all(f.band_response(i, 0.0) == 0 for i in range(1, 6))
    with pytest.raises(ValueError, match="band"):
        f.band_response(6, 1.0)


def test_filter_equals_repeated_update(rng):
    u = rng.standard_normal(2000) + np.linspace(0.0, 3.0, 2000)
    for name, kwargs in DESIGNS.items():
        for derivative in (False, True):
            a = q.QFilter(**kwargs, derivative=derivative)
            b = q.QFilter(**kwargs, derivative=derivative)
            y = a.filter(u)
            assert y.shape == u.shape and y.dtype == np.float64
            np.testing.assert_array_equal(y, [b.update(x) for x in u], err_msg=name)
    a = q.QFilter(**DESIGNS["notch N=5"])
    assert a.filter(u.reshape(-1, 1)).shape == (2000, 1)
    a, b = q.QFilter(**DESIGNS["notch N=5"]), q.QFilter(**DESIGNS["notch N=5"])
    np.testing.assert_array_equal(a.filter(u[::3]), b.filter(np.ascontiguousarray(u[::3])))
    assert a.filter([1.0, 2.0]).shape == (2,)
    with pytest.raises(ValueError, match=r"QFilter\.filter\.u \(shape \(2, 3\)\)"):
        a.filter(np.zeros((2, 3)))


def test_reset_and_constant_input():
    f = q.QFilter(**DESIGNS["thesis N=5 2s=20"])
    f.reset(2.0)
    np.testing.assert_allclose(f.filter(np.full(100, 2.0)), 2.0, rtol=0, atol=1e-12)
    d = q.QFilter(**DESIGNS["thesis N=5 2s=20"], derivative=True)
    d.reset(2.0)
    np.testing.assert_allclose(d.filter(np.full(100, 2.0)), 0.0, rtol=0, atol=1e-10)
    f.reset()
    assert f.update(0.0) == 0.0


def test_poles(notch):
    s = notch.poles()
    z = notch.discrete_poles()
    assert s.shape == (notch.order,) and s.dtype == np.complex128
    np.testing.assert_allclose(z, np.exp(s * notch.dt), rtol=1e-14)
    assert np.all(s.real < 0) and np.all(np.abs(z) < 1)
    _, den = _transfer_function(**DESIGNS["notch N=5"])
    roots = den.roots()
    nearest = roots[np.argmin(np.abs(s[:, None] - roots[None, :]), axis=1)]
    np.testing.assert_allclose(s, nearest, rtol=1e-9)
    assert len(set(nearest)) == len(roots)  # one-to-one


# ---------------------------------------------------------------- pickling, copies, repr


def test_pickle_and_repr():
    p = q.QFilterParams(**DESIGNS["thesis N=3 2s=30 floor"])
    assert pickle.loads(pickle.dumps(p)) == p
    f = q.QFilter(p, 2e-3, derivative=True)
    f.filter(np.sin(np.arange(50.0)))
    g = pickle.loads(pickle.dumps(f))
    assert g.params == p and g.dt == 2e-3 and g.is_derivative
    fresh = q.QFilter(p, 2e-3, derivative=True)
    u = np.cos(np.arange(30.0))
    np.testing.assert_array_equal(g.filter(u), fresh.filter(u))  # pickling restores a reset filter
    assert repr(f) == (
        "QFilter(params=QFilterParams(kind='thesis', cutoff=10.0, fundamental=15.0, n_bandpass=3, "
        "bandwidth=30.0, order=1, lower_corner_floor=2.0, numerator=[], denominator=[]), dt=0.002, "
        "derivative=True)"
    )


def test_copy_keeps_state():
    f = q.QFilter(**DESIGNS["notch N=5"])
    f.filter(np.sin(np.arange(50.0)))
    c = copy.copy(f)
    d = copy.deepcopy(f)
    u = np.cos(np.arange(30.0))
    y = f.filter(u)
    np.testing.assert_array_equal(c.filter(u), y)
    np.testing.assert_array_equal(d.filter(u), y)


# ---------------------------------------------------------------- design summary


def test_design_summary_fields():
    f = q.QFilter(**DESIGNS["notch N=5"])
    d = f.design_summary()
    assert isinstance(d, q.QFilterDesign)
    assert d.harmonic_frequencies.shape == (10,) and d.harmonic_sensitivity.shape == (10,)
    np.testing.assert_array_equal(d.harmonic_frequencies, 15.0 * np.arange(1, 11))
    np.testing.assert_allclose(d.harmonic_sensitivity, np.abs(1 - f.response(d.harmonic_frequencies)),
                               rtol=0, atol=1e-14)
    assert np.all(d.harmonic_sensitivity[:5] < 1e-12)  # the notches
    assert d.low_frequency == 1.0  # 0.1 * cutoff
    assert d.low_frequency_sensitivity == pytest.approx(abs(1 - f.response(1.0)), abs=1e-15)
    w = np.logspace(-2, 4, 20001)
    assert d.max_gain >= np.abs(f.response(w)).max() * (1 - 1e-12)
    assert d.max_gain == pytest.approx(abs(f.response(d.max_gain_frequency)), rel=1e-15)
    e = q.design_summary(f.params, n_harmonics=3, low_frequency=0.5)
    assert e.harmonic_sensitivity.shape == (3,) and e.low_frequency == 0.5
    assert pickle.loads(pickle.dumps(e)) == e
    with pytest.raises(ValueError, match=r"design_summary\.n_harmonics \(-1\)"):
        f.design_summary(n_harmonics=-1)


def test_design_summary_of_thesis_tables():
    """The figures a researcher compares: Table 8.5's two bandwidths against the classical DOB."""
    narrow = q.design_summary(q.QFilterParams(n_bandpass=5, bandwidth=20.0))
    wide = q.design_summary(q.QFilterParams(n_bandpass=5, bandwidth=30.0, lower_corner_floor=1.0))
    classical = q.design_summary(q.QFilterParams())
    # bands capture more of each harmonic than the classical low-pass ...
    assert np.all(narrow.harmonic_sensitivity[:5] < classical.harmonic_sensitivity[:5])
    # ... but a difference of first-order low-passes peaks above 1
    assert narrow.max_gain > 1.2 and wide.max_gain > narrow.max_gain
    assert classical.max_gain == pytest.approx(1.0)


# ---------------------------------------------------------------- against scipy


@pytest.mark.parametrize("name", list(DESIGNS))
def test_response_matches_scipy_freqs(name):
    kwargs = DESIGNS[name]
    num, den = _transfer_function(**kwargs)
    w = np.logspace(-2, 3.5, 400)
    f = q.QFilter(**kwargs, dt=1e-4)
    h = _freqs(num, den, w)
    np.testing.assert_allclose(f.response(w), h, rtol=1e-9, atol=0)
    np.testing.assert_allclose(f.realised_response(w), h, rtol=1e-9, atol=0)
    d = q.QFilter(**kwargs, dt=1e-4, derivative=True)
    np.testing.assert_allclose(d.response(w), _freqs(num * P([0.0, 1.0]), den, w), rtol=1e-9, atol=0)
    np.testing.assert_allclose(d.realised_response(w), 1j * w * h, rtol=1e-9, atol=0)


def _modal_state_space(kind, cutoff, fundamental=15.0, n_bandpass=0, bandwidth=20.0, order=1,
                       lower_corner_floor=0.0):
    """A well-conditioned real (A, B, C, D) of Q: diagonal / 2x2 blocks from the poles and
    residues N(p)/D'(p) of the polynomial form (a companion form of this order is too
    ill-conditioned for an accurate matrix exponential). Binomial: scipy's tf2ss."""
    num, den = _transfer_function(kind, cutoff, fundamental, n_bandpass, bandwidth, order,
                                  lower_corner_floor)
    if kind == "binomial":
        return signal.tf2ss(num.coef[::-1], den.coef[::-1])
    g, sigma = cutoff, bandwidth / 2
    if kind == "thesis":
        corners = [(g, g)]
        for i in range(1, n_bandpass + 1):
            corners += [(i * fundamental + sigma, i * fundamental + sigma),
                        (max(i * fundamental - sigma, lower_corner_floor), -max(i * fundamental - sigma, lower_corner_floor))]
        n = len(corners)
        return (np.diag([-c for c, _ in corners]), np.ones((n, 1)),
                np.array([[r for _, r in corners]]), np.zeros((1, 1)))
    blocks, cs = [], []
    dden = den.deriv()
    blocks.append(np.array([[-g]]))
    cs.append([(num(-g) / dden(-g)).real])
    for i in range(1, n_bandpass + 1):
        w = i * fundamental
        p = complex(-sigma, math.sqrt(w * w - sigma * sigma))
        r = num(p) / dden(p)
        blocks.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
        cs.append([2 * r.real, -2 * r.imag])
    a = np.zeros((sum(len(b) for b in blocks),) * 2)
    b = np.zeros((a.shape[0], 1))
    k = 0
    for blk in blocks:
        m = len(blk)
        a[k:k + m, k:k + m] = blk
        b[k, 0] = 1.0
        k += m
    return a, b, np.array([sum(cs, [])]), np.zeros((1, 1))


@pytest.mark.parametrize("name", list(DESIGNS))
def test_discrete_response_matches_scipy_first_order_hold(name):
    """discrete_response against scipy's first-order-hold discretisation (cont2discrete)."""
    kwargs = DESIGNS[name]
    dt = 1e-3
    ad, bd, cd, dd, _ = signal.cont2discrete(_modal_state_space(**kwargs), dt, method="foh")
    w = np.linspace(0.0, math.pi / dt, 301)
    eye = np.eye(ad.shape[0])
    hd = np.array([(cd @ np.linalg.solve(np.exp(1j * x * dt) * eye - ad, bd) + dd)[0, 0] for x in w])
    f = q.QFilter(**kwargs, dt=dt)
    np.testing.assert_allclose(f.discrete_response(w), hd, rtol=1e-9, atol=1e-12)
    # and the state-space built here is the same continuous Q
    a, b, c, d = _modal_state_space(**kwargs)
    hc = np.array([(c @ np.linalg.solve(1j * x * np.eye(a.shape[0]) - a, b) + d)[0, 0] for x in w[1:]])
    np.testing.assert_allclose(f.response(w[1:]), hc, rtol=1e-9)


# ---- retune (issue 14) and the design cache (issue 16)

RETUNE_CASES = {
    "thesis N=5": (dict(kind="thesis", cutoff=10.0, fundamental=15.0, n_bandpass=5, bandwidth=20.0),
                   [16.0, 12.5, 30.0, 15.0]),
    # Table 8.5: 2 sigma = 30 with a floor merges corners at w0 = 15 (order 5, else 11).
    "thesis Table 8.5": (dict(kind="thesis", cutoff=10.0, fundamental=15.0, n_bandpass=5, bandwidth=30.0,
                              lower_corner_floor=1.0), [15.5, 15.0, 7.5, 20.0]),
    "notch N=5": (dict(kind="notch", cutoff=10.0, fundamental=15.0, n_bandpass=5, bandwidth=20.0),
                  [16.0, 12.5, 30.0, 15.0]),
    "notch attitude": (dict(kind="notch", cutoff=10.0, fundamental=W_ATT, n_bandpass=5, bandwidth=20.0),
                       [80.0, 100.0, W_ATT]),
}
OMEGAS = np.array([0.0, 0.5, 7.0, 15.0, 31.0, 94.2, 300.0, 1500.0])


def _close(a, b, tol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    return np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b)))


@pytest.mark.parametrize("name", sorted(RETUNE_CASES))
@pytest.mark.parametrize("derivative", [False, True])
def test_retune_equals_a_fresh_design(name, derivative):
    design, sequence = RETUNE_CASES[name]
    f = q.QFilter(**design, derivative=derivative)
    f.filter(np.sin(0.05 * np.arange(100)))
    orders = set()
    for w0 in sequence:
        f.retune(w0)
        fresh = q.QFilter(**{**design, "fundamental": w0}, derivative=derivative)
        assert f.params.fundamental == w0
        assert f.order == fresh.order
        orders.add(f.order)
        assert _close(f.poles(), fresh.poles())
        assert _close(f.discrete_poles(), fresh.discrete_poles())
        assert _close(f.discrete_response(OMEGAS), fresh.discrete_response(OMEGAS))
        assert _close(f.realised_response(OMEGAS), fresh.realised_response(OMEGAS))
        assert _close(f.response(OMEGAS), fresh.response(OMEGAS))
        # retune + reset(u0) runs as a fresh filter reset(u0)
        f.reset(0.8)
        fresh.reset(0.8)
        u = np.cos(0.3 * np.arange(150))
        assert _close(f.filter(u), fresh.filter(u))
    if name == "thesis Table 8.5":
        assert {5, 11} <= orders  # the order followed w0: 11 at 15.5, 5 at 15 (corners merged)


@pytest.mark.parametrize("name", sorted(RETUNE_CASES))
@pytest.mark.parametrize("derivative", [False, True])
def test_retune_keeps_the_output_continuous(name, derivative):
    """Jump J = |y_retuned - y_kept| on the first step after a retune (same input u_n):
    J = |F' - F| |u_n - u_{n-1}| (F the feedthrough), so 0 for a held input and below
    the input's step (Q) or the step over dt (s Q)."""
    design, _ = RETUNE_CASES[name]
    rng = np.random.default_rng(14)
    dt = 1e-3
    f = q.QFilter(**design, derivative=derivative)
    u_last, t = 0.0, 0
    for _ in range(25):
        w0 = design["fundamental"] * rng.uniform(0.8, 1.25)
        # a random walk plus the current fundamental, so every mode is excited
        n = int(rng.integers(1, 80))
        walk = u_last + 0.05 * rng.normal(0.0, 1.0, n).cumsum()
        drive = walk + 0.3 * np.sin(f.params.fundamental * dt * (t + np.arange(n)))
        t += n
        f.filter(drive)
        u_last = float(drive[-1])
        feed_before = q.QFilter(**{**design, "fundamental": f.params.fundamental}, derivative=derivative).update(1.0)
        feed_after = q.QFilter(**{**design, "fundamental": w0}, derivative=derivative).update(1.0)
        for step in (0.0, float(rng.normal(0.0, 0.5))):
            kept, moved = copy.copy(f), copy.copy(f)
            moved.retune(w0)
            y_kept, y_moved = kept.update(u_last + step), moved.update(u_last + step)
            jump = abs(y_moved - y_kept)
            scale = max(1.0, abs(y_kept))
            assert jump == pytest.approx(abs(feed_after - feed_before) * abs(step), abs=1e-9 * scale)
            assert jump <= (abs(step) / dt if derivative else abs(step)) + 1e-9 * scale
        f.retune(w0)


def test_retune_rejects_other_kinds_and_bad_fundamentals_unchanged():
    with pytest.raises(ValueError, match="binomial"):
        q.QFilter(kind="binomial", order=2).retune(20.0)
    tf = q.QFilter(q.QFilterParams(kind="transfer_function", numerator=[100.0], denominator=[1.0, 20.0, 100.0]), 1e-3)
    with pytest.raises(ValueError, match="transfer_function"):
        tf.retune(20.0)
    f = q.QFilter(kind="notch", fundamental=15.0, n_bandpass=5, bandwidth=20.0)
    f.filter(np.sin(0.1 * np.arange(50)))
    before = copy.copy(f)
    for bad, field in ((-1.0, "fundamental"), (float("nan"), "fundamental"), (10.0, "bandwidth"),
                       (650.0, "n_bandpass")):
        with pytest.raises(ValueError, match=field):
            f.retune(bad)
    assert f.params.fundamental == 15.0
    u = np.cos(0.2 * np.arange(60))
    assert np.array_equal(f.filter(u), before.filter(u))


@pytest.fixture
def fresh_cache():
    q.QFilter.cache_set_enabled(True)
    q.QFilter.cache_clear()
    yield
    q.QFilter.cache_set_enabled(True)
    q.QFilter.cache_clear()


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_cached_filters_are_bit_identical(name, fresh_cache):
    u = np.sin(0.37 * np.arange(300)) + 0.01 * np.arange(300)
    for derivative in (False, True):
        q.QFilter.cache_set_enabled(False)
        fresh = q.QFilter(**DESIGNS[name], derivative=derivative).filter(u)
        q.QFilter.cache_set_enabled(True)
        stats = q.QFilter.cache_stats()
        first = q.QFilter(**DESIGNS[name], derivative=derivative).filter(u)
        second = q.QFilter(**DESIGNS[name], derivative=derivative).filter(u)
        after = q.QFilter.cache_stats()
        assert after["misses"] == stats["misses"] + 1 and after["hits"] == stats["hits"] + 1
        assert np.array_equal(first, fresh) and np.array_equal(second, fresh)


def test_design_cache_controls_and_prototype_isolation(fresh_cache):
    design = RETUNE_CASES["thesis Table 8.5"][0]
    u = np.cos(0.2 * np.arange(200))
    q.QFilter.cache_set_enabled(False)
    assert not q.QFilter.cache_enabled()
    reference = q.QFilter(**design).filter(u)
    assert q.QFilter.cache_stats()["entries"] == 0  # nothing stored while off
    q.QFilter.cache_set_enabled(True)
    a = q.QFilter(**design)
    a.retune(17.0)  # must not touch the cached prototype
    a.filter(u)
    b = q.QFilter(**design)
    assert b.params.fundamental == 15.0
    assert np.array_equal(b.filter(u), reference)
    stats = q.QFilter.cache_stats()
    assert stats["entries"] == 1 and stats["hits"] == 1 and stats["states"] == b.order
    assert stats["max_entries"] >= 1 and stats["max_states"] >= stats["states"]
    q.QFilter.cache_clear()
    assert q.QFilter.cache_stats() == {**stats, "hits": 0, "misses": 0, "entries": 0, "states": 0}
