"""The chapter 6 estimator from Python: params errors, the binding surface, the frame
conversion checked on a real PX4 log, and the replay of that log against PX4's EKF2.

The numerics (Jacobians, convergence, covariance health, E_dot) are tested in C++
(tests/cpp/estimation); here the research workflow and its figures on real data.
"""

import math
import pickle

import numpy as np
import pytest

import quadrobust as qr
from quadrobust import flight_data as fd

DATA = fd.sample_log_path()  # the flight the package ships (quadrobust/data)


@pytest.fixture(scope="module")
def log():
    return fd.load_px4_log(DATA)


@pytest.fixture(scope="module")
def replayed(log):
    return fd.replay(log)


# ---- params ----

@pytest.mark.parametrize("cls, field, value", [
    (qr.AttitudeEkfParams, "accel_noise_std", 0.0),
    (qr.AttitudeEkfParams, "gyro_noise_density", -1e-3),
    (qr.AttitudeEkfParams, "gyro_bias_random_walk", 0.0),
    (qr.AttitudeEkfParams, "yaw_noise_std", 0.0),
    (qr.AttitudeEkfParams, "initial_angle_std", -0.1),
    (qr.AttitudeEkfParams, "initial_bias_std", 0.0),
    (qr.AttitudeEkfParams, "accel_lowpass_cutoff", -5.0),
    (qr.AttitudeEkfParams, "mag_reference_samples", 0),
    (qr.RateKalmanFilterParams, "jerk_noise_density", 0.0),
    (qr.RateKalmanFilterParams, "measurement_noise_std", -1.0),
    (qr.CascadeEstimatorParams, "observer_bandwidth", 0.0),
])
def test_bad_params_raise_value_error_naming_the_field(cls, field, value):
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field}"):
        cls(**{field: value})


def test_nested_params_errors_name_the_inner_field():
    p = qr.CascadeEstimatorParams()
    p.ekf.accel_noise_std = 0.0
    with pytest.raises(ValueError, match=r"AttitudeEkfParams\.accel_noise_std \(0\)"):
        qr.CascadeEstimator(p, 1e-3)
    with pytest.raises(ValueError, match=r"CascadeEstimatorParams\.gravity \(9\.81\) must equal ekf\.gravity"):
        qr.CascadeEstimatorParams(gravity=9.81)
    with pytest.raises(ValueError, match="must be one of 'skip', 'inflate'"):
        qr.AttitudeEkfParams(accel_gate_mode="sometimes")


def test_params_pickle_and_compare():
    p = fd.px4_replay_params()
    q = pickle.loads(pickle.dumps(p))
    assert q == p
    assert q.ekf.accel_gate_mode == qr.AccelGateMode.skip
    assert qr.AttitudeEkfParams(accel_gate_mode="inflate").accel_gate_mode == qr.AccelGateMode.inflate
    assert set(qr.CascadeEstimatorParams.field_names) == {"ekf", "rate", "observer_bandwidth",
                                                          "acceleration_aiding_bandwidth", "gravity"}


# ---- the binding surface ----

def test_cascade_estimator_step_fills_the_estimate():
    est = qr.CascadeEstimator(qr.CascadeEstimatorParams(), 1e-3)
    est.reset([0, 0, 1], [0, 0, 0], [0.1, -0.05, 0.3], gyro_bias=[0.01, 0, 0])
    imu = qr.ImuMeasurement(accel=[0.0, 0.0, 9.8], gyro=[0.01, 0.2, 0.0], mag=[0.25, 0, -0.433], yaw=0.3)
    e = est.update(imu, [0.0, 0.0, 1.0])
    assert isinstance(e, qr.StateEstimate)
    for name in ("position", "velocity", "acceleration", "euler", "euler_rates", "euler_accelerations",
                 "body_rates", "thrust_axis"):
        assert getattr(e, name).shape == (3,)
    # The KF starts at the first compensated reading (the bias moved slightly in the update).
    assert np.allclose(e.body_rates, [0.0, 0.2, 0.0], atol=1e-5)
    assert est.update_count == 1
    assert est.ekf_covariance_diagonal.shape == (6,) and est.rate_covariance_diagonal.shape == (6,)
    assert np.all(est.ekf_covariance_diagonal > 0)
    assert est.accel_updates_used == 1 and est.mag_updates_used == 1
    e2 = est.update_attitude([0.0, 0.0, 0.0], [0.0, 0.0, 9.8], 4.5e-3)
    assert np.allclose(e2.position, e.position)  # attitude-only step leaves the observer alone


def test_ekf_and_rate_filter_bindings():
    ekf = qr.AttitudeEkf(qr.AttitudeEkfParams())
    ekf.reset([0.0, 0.0, math.pi - 0.01])
    ekf.predict([0.0, 0.0, 1.0], 0.02)
    assert ekf.euler[2] == pytest.approx(-math.pi + 0.01)  # yaw kept in (-pi, pi]
    assert ekf.update_accelerometer([0.0, 0.0, 9.8])
    assert ekf.update_accelerometer([0.0, 0.0, 9.8], body_velocity=[1.0, 0.0, 0.0])
    assert not ekf.update_accelerometer([0.0, 5.0, 20.0])  # outside the 10 % norm gate
    assert ekf.accel_updates_skipped == 1
    p = ekf.covariance
    assert p.shape == (6, 6) and np.allclose(p, p.T)
    jac = qr.AttitudeEkf.propagation_jacobian(np.r_[0.1, 0.2, 0.3, 0, 0, 0], [0.1, 0.2, 0.3], 0.01)
    assert jac.shape == (6, 6)
    kf = qr.RateKalmanFilter(qr.RateKalmanFilterParams(), 1e-3)
    kf.update([0.1, 0.0, 0.0])
    kf.update([0.1, 0.0, 0.0], dt=2e-3)
    assert kf.natural_frequency == pytest.approx(math.sqrt(3.0 / (5.9e-3 * math.sqrt(1e-3))))
    assert kf.covariance_diagonal.shape == (6,)


def test_replay_checks_shapes_and_accepts_any_layout(log):
    params = fd.px4_replay_params(log)
    t = np.asarray(log.t_imu[:2000], dtype=float)
    gyro = fd.frd_to_flu(log.gyro[:2000])
    accel = fd.frd_to_flu(log.accel[:2000])
    t_mag, mag = log.t_mag[:5], fd.frd_to_flu(log.mag[:5])
    ref = qr.replay_flight_log(params, t, gyro, accel, t_mag, mag)
    # Column vector t, Fortran-ordered and float32 readings: the same numbers.
    alt = qr.replay_flight_log(params, t.reshape(-1, 1), np.asfortranarray(gyro), accel.astype(np.float32).astype(float),
                               t_mag.reshape(1, -1), np.asfortranarray(mag))
    assert np.array_equal(alt["euler"], ref["euler"])
    assert ref["euler"].shape == (2000, 3) and ref["ekf_covariance_diagonal"].shape == (2000, 6)
    assert ref["mag_used"].shape == (5,)
    with pytest.raises(ValueError, match=r"gyro has shape \(2000, 2\)"):
        qr.replay_flight_log(params, t, gyro[:, :2], accel, t_mag, mag)
    with pytest.raises(ValueError, match="strictly increasing"):
        qr.replay_flight_log(params, t[::-1].copy(), gyro, accel, t_mag, mag)
    with pytest.raises(ValueError, match="accel has 10 rows"):
        qr.replay_flight_log(params, t, gyro, accel[:10], t_mag, mag)
    with pytest.raises(ValueError, match="frame"):
        fd.replay(log, frame="ENU")


# ---- the frame conversion, checked on the log ----

def test_frd_ned_to_flu_nwu_conversion_on_the_log(log):
    """roll -> roll, pitch -> -pitch, yaw -> -yaw, checked three ways on real data."""
    q = np.asarray(log.q_ref, dtype=float)
    # 1. euler_ref is the ZYX decomposition of q_ref.
    assert np.allclose(fd.quaternion_to_euler(q), log.euler_ref, atol=1e-9)
    # 2. R_ours = D R_px4 D has the Euler angles of the conversion.
    d = fd.FRD_TO_FLU
    ours = fd.euler_px4_to_ours(log.euler_ref)
    for k in range(0, len(q), 97):
        w, x, y, z = q[k]
        r_px4 = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                          [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                          [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        r_ours = qr.rotation_matrix(ours[k])
        assert np.allclose(r_ours, d @ r_px4 @ d, atol=1e-9)
    # 3. At rest the converted accelerometer reads +g on body z (Z up).
    rest = log.t_imu < log.takeoff_time - fd.REST_MARGIN
    f = fd.frd_to_flu(log.accel[rest]).mean(axis=0)
    assert f[2] == pytest.approx(9.81, abs=0.1)
    # 4. Integrating the converted gyro with our kinematics over 1 s windows of flight
    #    reproduces the converted reference's change; the unconverted gyro does not.
    t_att = np.asarray(log.t_att)
    gyro_flu = fd.frd_to_flu(log.gyro)
    errs, errs_wrong = [], []
    for start in np.arange(10.0, 70.0, 5.0):
        i0, i1 = np.searchsorted(t_att, [start, start + 1.0])
        for g, out in ((gyro_flu, errs), (np.asarray(log.gyro), errs_wrong)):
            x = np.r_[ours[i0], 0.0, 0.0, 0.0]
            k0, k1 = np.searchsorted(log.t_imu, [t_att[i0], t_att[i1]])
            for k in range(k0 + 1, k1 + 1):
                x = qr.AttitudeEkf.propagate(x, g[k], log.t_imu[k] - log.t_imu[k - 1])
            e = x[:3] - ours[i1]
            e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
            out.append(np.abs(e).max())
    print(f"\ngyro integrated over 1 s vs reference change: max {math.degrees(max(errs)):.3f} deg "
          f"(unconverted gyro: {math.degrees(max(errs_wrong)):.2f} deg)")
    assert max(errs) < math.radians(0.3)
    assert max(errs_wrong) > 5 * max(errs)


# ---- the replay against PX4's EKF2 ----

def test_replay_of_the_px4_log_matches_ekf2(log, replayed):
    r, c = replayed, fd.compare_to_reference(replayed, log)
    base = log.meta["baseline_complementary"]
    print(f"\nbattery_brownout_v6c, {c['samples']} reference samples in flight, EKF params "
          f"accel_noise_std {r.params.ekf.accel_noise_std:.2f} m/s^2, low-pass "
          f"{r.params.ekf.accel_lowpass_cutoff} Hz:")
    for axis in ("roll", "pitch"):
        print(f"  {axis:5s} RMS {c[axis]['rms']:.3f} deg, max {c[axis]['max']:.3f} deg, mean {c[axis]['mean']:+.3f} deg"
              f"   (README complementary filter: {base[axis + '_deg']['rms']:.2f} / {base[axis + '_deg']['max_abs']:.2f})")
    print(f"  tilt  RMS {c['tilt']['rms']:.3f} deg, max {c['tilt']['max']:.3f} deg; yaw (offset "
          f"{c['yaw']['offset']:.2f} deg removed) RMS {c['yaw']['rms']:.3f}, max {c['yaw']['max']:.3f} deg")
    print(f"  final gyro bias (FRD) {np.array2string(c['final_gyro_bias'], precision=6)} vs EKF2 "
          f"{np.array2string(c['final_gyro_bias_ref'], precision=6)} rad/s: max diff {c['gyro_bias_error_max']:.2e}")
    print(f"  accel updates used/skipped {r.counters['accel_updates_used']}/{r.counters['accel_updates_skipped']}, "
          f"mag used/rejected {r.counters['mag_updates_used']}/{r.counters['mag_updates_rejected']} "
          f"(reference |B| {r.counters['mag_norm_reference']:.3f} G)")
    assert c["roll"]["rms"] < 0.5 and c["pitch"]["rms"] < 0.5
    assert c["roll"]["max"] < 2.0 and c["pitch"]["max"] < 2.0
    assert c["gyro_bias_error_max"] < 1e-3
    # The field is disturbed once armed: (nearly) every in-flight sample is rejected.
    assert r.counters["mag_updates_rejected"] >= 0.95 * len(log.t_mag)


def test_replayed_rates_and_accelerations_against_px4(log, replayed):
    """The KF's rate and angular acceleration next to PX4's filtered ones (not a target:
    PX4 low-passes them differently); printed, and checked to be the same signal."""
    t_rate = np.asarray(log.t_rate)
    flying = fd._flying_mask(t_rate, log.flying_intervals)
    rates = np.stack([np.interp(t_rate, replayed.time, replayed.body_rates_px4[:, i]) for i in range(3)], 1)
    acc = np.stack([np.interp(t_rate, replayed.time, replayed.body_angular_acceleration_px4[:, i])
                    for i in range(3)], 1)
    rate_err = np.sqrt(np.mean((rates - log.rate_ref)[flying] ** 2, axis=0))
    rate_rms = np.sqrt(np.mean(np.asarray(log.rate_ref)[flying] ** 2, axis=0))
    acc_corr = [np.corrcoef(acc[flying, i], np.asarray(log.ang_accel_ref)[flying, i])[0, 1] for i in range(3)]
    print(f"\nbody rates vs PX4 vehicle_angular_velocity: RMS difference {np.array2string(rate_err, precision=4)} "
          f"rad/s (signal RMS {np.array2string(rate_rms, precision=3)}); angular acceleration correlation "
          f"{np.array2string(np.array(acc_corr), precision=2)}")
    assert np.all(rate_err < 0.25 * rate_rms)
    assert min(acc_corr[:2]) > 0.5


def test_replay_result_frames_and_dataframe(log, replayed):
    # The same log given as arrays already in our frame gives the same estimates.
    arrays = {"t": log.t_imu, "gyro": fd.frd_to_flu(log.gyro), "accel": fd.frd_to_flu(log.accel),
              "t_mag": log.t_mag, "mag": fd.frd_to_flu(log.mag), "flying_intervals": log.flying_intervals}
    again = fd.replay(arrays, params=replayed.params, frame="FLU")
    assert np.allclose(again.euler, replayed.euler, atol=1e-12)
    assert np.allclose(replayed.euler_px4[:, 1], -replayed.euler[:, 1])
    assert np.allclose(replayed.gyro_bias_px4[:, 1:], -replayed.gyro_bias[:, 1:])
    df = replayed.to_dataframe()
    assert len(df) == len(log.t_imu)
    assert {"time_s", "roll_rad", "bias_z_rad_s", "pdot_rad_s2", "phiddot_rad_s2", "P_roll", "P_rdot"} <= set(df)
    # Initialisation from the rest window: roll/pitch of the mean accelerometer, its gyro mean.
    rest = log.t_imu < log.takeoff_time - fd.REST_MARGIN
    assert np.allclose(replayed.initial_gyro_bias, fd.frd_to_flu(log.gyro[rest]).mean(axis=0))
    tilt = qr.euler_from_gravity(fd.frd_to_flu(log.accel[rest]).mean(axis=0))
    assert np.allclose(replayed.initial_euler[:2], tilt[:2])
    ref_start = fd.replay(log, initial_yaw="reference")
    assert ref_start.initial_euler[2] == pytest.approx(fd.euler_px4_to_ours(log.euler_ref[0])[2])


# ---- the bias-augmented (aided inertial) EKF ----

@pytest.mark.parametrize("field, value", [
    ("accel_noise_density", 0.0),
    ("accel_bias_random_walk", -1e-4),
    ("velocity_noise_std", 0.0),
    ("position_gate", -1.0),
    ("aiding_timeout", 0.0),
    ("initial_accel_bias_std", 0.0),
    ("accel_bias_limit", float("nan")),
])
def test_extended_ekf_bad_params_raise_value_error_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"BiasAugmentedEkfParams\.{field}"):
        qr.BiasAugmentedEkfParams(**{field: value})
    p = fd.px4_extended_params()
    with pytest.raises(ValueError, match=rf"BiasAugmentedEkfParams\.{field}"):
        setattr(p, field, value)
        qr.BiasAugmentedEkf(p)


def test_extended_replay_refuses_bad_aiding_and_logs_without_it(log):
    params = fd.px4_extended_params(log)
    t, g, a = log.t_imu[:50], fd.frd_to_flu(log.gyro[:50]), fd.frd_to_flu(log.accel[:50])
    with pytest.raises(ValueError, match=r"replay_flight_log_aided: aid_position / aid_velocity have 3 / 2 rows; "
                                         r"t_aid has 3"):
        qr.replay_flight_log_aided(params, t, g, a, np.zeros(0), np.zeros((0, 3)), np.arange(3.0),
                                   np.zeros((3, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"t_aid must be non-decreasing"):
        qr.replay_flight_log_aided(params, t, g, a, np.zeros(0), np.zeros((0, 3)), np.array([0.0, 2.0, 1.0]),
                                   np.zeros((3, 3)), np.zeros((3, 3)))
    no_aiding = {k: v for k, v in log.arrays.items() if k not in ("t_pos", "pos_ned", "vel_ned", "pos_valid")}
    with pytest.raises(ValueError, match="vehicle_local_position"):
        fd.replay_extended(no_aiding)


def _synthetic_hover(bias, duration=150.0, dt=0.005, seed=3):
    """A vehicle held in place while it rolls, pitches and turns (a full turn per ~60 s):
    exact gyro (the mean rate over each interval) and specific force plus constant biases
    and white noise, our frames; aiding: zero velocity and the fixed position at 10 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, int(duration / dt) + 1) * dt
    tm = t - 0.5 * dt

    def euler(s):
        return np.stack([np.radians(8) * np.sin(0.5 * s), np.radians(6) * np.sin(0.7 * s + 0.4), 0.1 * s], 1)

    def rates(s):  # omega = W(Theta) Theta'
        e = euler(s)
        ed = np.stack([np.radians(8) * 0.5 * np.cos(0.5 * s), np.radians(6) * 0.7 * np.cos(0.7 * s + 0.4),
                       np.full_like(s, 0.1)], 1)
        sf, cf, st, ct = np.sin(e[:, 0]), np.cos(e[:, 0]), np.sin(e[:, 1]), np.cos(e[:, 1])
        return np.stack([ed[:, 0] - st * ed[:, 2], cf * ed[:, 1] + sf * ct * ed[:, 2],
                         -sf * ed[:, 1] + cf * ct * ed[:, 2]], 1)

    e = euler(tm)
    sf, cf, st, ct = np.sin(e[:, 0]), np.cos(e[:, 0]), np.sin(e[:, 1]), np.cos(e[:, 1])
    g = 9.80665
    accel = g * np.stack([-st, sf * ct, cf * ct], 1) + bias + 0.05 * rng.standard_normal((len(t), 3))
    gyro = rates(tm) + np.array([0.003, -0.002, 0.001]) + 2e-3 * rng.standard_normal((len(t), 3))
    t_aid = t[19::20]
    aid_pos = np.tile([0.0, 0.0, 1.0], (len(t_aid), 1)) + 0.02 * rng.standard_normal((len(t_aid), 3))
    aid_vel = 0.02 * rng.standard_normal((len(t_aid), 3))
    return t, gyro, accel, t_aid, aid_pos, aid_vel, euler(t)


def test_synthetic_accel_biases_recovered_by_the_extended_ekf_not_by_the_thesis_ekf():
    bias = np.array([0.12, -0.15, 0.08])
    t, gyro, accel, t_aid, aid_pos, aid_vel, truth = _synthetic_hover(bias)
    start = np.array(qr.euler_from_gravity(accel[0]))  # carries the bias as a tilt error
    start[2] = truth[0, 2]
    params = qr.BiasAugmentedEkfParams(gyro_noise_density=2e-3 * math.sqrt(0.005),
                                       accel_noise_density=0.05 * math.sqrt(0.005),
                                       velocity_noise_std=0.02, position_noise_std=0.02,
                                       initial_gyro_bias_std=0.01, use_magnetometer=False)
    none = np.zeros(0), np.zeros((0, 3))
    ext = qr.replay_flight_log_aided(params, t, gyro, accel, *none, t_aid, aid_pos, aid_vel, initial_euler=start)
    thesis_params = qr.CascadeEstimatorParams()
    thesis_params.ekf.gyro_noise_density = params.gyro_noise_density
    thesis_params.ekf.use_magnetometer = False
    thesis_params.rate.steady_state_gain = False
    thesis = qr.replay_flight_log(thesis_params, t, gyro, accel, *none, initial_euler=start)
    late = t > 75.0
    est = ext["accel_bias"][-1]
    err_ext = ext["euler"][late, :2] - truth[late, :2]
    err_thesis = thesis["euler"][late, :2] - truth[late, :2]
    print(f"\nsynthetic hover: accel bias {np.round(est, 4)} (true {bias}); roll/pitch mean error "
          f"extended {np.degrees(err_ext.mean(0)).round(3)}, thesis {np.degrees(err_thesis.mean(0)).round(3)} deg")
    np.testing.assert_allclose(est, bias, rtol=0.10)
    # the thesis EKF reads b as gravity: roll off by b_y / g, pitch by -b_x / g
    np.testing.assert_allclose(err_thesis.mean(0), [bias[1] / 9.80665, -bias[0] / 9.80665], rtol=0.25)
    assert np.all(np.abs(err_ext.mean(0)) < 0.1 * np.abs(err_thesis.mean(0)))
    assert ext["aided"][late].all() and ext["velocity_updates_rejected"] == 0


@pytest.fixture(scope="module")
def extended(log):
    return fd.replay_extended(log)


def test_extended_ekf_on_the_px4_log_against_ekf2(log, replayed, extended):
    """The real-flight figures (regression checks with margins; README for the goals)."""
    c, th = fd.compare_to_reference(extended, log), fd.compare_to_reference(replayed, log)
    ab = fd.accel_bias_comparison(extended, log)
    sd = np.sqrt(extended.covariance_diagonal[-1, 12:15])
    print(f"\nextended EKF vs EKF2: roll {c['roll']['rms']:.3f} / {c['roll']['max']:.3f} deg RMS / max "
          f"(mean {c['roll']['mean']:+.3f}), pitch {c['pitch']['rms']:.3f} / {c['pitch']['max']:.3f}; thesis EKF "
          f"roll {th['roll']['rms']:.3f} / {th['roll']['max']:.3f}, pitch {th['pitch']['rms']:.3f} / "
          f"{th['pitch']['max']:.3f}\n  final gyro bias error {np.array2string(c['gyro_bias_error'], precision=6)} "
          f"rad/s; final accel bias {np.round(ab['final'], 4)} vs EKF2 {np.round(ab['final_ekf2'], 4)} m/s^2 "
          f"(+- {np.round(sd, 3)}); counters {extended.counters}")
    # measured 0.332 / 0.671 and 0.289 / 0.504 deg
    assert c["roll"]["rms"] < 0.40 and c["pitch"]["rms"] < 0.35
    assert c["roll"]["max"] < 1.0 and c["pitch"]["max"] < 1.0
    # the thesis EKF's steady roll offset (-0.40 deg, EKF2's accel-bias) mostly removed
    assert abs(c["roll"]["mean"]) < 0.5 * abs(th["roll"]["mean"])
    assert c["roll"]["rms"] < 0.8 * th["roll"]["rms"] and c["roll"]["max"] < 0.6 * th["roll"]["max"]
    # biases: measured final gyro error (0.07, 0.30, -0.70) mrad/s, accel (0.033, 0.041, 0.005) m/s^2
    assert c["gyro_bias_error_max"] < 1e-3
    assert np.all(np.abs(ab["final_error"]) < [0.06, 0.06, 0.02])
    # the horizontal bias is weakly observable on this flight (13 deg of yaw change) and
    # the filter says so; the vertical one is well observed
    assert np.all(sd[:2] > 0.05) and sd[2] < 0.02
    assert extended.counters["velocity_updates_rejected"] == 0 and extended.counters["accel_bias_limited"] == 0
    assert extended.aided[extended.time > 1.0].all()
