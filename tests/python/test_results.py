"""Run results: named arrays, tidy DataFrame, save/load round trip, pickling."""

import pickle

import numpy as np
import pytest

import quadrobust as qr


@pytest.fixture(scope="module")
def result():
    s = qr.Scenario.hover()
    s.duration = 3.0
    return qr.run(s)


def test_named_arrays_and_dataframe(result):
    n = result.steps
    assert result.position.shape == (n, 3) and result.time.shape == (n,)
    df = result.to_dataframe()
    assert len(df) == n
    assert {"time_s", "x_m", "x_ref_m", "phi_rad", "U1_N", "omega4_rad_s", "D_X_m_s2",
            "Dhat_psi_rad_s2", "status"} <= set(df.columns)
    np.testing.assert_array_equal(df["z_m"].to_numpy(), result.position[:, 2])
    assert result.metrics(1.0)["status"] == "ok"


def test_save_load_round_trip_is_identical(result, tmp_path):
    path = result.save(tmp_path / "run.npz")
    again = qr.RunResult.load(path)
    for name in ("time", "position", "euler_reference", "controls", "disturbance_estimate",
                 "status"):
        np.testing.assert_array_equal(getattr(again, name), getattr(result, name))
    assert again.scenario == result.scenario
    assert again.message == result.message and again.steps == result.steps
    a, b = again.metrics(1.0), result.metrics(1.0)
    assert a["rms"] == b["rms"] and a["max"] == b["max"] and a["xy_hull_area"] == b["xy_hull_area"]


def test_log_pickles(result):
    log = pickle.loads(pickle.dumps(result.log))
    np.testing.assert_array_equal(log.position, result.position)
    assert log.steps == result.steps


def test_load_rejects_other_files(tmp_path):
    np.savez(tmp_path / "other.npz", meta=np.frombuffer(b'{"format": "x"}', dtype=np.uint8),
             scenario=np.zeros(1, dtype=np.uint8))
    with pytest.raises(ValueError, match="not a quadrobust run file"):
        qr.RunResult.load(tmp_path / "other.npz")
