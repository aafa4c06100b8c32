"""Q-filter frequency-domain design (thesis ch. 4, eq 4.2-4.4): sensitivity at the
harmonics against the C++ response, the small-gain margin against the inner loop's
poles, the eq 4.2/4.4 transfers against their closed forms, python-control interop."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import quadrobust as qr  # noqa: E402
from quadrobust import design  # noqa: E402

W0 = 15.0  # eq 8.1 fundamental [rad/s]
DESIGNS = {
    "classical": qr.QFilterParams(kind="thesis", n_bandpass=0),
    "thesis N=5 2s=30": qr.QFilterParams(kind="thesis", n_bandpass=5, bandwidth=30.0,
                                         lower_corner_floor=1.0),
    "thesis N=5 2s=20": qr.QFilterParams(kind="thesis", n_bandpass=5, bandwidth=20.0),
    "thesis N=3 2s=10": qr.QFilterParams(kind="thesis", n_bandpass=3, bandwidth=10.0),
    "notch N=5 2s=20": qr.QFilterParams(kind="notch", n_bandpass=5, bandwidth=20.0),
    "attitude thesis": qr.QFilterParams(kind="thesis", cutoff=30.0, fundamental=30 * np.pi,
                                        n_bandpass=5, bandwidth=30.0, lower_corner_floor=1.0),
    "attitude notch": qr.QFilterParams(kind="notch", cutoff=30.0, fundamental=30 * np.pi,
                                       n_bandpass=5, bandwidth=30.0),
    "binomial k=1": qr.QFilterParams(kind="binomial", order=1),
    "binomial k=3": qr.QFilterParams(kind="binomial", order=3, cutoff=20.0),
}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("name", DESIGNS)
def test_sensitivity_and_response_are_the_cpp_ones(name):
    p = DESIGNS[name]
    q = qr.QFilter(p, 1e-4)
    w = design.default_frequencies(p)
    np.testing.assert_allclose(design.q_response(q, w), q.response(w), rtol=1e-14, atol=0)
    np.testing.assert_allclose(design.sensitivity(p, w), 1.0 - q.response(w), rtol=0,
                               atol=1e-12)
    # and what the C++ design summary reports at the harmonics
    h = design.harmonic_frequencies(p, 10)
    summary = q.design_summary(10)
    np.testing.assert_allclose(np.abs(design.sensitivity(q, h)), summary.harmonic_sensitivity,
                               rtol=1e-12, atol=1e-15)


def test_notch_is_zero_at_the_harmonics_thesis_bank_only_partly():
    h = W0 * np.arange(1, 6)
    notch = np.abs(design.sensitivity(DESIGNS["notch N=5 2s=20"], h))
    bank20 = np.abs(design.sensitivity(DESIGNS["thesis N=5 2s=20"], h))
    bank30 = np.abs(design.sensitivity(DESIGNS["thesis N=5 2s=30"], h))
    classical = np.abs(design.sensitivity(DESIGNS["classical"], h))
    print("|1-Q| at 15..75 rad/s: notch", notch, "\n  thesis 2s=20", bank20.round(3),
          "\n  thesis 2s=30", bank30.round(3), "\n  classical", classical.round(3))
    assert np.all(notch < 1e-9)
    # the C++ discrete notch is within (w dt)^2/12-ish of zero (q_filter.hpp): small, not 0
    q = qr.QFilter(DESIGNS["notch N=5 2s=20"], 1e-3)
    assert np.all(np.abs(1.0 - q.discrete_response(h)) < 1e-2)
    # the bank of eq 4.6 only partly removes the harmonics, but more than the classical DOB
    assert np.all(bank20 < classical) and np.all(bank30 < classical)
    assert np.all(bank20 > 0.3)
    # the sixth harmonic lies outside a 5-band notch: barely attenuated
    assert abs(design.sensitivity(DESIGNS["notch N=5 2s=20"], [6 * W0])[0]) > 0.5


def test_robustness_margin_constant_delta_is_peak_q_times_delta():
    for name, p in DESIGNS.items():
        peak = qr.design_summary(p, 1).max_gain
        for delta in (0.3, -0.13, 0.2 + 0.1j):
            margin = design.robustness_margin(p, delta)
            assert margin == pytest.approx(peak * abs(delta), rel=1e-9), name
    # every form of Delta gives the same number
    p = DESIGNS["thesis N=5 2s=30"]
    w = design.default_frequencies(p)
    ref = design.robustness_margin(p, 0.3, w)
    assert design.robustness_margin(p, lambda s: 0.3 + 0 * s, w) == pytest.approx(ref, rel=1e-15)
    assert design.robustness_margin(p, np.full(w.size, 0.3), w) == pytest.approx(ref, rel=1e-15)
    print(f"thesis N=5 2s=30: max|Q| = {ref / 0.3:.4f}; 15 % mass error (Delta = 1/1.15 - 1): "
          f"margin {design.robustness_margin(p, 1 / 1.15 - 1):.4f}")


def _inner_loop_poles(p, delta):
    """Roots of den + delta num: the poles of 1 / (1 + Q delta) for a constant delta."""
    num, den = design.transfer_coefficients(p)
    return np.roots(np.polyadd(den, delta * num))


@pytest.mark.parametrize("name", DESIGNS)
def test_small_gain_margin_below_one_means_stable_inner_loop(name):
    p = DESIGNS[name]
    peak = qr.design_summary(p, 1).max_gain
    for delta in (0.95 / peak, -0.95 / peak):
        assert design.robustness_margin(p, delta) < 1.0
        poles = _inner_loop_poles(p, delta)
        assert np.all(poles.real < 0), (name, delta, poles)
    # Delta = -1 (G = 0) makes 1 + Q Delta = 1 - Q, zero at s = 0 since Q(0) = 1: the
    # margin is >= 1 and the loop has a pole at the origin
    assert design.robustness_margin(p, -1.0) >= 1.0
    assert np.min(np.abs(_inner_loop_poles(p, -1.0))) < 1e-6


def test_frequency_dependent_delta_and_python_control_delta():
    control = pytest.importorskip("control")
    p = DESIGNS["thesis N=5 2s=30"]
    w = design.default_frequencies(p)
    # a high-frequency model error (unmodelled lag): Delta = -s / (s + 50)
    delta_tf = control.tf([-1.0, 0.0], [1.0, 50.0])
    by_tf = design.robustness_margin(p, delta_tf, w)
    by_callable = design.robustness_margin(p, lambda s: -s / (s + 50.0), w)
    expected = np.max(np.abs(design.q_response(p, w) * (-1j * w / (1j * w + 50.0))))
    assert by_tf == pytest.approx(expected, rel=1e-12)
    assert by_callable == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError, match="continuous"):
        design.robustness_margin(p, control.tf([1.0], [1.0, 0.5], 0.01), w)


def test_noise_and_disturbance_transfers_eq_4_2_and_4_4():
    p = DESIGNS["thesis N=5 2s=30"]
    w = np.logspace(-1, 3, 200)
    qq = design.q_response(p, w)
    # without model error the noise reaches y through Q itself
    np.testing.assert_allclose(design.noise_transfer(p, w), qq, rtol=1e-15)
    # 15 % heavier plant: G = G_n m_n / m, Delta = 1/1.15 - 1
    m_n, m = 1.15, 1.15 * 1.15
    delta = m_n / m - 1.0
    gn = 1.0 / (m_n * (1j * w) ** 2)
    g = 1.0 / (m * (1j * w) ** 2)
    eq_4_4 = g * qq / (qq * (g - gn) + gn)
    eq_4_2 = g * gn * (1.0 - qq) / (qq * (g - gn) + gn)
    np.testing.assert_allclose(design.noise_transfer(p, w, delta), eq_4_4, rtol=1e-12)
    np.testing.assert_allclose(design.disturbance_transfer(p, w, delta=delta), eq_4_2,
                               rtol=1e-9)
    # nominal plant: G_Dy = G_n (1 - Q), default G_n = 1 / (m_n s^2) with m_n = 1.15 kg
    np.testing.assert_allclose(design.disturbance_transfer(p, w), gn * (1.0 - qq), rtol=1e-9)
    double_integrator = design.disturbance_transfer(p, w, nominal_plant=lambda s: 1 / s ** 2)
    np.testing.assert_allclose(double_integrator, (1.0 - qq) / (1j * w) ** 2, rtol=1e-9)


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("derivative", [False, True])
def test_to_control_matches_response(name, derivative):
    control = pytest.importorskip("control")
    q = qr.QFilter(DESIGNS[name], 1e-4, derivative)
    tf = q.to_control()
    assert isinstance(tf, control.TransferFunction)
    np.testing.assert_array_equal(design.to_control(q).num[0][0], tf.num[0][0])
    w = np.logspace(-3, 4, 2000)
    a = np.asarray(tf(1j * w))
    b = q.response(w)
    err = np.max(np.abs(a - b) / np.abs(b))
    print(f"{name} derivative={derivative}: order {len(tf.den[0][0]) - 1}, max rel err {err:.2e}")
    assert err < 1e-9
    # same poles as the C++ modal realisation
    # same poles as the C++ modal realisation (compared as the monic denominator: a
    # root finder resolves the binomial's k-fold pole only to eps^(1/k))
    den = tf.den[0][0] / tf.den[0][0][0]
    np.testing.assert_allclose(den, np.poly(q.poles()).real, rtol=1e-9)
    # a params object gives Q itself
    if not derivative:
        np.testing.assert_allclose(np.asarray(design.to_control(DESIGNS[name])(1j * w)), b,
                                   rtol=1e-9)


def test_to_control_method_is_attached_and_documented():
    assert "TransferFunction" in qr.QFilter.to_control.__doc__


@pytest.mark.parametrize("name", ["classical", "thesis N=5 2s=30", "notch N=5 2s=20",
                                  "binomial k=3"])
def test_design_figure(name):
    p = DESIGNS[name]
    fig = design.q_design_figure(p, delta=1 / 1.15 - 1)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert ax.get_ylabel().strip()
    assert fig.axes[-1].get_xlabel() == "frequency [rad/s]"
    texts = " ".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())
    assert "max |Q|" in texts and "|Q Delta|" in texts
    # the harmonics given are marked: one dotted vertical each on every panel
    fig = design.q_design_figure(qr.QFilter(p, 1e-3), harmonics=W0 * np.arange(1, 4))
    assert sum(1 for line in fig.axes[1].lines if line.get_linestyle() == ":") == 3


def test_bad_inputs():
    p = DESIGNS["classical"]
    with pytest.raises(TypeError, match="QFilter"):
        design.sensitivity("thesis")
    with pytest.raises(ValueError, match="harmonics"):
        design.harmonic_frequencies(p, -2)
    with pytest.raises(ValueError, match="harmonics"):
        design.harmonic_frequencies(p, [15.0, -1.0])
    with pytest.raises(ValueError, match="delta"):
        design.robustness_margin(p, np.ones(3), np.logspace(0, 1, 5))
    with pytest.raises(ValueError, match="w must"):
        design.sensitivity(p, [[1.0, 2.0]])
    with pytest.raises(ValueError, match="mass"):
        design.nominal_position_plant(-1.0)
    with pytest.raises(ValueError, match="QFilterParams"):
        design.sensitivity(qr.QFilterParams(kind="notch", n_bandpass=2, bandwidth=40.0))


@pytest.mark.parametrize("name", ["notch N=5 2s=20", "thesis N=5 2s=30", "classical"])
def test_design_figure_markers_and_legends_stay_clear(name):
    """Every marker lies wholly inside its log axes (a notch's exact zeros included) and
    no legend covers a panel."""
    fig = design.q_design_figure(DESIGNS[name], harmonics=W0 * np.arange(1, 6),
                                 delta=1 / 1.15 - 1)
    fig.canvas.draw()
    for ax in fig.axes:
        box = ax.get_window_extent()
        legend = ax.get_legend()
        assert legend is not None and not legend.get_window_extent().overlaps(box)
        for line in ax.lines:
            if line.get_marker() in (None, "None", "", " "):
                continue
            radius = 0.5 * line.get_markersize() * fig.dpi / 72.0
            xy = ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()]))
            assert np.all(np.isfinite(xy)), line.get_label()
            assert np.all(xy[:, 1] - radius >= box.y0 - 0.5), line.get_label()
            assert np.all(xy[:, 1] + radius <= box.y1 + 0.5), line.get_label()
            assert np.all((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1)), line.get_label()


def test_design_figure_follows_pyplot_convention():
    """No fig given: a pyplot figure (plt.show() shows it); fig given: pyplot untouched."""
    before = set(plt.get_fignums())
    fig = design.q_design_figure(DESIGNS["classical"])
    assert fig.number in set(plt.get_fignums()) - before
    plt.close(fig)
    before = plt.get_fignums()
    given = Figure()
    assert design.q_design_figure(DESIGNS["classical"], fig=given) is given
    assert plt.get_fignums() == before


def test_design_figure_shows_the_position_loops_margins_for_the_chosen_q():
    """With scenario=, a fourth panel: the closed position loop with this Q as the
    acceleration DOB's, its margins annotated (the numbers of fig.loop_analysis)."""
    s = qr.Scenario.hover()
    before = repr(s)
    fig = design.q_design_figure(DESIGNS["thesis N=5 2s=30"], scenario=s)
    assert repr(s) == before  # the scenario is not changed
    assert len(fig.axes) == 4 and fig.axes[-1].get_xlabel() == "frequency [rad/s]"
    loop = fig.loop_analysis
    box = " ".join(t.get_text() for t in fig.axes[3].texts)
    assert "X loop with this Q: stable" in box
    assert f"gain margin {loop.gain_margin_db:.3g} dB" in box
    assert f"phase margin {loop.phase_margin:.3g} deg" in box
    assert f"delay margin {1e3 * loop.delay_margin:.3g} ms" in box
    legend = " ".join(t.get_text() for t in fig.axes[3].get_legend().get_texts())
    assert f"gain crossover {loop.crossover_frequency:.3g} rad/s" in legend
    # the chosen Q is what is analysed: the classical DOB leaves the loop better damped
    classical = design.loop_with_q(DESIGNS["classical"], s)
    assert classical.phase_margin > 2 * loop.phase_margin
    assert design.q_design_figure(DESIGNS["classical"]).loop_analysis is None
    with pytest.raises(TypeError, match="Scenario"):
        design.loop_with_q(DESIGNS["classical"], "hover")


def test_design_figure_flags_an_unstable_loop():
    s = qr.Scenario.hover()
    pc = s.position_control
    qr.set_position_bandwidth(pc, 3.0)  # the regime map's 3 rad/s: every DOB loses the loop
    s.position_control = pc
    fig = design.q_design_figure(DESIGNS["classical"], scenario=s)
    assert not fig.loop_analysis.stable
    assert "UNSTABLE" in " ".join(t.get_text() for t in fig.axes[3].texts)
