"""The chapter 8 figure set: every plot draws a real short run, a list and a dict of runs,
labels its axes with units, names the variants and draws exactly the logged data."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import quadrobust as qr  # noqa: E402
from quadrobust import experiments, figures  # noqa: E402

PLOTS = [figures.plot_position, figures.plot_position_error, figures.plot_trajectory_3d,
         figures.plot_attitude, figures.plot_disturbance, figures.plot_controls,
         figures.plot_hover_scatter]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def runs():
    """4 s hover runs (seed 1) of three variants; metrics window t >= 1 s."""
    base = experiments.preset("hover")
    base.duration = 4.0
    out = {}
    for dob, kw in (("classical", {}), ("thesis", {"n_bandpass": 5, "bandwidth": 30.0}),
                    ("none", {})):
        r = qr.run(experiments.configure(base, dob, **kw))
        assert r.log.message == "ok"
        out[dob] = r
    return out


def _check_labels(fig):
    axes = fig.axes
    assert axes
    for ax in axes:
        assert ax.get_ylabel().strip(), f"axes {ax.get_title()!r} has no y label"
        if hasattr(ax, "get_zlabel"):
            assert ax.get_zlabel().strip() and ax.get_xlabel().strip()
        elif ax.get_subplotspec().is_last_row():
            assert ax.get_xlabel().strip(), "bottom axes has no x label"
        # units in brackets on every y label
        assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel()


@pytest.mark.parametrize("plot", PLOTS, ids=lambda f: f.__name__)
def test_plot_single_list_and_dict(plot, runs):
    single = plot(runs["thesis"])
    assert isinstance(single, Figure)
    _check_labels(single)
    listed = plot([runs["classical"], runs["thesis"]])
    _check_labels(listed)
    legend_text = " ".join(t.get_text() for ax in listed.axes if ax.get_legend()
                           for t in ax.get_legend().get_texts())
    assert "classical" in legend_text and "thesis N=5 2sigma=30" in legend_text
    named = plot({"A": runs["classical"], "B": runs["none"]})
    _check_labels(named)
    legend_text = " ".join(t.get_text() for ax in named.axes if ax.get_legend()
                           for t in ax.get_legend().get_texts())
    assert "A" in legend_text and "B" in legend_text


def test_lines_are_the_logged_data(runs):
    r = runs["thesis"]
    fig = figures.plot_position(r)
    x_line, ref_line = fig.axes[0].lines[:2]
    np.testing.assert_array_equal(x_line.get_ydata(), r.position[:, 0])
    np.testing.assert_array_equal(ref_line.get_ydata(), r.reference_position[:, 0])
    assert ref_line.get_color() == "k"

    fig = figures.plot_position_error(r)
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(),
                               r.reference_position[:, 1] - r.position[:, 1])
    fig = figures.plot_attitude(r)
    np.testing.assert_allclose(fig.axes[1].lines[0].get_ydata(), np.degrees(r.euler[:, 1]))
    np.testing.assert_allclose(fig.axes[1].lines[1].get_ydata(),
                               np.degrees(r.euler_reference[:, 1]))
    fig = figures.plot_disturbance(r)
    assert len(fig.axes) == 6
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    assert sorted(by_label) == sorted(["D_X [m/s^2]", "D_Y [m/s^2]", "D_Z [m/s^2]",
                                       "D_phi [rad/s^2]", "D_theta [rad/s^2]",
                                       "D_psi [rad/s^2]"])
    ax = by_label["D_theta [rad/s^2]"]
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), r.disturbance_estimate[:, 4])
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), r.disturbance[:, 4])
    fig = figures.plot_controls(r)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "U1 thrust [N]", "U2 roll torque [N m]", "U3 pitch torque [N m]", "U4 yaw torque [N m]"]
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), r.controls[:, 0])


def test_window_restricts_the_time_axis(runs):
    fig = figures.plot_disturbance(runs["classical"], window=(2.0, 2.5))
    t = fig.axes[0].lines[0].get_xdata()
    assert t.min() >= 2.0 and t.max() <= 2.5 and t.size == pytest.approx(500, abs=2)


def test_hover_scatter_area_is_the_metrics_hull(runs):
    fig = figures.plot_hover_scatter(runs, window_start=1.0)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    for (name, r), text in zip(runs.items(), texts):
        area = r.metrics(1.0)["xy_hull_area"]
        print(f"{name}: hull area over t >= 1 s {area:.4g} m^2")
        assert text.startswith(name) and f"{area:.3g}" in text
    # the bank at 2 sigma = 30 wanders more than the classical DOB (README: |Q| peak 1.87)
    assert runs["thesis"].metrics(1.0)["xy_hull_area"] > runs["classical"].metrics(1.0)[
        "xy_hull_area"]


def test_trajectory_is_3d(runs):
    fig = figures.plot_trajectory_3d(runs["thesis"])
    ax = fig.axes[0]
    assert ax.name == "3d"
    assert ax.get_zlabel() == "Z [m]"


def test_variant_labels():
    base = experiments.preset("hover")
    cases = {"no DOB": ("none", {}), "oracle": ("oracle", {}), "classical": ("classical", {}),
             "binomial k=3": ("binomial", {"order": 3}),
             "thesis N=3 2sigma=20": ("thesis", {"n_bandpass": 3, "bandwidth": 20.0}),
             "notch N=5 2sigma=20": ("notch", {}),
             "classical g=5": ("classical", {"cutoff": 5.0})}
    for label, (dob, kw) in cases.items():
        assert figures.variant_label(experiments.configure(base, dob, **kw)) == label


def test_duplicate_variants_get_seeds(runs):
    base = experiments.preset("hover")
    base.duration = 1.0
    a = qr.run(experiments.with_seed(experiments.configure(base, "classical"), 3))
    b = qr.run(experiments.with_seed(experiments.configure(base, "classical"), 4))
    fig = figures.plot_controls([a, b])
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["classical seed 3", "classical seed 4"]


def test_bad_labels_raise(runs):
    with pytest.raises(ValueError, match="labels"):
        figures.plot_position([runs["classical"], runs["thesis"]], labels=["only one"])
    with pytest.raises(ValueError, match="labels"):
        figures.plot_position({"a": runs["classical"]}, labels=["b"])
    with pytest.raises(ValueError, match="runs"):
        figures.plot_position([])
    with pytest.raises(ValueError, match="axes"):
        figures.plot_position(runs["classical"], axes=[Figure().add_subplot()])


def test_draws_into_given_axes(runs):
    fig = Figure()
    axes = fig.subplots(3, 1)
    assert figures.plot_position(runs["classical"], axes=axes) is fig
    assert len(axes[2].lines) == 2
    fig2 = Figure()
    ax = fig2.add_subplot()
    assert figures.plot_hover_scatter(runs["classical"], ax=ax) is fig2


def test_save_all_writes_pngs(runs, tmp_path):
    paths = figures.save_all(runs, tmp_path / "figs", prefix="hover_", dpi=60)
    assert [p.name for p in paths] == [f"hover_{n}.png" for n in (
        "position", "position_error", "trajectory_3d", "attitude", "disturbance", "controls",
        "hover_scatter")]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000
    only = figures.save_all(runs["none"], tmp_path, which=["controls"], dpi=40)
    assert [p.name for p in only] == ["controls.png"]
    with pytest.raises(ValueError, match="which"):
        figures.save_all(runs["none"], tmp_path, which=["nope"])


def test_nothing_is_registered_with_pyplot(runs):
    before = plt.get_fignums()
    for plot in PLOTS:
        plot(runs["classical"])
    assert plt.get_fignums() == before


def test_a_diverged_run_still_plots(runs):
    s = experiments.configure(experiments.preset("hover"), "classical")
    s.duration = 4.0
    s.max_position_error = 0.02  # the start-up transient exceeds this
    r = qr.run(s)
    assert r.log.diverged and r.log.steps < 4000
    for plot in PLOTS:
        _check_labels(plot([r, runs["classical"]]))
    texts = [t.get_text() for t in figures.plot_hover_scatter(r).axes[0].get_legend().get_texts()]
    print(texts[0])
    assert texts[0].startswith("classical: diverged at t = ")
    texts = [t.get_text() for t in figures.plot_position_error(r).axes[0].get_legend().get_texts()]
    assert texts == ["classical"]  # no RMS for a diverged run
