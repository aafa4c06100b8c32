"""The closed-loop simulator from Python: scenarios, variants, logs, metrics,
threads, errors, and the CLI's run/bench commands."""

import copy
import json
import math
import pickle
import subprocess
import sys
import threading

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import experiments
from quadrobust.cli import main


@pytest.fixture(scope="module")
def short_hover():
    s = qr.Scenario.hover()
    s.duration = 4.0
    return s


def test_scenario_presets_are_valid_and_pickle():
    for s in (qr.Scenario.hover(), qr.Scenario.helix()):
        s.validate()
        again = pickle.loads(pickle.dumps(s))
        assert again == s
        assert copy.deepcopy(s) == s
    assert qr.Scenario.helix().reference.kind == qr.ReferenceKind.helix


def test_enum_fields_accept_names():
    s = qr.Scenario.hover()
    s.position_dob.mode = "oracle"
    assert s.position_dob.mode == qr.DobMode.oracle
    with pytest.raises(ValueError, match="DobMode .*'observer'"):
        s.position_dob.mode = "magic"


def test_simulate_log_shapes_and_metrics(short_hover):
    log = qr.simulate(short_hover)
    n = short_hover.steps()
    assert not log.diverged and log.message == "ok" and log.steps == n
    assert log.time.shape == (n,)
    for name, width in [("position", 3), ("euler", 3), ("controls", 4), ("rotor_speeds", 4),
                        ("disturbance", 6), ("disturbance_estimate", 6)]:
        assert getattr(log, name).shape == (n, width), name
    m = log.metrics(1.0)
    assert set(m.rms) == {"x", "y", "z", "phi", "theta", "psi"}
    assert all(math.isfinite(v) and v >= 0 for v in m.rms.values())
    assert m.max["x"] >= m.rms["x"]


def test_dob_estimate_tracks_the_true_disturbance(short_hover):
    # wind, gusts and mass error (no eq 8.1: its 15-150 rad/s harmonics are beyond
    # a 10 rad/s classical Q by design)
    s = experiments.configure(short_hover, "classical")
    s.periodic = qr.PeriodicDisturbance()
    log = qr.simulate(s)
    late = log.time > 2.0
    err = log.disturbance_estimate[late, :3] - log.disturbance[late, :3]
    # the estimate follows the true lumped disturbance far better than zero does
    assert np.sqrt((err ** 2).mean()) < 0.5 * np.sqrt((log.disturbance[late, :3] ** 2).mean())


def test_configure_variants_and_errors(short_hover):
    for dob in experiments.DOB_VARIANTS:
        s = experiments.configure(short_hover, dob)
        s.validate()
    s = experiments.configure(short_hover, "thesis", n_bandpass=3, bandwidth=20.0)
    assert s.position_dob.q.n_bandpass == 3 and s.attitude_dob.q.bandwidth == 20.0
    assert short_hover.position_dob.q.n_bandpass == 5  # the base is not modified
    with pytest.raises(ValueError, match="dob"):
        experiments.configure(short_hover, "kalman")
    with pytest.raises(ValueError, match="n_bandpass"):
        experiments.configure(short_hover, "thesis", n_bandpass=-1)
    with pytest.raises(ValueError, match="bandwidth"):
        experiments.configure(short_hover, "thesis", bandwidth=0.0)


def test_bad_scenarios_raise_value_error_naming_the_field():
    s = qr.Scenario.hover()
    s.dt = -1e-3
    with pytest.raises(ValueError, match=r"Scenario\.dt"):
        qr.simulate(s)
    s = qr.Scenario.hover()
    s.position_control.kp = [math.nan, 1.0, 1.0]
    with pytest.raises(ValueError, match="kp"):
        qr.simulate(s)
    s = qr.Scenario.hover()
    s.attitude_dob.q.fundamental = 1000.0
    with pytest.raises(ValueError, match="Nyquist"):
        qr.simulate(s)


def test_diverging_run_reports_when_and_why(short_hover):
    s = experiments.configure(short_hover, "none")
    s.periodic = qr.PeriodicDisturbance.constant([0, 0, 0, 400.0, 0, 0])
    log = qr.simulate(s)
    assert log.diverged and log.steps < s.steps() and "diverged at t =" in log.message
    r = experiments.summarize(log)
    assert math.isnan(r["rms"]["x"]) and r["status"].startswith("diverged")


def test_same_seed_same_numbers_on_any_thread(short_hover):
    ref = qr.simulate(short_hover).position.copy()
    out = [None] * 4

    def work(i):
        out[i] = qr.simulate(short_hover).position.copy()

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out:
        np.testing.assert_array_equal(o, ref)


def test_cli_run_json(capsys):
    assert main(["run", "hover", "--dob", "classical", "--duration", "3", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r["rms"]) == {"x", "y", "z", "phi", "theta", "psi"}
    assert r["status"] == "ok" and r["steps"] == 3000 and r["wall_seconds"] > 0


def test_cli_bench_json(capsys):
    assert main(["bench", "--duration", "2", "--repeat", "1", "--allocations", "2000", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert [row["steps"] for row in r["simulator"]] == [2000] * 11
    cases = [row["case"] for row in r["simulator"]]
    assert "hover_ramp, notch tracking (signal)" in cases and "hover_rotor_locked, notch fixed" in cases
    assert all(row["steps_per_second"] > 0 for row in r["simulator"])
    assert [(row["method"], row["warm_start"]) for row in r["allocation"]] == [
        ("analytical", "previous_or_closed_form"), ("slsqp", "previous_or_closed_form"),
        ("fast", "previous_or_closed_form"), ("slsqp", "previous"), ("fast", "previous")]
    assert all(row["mean_iterations"] > 0 for row in r["allocation"] if row["warm_start"] == "previous")
    assert all(row["microseconds_per_call"] > 0 and row["calls"] == 2000 for row in r["allocation"])


@pytest.mark.parametrize("args", [["run", "hover", "--dob", "kalman"], ["run", "square"],
                                  ["run", "hover", "--n-bandpass", "-2"],
                                  ["run", "hover", "--bandwidth", "0"]])
def test_cli_run_bad_arguments(args):
    done = subprocess.run([sys.executable, "-m", "quadrobust", *args], capture_output=True, text=True)
    assert done.returncode != 0 and "Traceback" not in done.stderr and "error" in done.stderr


def test_thesis_table_has_our_columns_beside_the_thesis_numbers():
    df = experiments.thesis_table("8.4", seeds=[1], duration=6.0)
    assert len(df) == 12 and df.index[0] == "RMS(e_X m)"
    assert {"no DOB mean", "classical DOB mean", "N=5 mean", "N=3 mean", "oracle mean",
            "thesis DOB", "thesis 5 BPFs", "thesis 3 BPFs"} <= set(df.columns)
    assert df.loc["RMS(e_X m)", "thesis DOB"] == 0.24
    assert (df.filter(like="mean") >= 0).all().all()
    with pytest.raises(ValueError, match="table"):
        experiments.thesis_table("9.9")


def test_regime_map_rows_and_oracle_ratio():
    f = experiments.regime_map(cutoffs=[10.0], position_bandwidths=[2.0], seeds=[1], duration=6.0,
                               variants=[("classical", {"dob": "classical"}), ("oracle", {"dob": "oracle"})])
    assert len(f) == 2
    assert f.loc[f.variant == "oracle", "ratio_to_oracle"].item() == pytest.approx(1.0)
    assert f.loc[f.variant == "classical", "rms_x"].item() > 0
