"""Reading PX4 .ulg logs directly: flight_data.load_ulog against the .npz extract.

tests/data/battery_brownout.ulg is the original of the .npz the package ships
(quadrobust/data/battery_brownout_v6c.npz); origin and licence in tests/data/README.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog")

from quadrobust import flight_data as fd  # noqa: E402

ULG = Path(__file__).resolve().parents[1] / "data" / "battery_brownout.ulg"

# Arrays whose values are float32 samples in the log: the same numbers after the cast.
EXACT = ("gyro", "accel", "mag", "rate_ref", "ang_accel_ref", "gyro_bias_ref", "accel_bias_ref",
         "pos_ned", "vel_ned", "pos_valid", "armed", "nav_state", "landed",
         "gyro_integral_dt", "accel_integral_dt")


@pytest.fixture(scope="module")
def ulog():
    return fd.load_ulog(ULG)


@pytest.fixture(scope="module")
def npz():
    return fd.load_px4_log(fd.sample_log_path())


def test_ulog_gives_the_arrays_of_the_npz(ulog, npz):
    assert set(npz.arrays) <= set(ulog.arrays)
    for name, expected in npz.arrays.items():
        got = ulog.arrays[name]
        assert got.shape == expected.shape, name
        assert got.dtype == expected.dtype, name
        if name in EXACT:
            np.testing.assert_array_equal(got, expected, err_msg=name)
        else:  # times [s], the normalised quaternion, Euler angles, flying intervals
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12, err_msg=name)
    # the sample times themselves, not only their count
    assert ulog.t_imu[0] == pytest.approx(0.052205, abs=1e-12)
    np.testing.assert_allclose(ulog.flying_intervals, [[4.351346, 73.073468]], atol=1e-12)
    # timestamp_sample before the log start comes out negative (no uint64 wrap-around)
    assert ulog.t_bias[0] == pytest.approx(-0.547697, abs=1e-12)


def test_ulog_meta_feeds_the_replay_as_the_sidecar_does(ulog, npz):
    for name in ("EKF2_GYR_NOISE", "EKF2_GYR_B_NOISE", "EKF2_MAG_NOISE", "EKF2_MAG_DECL",
                 "EKF2_ACC_NOISE", "EKF2_ACC_B_NOISE", "IMU_GYRO_CUTOFF", "SENS_BOARD_X_OFF"):
        assert ulog.meta["params"][name] == npz.meta["params"][name], name
    assert ulog.meta["t0_us"] == npz.meta["t0_us"]
    assert ulog.meta["source"]["sha256"] == npz.meta["source"]["ulg_sha256"]
    assert ulog.meta["hardware"]["ver_hw"] == "PX4_FMU_V6C"
    assert ulog.meta["missing_topics"] == ["esc_status"]
    a, b = fd.replay(ulog), fd.replay(npz)
    np.testing.assert_array_equal(a.euler, b.euler)
    np.testing.assert_array_equal(a.gyro_bias, b.gyro_bias)
    # a path ending in .ulg goes through load_ulog
    c = fd.replay(str(ULG))
    np.testing.assert_array_equal(c.euler, b.euler)


def test_ulog_rotor_commands(ulog):
    assert ulog.motor_control.shape == (len(ulog.t_motors), 4)  # CA_ROTOR_COUNT = 4
    assert ulog.outputs.shape[0] == len(ulog.t_outputs) and ulog.outputs.shape[1] >= 4
    flying = fd._flying_mask(ulog.t_motors, ulog.flying_intervals)
    cmd = ulog.motor_control[flying]
    assert np.all((cmd >= 0.0) & (cmd <= 1.0))  # normalised thrust commands in flight
    assert 0.2 < float(np.mean(cmd)) < 0.8      # a hover, not idle or saturated


def test_flying_intervals_hold_both_series():
    # armed at 1 s, airborne 2-5 s, lands, takes off at 6 s, disarmed in the air at 8 s,
    # airborne again at 9 s until the log ends at 12 s
    t_status, armed = np.array([0.0, 1.0, 8.0, 8.5]), np.array([0, 1, 0, 1])
    t_land, landed = np.array([0.5, 2.0, 5.0, 6.0, 9.0]), np.array([1, 0, 1, 0, 0])
    got = fd._hold_intervals(t_status, armed, t_land, landed, 12.0)
    np.testing.assert_array_equal(got, [[2.0, 5.0], [6.0, 8.0], [8.5, 12.0]])


def _write(tmp_path, name, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("keep", [10, 2000, 200_000, 1_627_945])
def test_truncated_ulog_is_a_clear_error(tmp_path, keep):
    raw = ULG.read_bytes()
    path = _write(tmp_path, "cut.ulg", raw[:keep])
    with pytest.raises(ValueError, match=r"cut\.ulg: (not a readable PX4 ULog|damaged ULog file|"
                                         r"the log has no 'sensor_combined')"):
        fd.load_ulog(path)


def test_truncated_ulog_can_be_read_in_part(tmp_path, ulog):
    raw = ULG.read_bytes()
    path = _write(tmp_path, "cut.ulg", raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="ends inside a ULog message"):
        fd.load_ulog(path)
    part = fd.load_ulog(path, strict=False)
    assert "ends inside a ULog message" in part.meta["damaged"][0]
    n = len(part.t_imu)
    assert 1000 < n < len(ulog.t_imu)
    np.testing.assert_array_equal(part.gyro, ulog.gyro[:n])


def test_random_bytes_are_a_clear_error(tmp_path):
    rng = np.random.default_rng(15)
    with pytest.raises(ValueError, match="not a readable PX4 ULog file"):
        fd.load_ulog(_write(tmp_path, "noise.ulg", rng.bytes(5000)))
    header = ULG.read_bytes()[:16]  # a valid ULog header, then noise
    with pytest.raises(ValueError, match="noise2.ulg"):
        fd.load_ulog(_write(tmp_path, "noise2.ulg", header + rng.bytes(50_000)))
    with pytest.raises(ValueError, match="not a readable PX4 ULog file"):
        fd.load_ulog(_write(tmp_path, "empty.ulg", b""))


def test_corrupt_bytes_inside_the_data_are_refused(tmp_path):
    raw = bytearray(ULG.read_bytes())
    mid = len(raw) // 2
    raw[mid:mid + 300] = np.random.default_rng(3).bytes(300)
    path = _write(tmp_path, "flipped.ulg", bytes(raw))
    with pytest.raises(ValueError, match="damaged ULog file: corrupt bytes"):
        fd.load_ulog(path)
    part = fd.load_ulog(path, strict=False)
    assert part.meta["damaged"] and len(part.t_imu) > 10_000


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no_such.ulg"):
        fd.load_ulog("no_such.ulg")


@pytest.fixture(scope="module")
def without(tmp_path_factory):
    """Write a copy of the log without some topics (pyulog's writer)."""
    from pyulog import ULog

    def make(*topics):
        u = ULog(str(ULG))
        u._data_list = [d for d in u.data_list if d.name not in topics]
        path = tmp_path_factory.mktemp("ulg") / ("without_" + "_".join(topics) + ".ulg")
        u.write_ulog(str(path))
        return path
    return make


def test_missing_optional_topic_is_named_and_left_out(without, ulog):
    log = fd.load_ulog(without("vehicle_magnetometer"))
    assert "vehicle_magnetometer" in log.meta["missing_topics"]
    assert "t_mag" not in log and "mag" not in log
    np.testing.assert_array_equal(log.gyro, ulog.gyro)
    r = fd.replay(log)  # replays with gyro-only yaw
    assert r.counters["mag_updates_used"] == 0 and np.all(np.isfinite(r.euler))


def test_missing_imu_topic_is_a_clear_error(without):
    with pytest.raises(ValueError, match="no 'sensor_combined' topic"):
        fd.load_ulog(without("sensor_combined"))


def test_replay_report_names_a_missing_reference_topic(without, tmp_path):
    with pytest.raises(ValueError, match="no 'vehicle_attitude' \\(EKF2\\) topic"):
        fd.write_replay_report(without("vehicle_attitude"), tmp_path / "a", progress=False)
    with pytest.raises(ValueError, match="no flying intervals: the log has no 'vehicle_land_detected'"):
        fd.write_replay_report(without("vehicle_land_detected"), tmp_path / "b", progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # without the EKF2 bias and rate topics the report still comes, and says so
    path = fd.write_replay_report(without("estimator_sensor_bias", "vehicle_angular_velocity"),
                                  tmp_path / "c", progress=False)
    text = path.read_text()
    assert "no `estimator_sensor_bias`" in text and "no `vehicle_angular_velocity` samples" in text


def test_esc_status_rpm_columns():
    # pyulog flattens esc_status.esc[8] (structs) as 'esc[i].esc_rpm'; only esc_count report
    n, t0 = 5, 1_000_000
    data = {"timestamp": np.arange(n, dtype=np.uint64) * 10_000 + t0, "esc_count": np.full(n, 4)}
    for i in range(8):
        data[f"esc[{i}].esc_rpm"] = np.full(n, 1000.0 * (i + 1)) if i < 4 else np.zeros(n)
    t, rpm = fd._esc_arrays(data, t0)
    np.testing.assert_allclose(t, np.arange(n) * 0.01)
    assert rpm.shape == (n, 4)
    np.testing.assert_array_equal(rpm[0], [1000.0, 2000.0, 3000.0, 4000.0])
    data["esc_count"] = np.zeros(n, dtype=int)  # no ESC telemetry: an empty column set
    assert fd._esc_arrays(data, t0)[1].shape == (n, 0)


def test_replay_cli_writes_both_estimators_numbers(tmp_path):
    """`quadrobust replay LOG.ulg` runs the thesis cascade and the extended EKF side by side."""
    import json
    import subprocess
    import sys

    out = tmp_path / "replay"
    done = subprocess.run([sys.executable, "-m", "quadrobust", "replay", str(ULG), "--out", str(out),
                           "--no-progress"], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = (out / "report.md").read_text()
    for needle in ("## Extended EKF (accelerometer-bias states) beside the thesis EKF",
                   "| thesis EKF (eq 6.15) | extended EKF |", "| roll RMS / max / mean [deg] |",
                   "final accel bias", "![accelerometer bias](accel_bias.png)"):
        assert needle in report, needle
    assert (out / "accel_bias.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "replay.json").read_text())
    ext = summary["extended_ekf"]
    assert "accel_bias.png" in summary["figures"]
    # the same numbers as the in-process replay of the same file
    log = fd.load_ulog(ULG)
    c = fd.compare_to_reference(fd.replay_extended(log), log)
    for axis in ("roll", "pitch"):
        assert ext["attitude_error_deg"][axis]["rms"] == pytest.approx(c[axis]["rms"], rel=1e-12)
    assert summary["attitude_error_deg"]["roll"]["rms"] > ext["attitude_error_deg"]["roll"]["rms"]
    assert len(ext["accel_bias"]["final"]) == 3 and ext["accel_bias"]["samples"] > 100
    assert ext["counters"]["velocity_updates_used"] > 2000
