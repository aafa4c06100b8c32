"""The issue-14 study pieces: the tracking table's cases and designs fly, the frequency
figure draws the truth and the estimate, and the table says what the numbers say."""

import matplotlib

matplotlib.use("Agg")

import numpy as np

import quadrobust as qr
from quadrobust import experiments as ex, figures


def test_tracking_table_short():
    df = ex.tracking_table(seeds=[1], kinds=["notch"], mistuning=[0.8], duration=8.0, workers=2)
    cases = set(df.case)
    assert cases == {"stationary", "ramp", "steps", "rotor_locked"}
    stationary = df[df.case == "stationary"].set_index("design")
    assert {"classical", "oracle", "notch fixed at 15", "notch tracking (signal)", "notch fixed at 0.8 w0",
            "notch tracking from 0.8 w0"} == set(stationary.index)
    assert (df.diverged == 0).all()
    # eq 8.1's harmonics (>= 12 rad/s) are above what this loop can act on: even the exact
    # disturbance fed forward does no better than the classical DOB
    assert stationary.rms_x["oracle"] > 0.9 * stationary.rms_x["classical"]
    assert "notch tracking (rotor speed)" in set(df[df.case == "rotor_locked"].design)


def test_fundamental_figure_draws_truth_and_estimate():
    base, w0 = ex.tracking_cases()["ramp"]
    s = ex.tracked(base, "notch", w0, "signal")
    s.duration = 6.0
    r = qr.run(s)
    est = np.asarray(r.log.fundamental_estimate)
    truth = np.asarray(r.log.fundamental_true)
    assert np.isfinite(est).all() and np.isfinite(truth).all()
    np.testing.assert_allclose(truth[[0, -1]], [12.0, 12.0 + 8.0 * 5.999 / 20.0], rtol=1e-9)
    from matplotlib.figure import Figure

    fig = figures.plot_fundamental({"notch tracking": r}, fig=Figure())
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.lines]
    assert "true w0" in labels and "notch tracking: estimate (fed forward)" in labels
    locked = (np.asarray(r.log.status) & 8) != 0
    assert locked[3000:].mean() > 0.9  # locked after the start-up
    assert np.sqrt(np.mean((est[3000:] - truth[3000:]) ** 2)) < 0.5


def test_rotor_thrust_figure_averages_when_asked():
    import pytest

    s = qr.Scenario.hover_motor_fault()
    s.duration = 8.5
    r = qr.run(s)
    from matplotlib.figure import Figure

    fig = figures.plot_rotor_thrust(r, window=(7.5, 8.5), average=0.1, fig=Figure())
    line = fig.axes[0].lines[0]
    y = np.asarray(line.get_ydata())
    raw = np.asarray(r.log.rotor_thrust)[:, 0]
    t = np.asarray(r.log.time)
    k = int(np.flatnonzero(t >= 8.2)[0])
    # the drawn value at 8.2 s is the mean of the 100 samples up to it
    drawn = y[np.argmin(np.abs(np.asarray(line.get_xdata()) - t[k]))]
    assert drawn == pytest.approx(raw[k - 99:k + 1].mean(), rel=1e-9)
    assert "0.1 s mean" in fig.axes[0].get_ylabel()
    with pytest.raises(ValueError, match=r"average \(0\) must be > 0"):
        figures.plot_rotor_thrust(r, average=0)
