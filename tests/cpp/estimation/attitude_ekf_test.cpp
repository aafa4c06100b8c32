// Attitude + gyro-bias EKF (eq 6.15-6.18): the models against finite differences,
// convergence from a 20 deg attitude error and a wrong bias on IMU data made by the
// simulator's Imu from an exactly known motion, covariance health over 1e5 steps, yaw
// across +-pi, the accelerometer and magnetometer gates, and every params check.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/estimation/attitude_ekf.hpp"
#include "quadrobust/model/rotations.hpp"
#include "quadrobust/sensors/imu.hpp"
#include "scripted_motion.hpp"

namespace quadrobust {
namespace {

using testing::ScriptedMotion;
using testing::wrap_pi;
using Vector6 = AttitudeEkf::Vector6;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(AttitudeEkfParams, DefaultsAreValid) { EXPECT_NO_THROW(AttitudeEkfParams{}.validate()); }

TEST(AttitudeEkfParams, EveryBadFieldIsNamed) {
  auto bad = [](auto mutate, const char* needle) {
    AttitudeEkfParams p;
    mutate(p);
    EXPECT_INVALID(p.validate(), needle);
    EXPECT_INVALID(AttitudeEkf{p}, needle);
  };
  // Non-positive noise variances / stds.
  bad([](auto& p) { p.gyro_noise_density = 0.0; }, "AttitudeEkfParams.gyro_noise_density (0)");
  bad([](auto& p) { p.gyro_noise_density = -1e-3; }, "AttitudeEkfParams.gyro_noise_density");
  bad([](auto& p) { p.gyro_bias_random_walk = 0.0; }, "AttitudeEkfParams.gyro_bias_random_walk");
  bad([](auto& p) { p.accel_noise_std = 0.0; }, "AttitudeEkfParams.accel_noise_std (0)");
  bad([](auto& p) { p.accel_noise_std = kNaN; }, "AttitudeEkfParams.accel_noise_std");
  bad([](auto& p) { p.yaw_noise_std = -0.1; }, "AttitudeEkfParams.yaw_noise_std");
  bad([](auto& p) { p.initial_angle_std = 0.0; }, "AttitudeEkfParams.initial_angle_std");
  bad([](auto& p) { p.initial_bias_std = 0.0; }, "AttitudeEkfParams.initial_bias_std");
  bad([](auto& p) { p.gravity = 0.0; }, "AttitudeEkfParams.gravity");
  bad([](auto& p) { p.accel_gate = -0.1; }, "AttitudeEkfParams.accel_gate");
  bad([](auto& p) { p.accel_gate_mode = static_cast<AccelGateMode>(7); }, "AttitudeEkfParams.accel_gate_mode");
  bad([](auto& p) { p.accel_lowpass_cutoff = -1.0; }, "AttitudeEkfParams.accel_lowpass_cutoff");
  bad([](auto& p) { p.mag_norm_gate = -0.1; }, "AttitudeEkfParams.mag_norm_gate");
  bad([](auto& p) { p.mag_dip_gate = -0.1; }, "AttitudeEkfParams.mag_dip_gate");
  bad([](auto& p) { p.mag_norm_reference = -0.3; }, "AttitudeEkfParams.mag_norm_reference");
  bad([](auto& p) { p.mag_dip_reference = 2.0; }, "AttitudeEkfParams.mag_dip_reference");
  bad([](auto& p) { p.mag_reference_samples = 0; }, "AttitudeEkfParams.mag_reference_samples (0)");
  bad([](auto& p) { p.mag_declination = kNaN; }, "AttitudeEkfParams.mag_declination");
}

TEST(AttitudeEkf, BadStepInputsRaise) {
  AttitudeEkf ekf{AttitudeEkfParams{}};
  EXPECT_INVALID(ekf.predict(Eigen::Vector3d::Zero(), 0.0), "dt (0)");
  EXPECT_INVALID(ekf.predict(Eigen::Vector3d::Zero(), -1e-3), "dt");
  EXPECT_INVALID(ekf.reset(Eigen::Vector3d(kNaN, 0, 0)), "euler[0]");
}

// ---- the models ----

TEST(AttitudeEkf, PropagationJacobianMatchesCentralDifferences) {
  const double dt = 0.02;  // a long step makes the second-order terms of the map visible
  const Eigen::Vector3d gyro(0.7, -1.1, 0.5);
  double worst = 0.0;
  for (const Eigen::Vector3d& euler : {Eigen::Vector3d(0.3, -0.4, 1.0), Eigen::Vector3d(-0.8, 0.9, -2.0),
                                      Eigen::Vector3d(0.05, 0.02, 0.3)}) {
    Vector6 x;
    x << euler, 0.02, -0.03, 0.01;
    const AttitudeEkf::Matrix6 f = AttitudeEkf::propagation_jacobian(x, gyro, dt);
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      Vector6 xp = x, xm = x;
      xp(j) += h;
      xm(j) -= h;
      const Vector6 col = (AttitudeEkf::propagate(xp, gyro, dt) - AttitudeEkf::propagate(xm, gyro, dt)) / (2 * h);
      worst = std::max(worst, (col - f.col(j)).cwiseAbs().maxCoeff());
    }
  }
  std::cout << "[ figures  ] propagation Jacobian vs central difference: max |error| " << worst << "\n";
  EXPECT_LT(worst, 1e-8);
}

TEST(AttitudeEkf, PropagationIsASecondOrderIntegrator) {
  // Integrate the exact body rates of a known motion over 2 s: the midpoint map's global
  // error falls by ~4x when dt halves.
  ScriptedMotion motion;
  auto run = [&](double dt) {
    Vector6 x;
    x << motion.euler(0.0), 0, 0, 0;
    const int n = static_cast<int>(std::lround(2.0 / dt));
    for (int k = 0; k < n; ++k) {
      // The gyro of a real IMU is the mean rate over the interval: midpoint sample.
      x = AttitudeEkf::propagate(x, motion.body_rates((k + 0.5) * dt), dt);
    }
    Eigen::Vector3d err = x.head<3>() - motion.euler(2.0);
    err.z() = wrap_pi(err.z());
    return err.norm();
  };
  const double e1 = run(0.01), e2 = run(0.005), e3 = run(0.0025);
  std::cout << "[ figures  ] propagation error over 2 s: dt 10/5/2.5 ms -> " << e1 << " / " << e2 << " / "
            << e3 << " rad (ratios " << e1 / e2 << ", " << e2 / e3 << ")\n";
  EXPECT_GT(e1 / e2, 3.0);
  EXPECT_GT(e2 / e3, 3.0);
}

TEST(AttitudeEkf, AccelerometerModelAndJacobian) {
  const double g = 9.8;
  // Level and at rest: +g on body z (Z up).
  Vector6 level = Vector6::Zero();
  EXPECT_TRUE(AttitudeEkf::accelerometer_model(level, g, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())
                  .isApprox(Eigen::Vector3d(0, 0, g), 1e-15));
  // g R^T e_z for an arbitrary attitude (independent of yaw).
  Vector6 x;
  x << 0.4, -0.3, 2.2, 0.01, 0.02, -0.03;
  const Eigen::Vector3d expected = g * rotation_matrix(x.head<3>()).transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_TRUE(AttitudeEkf::accelerometer_model(x, g, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())
                  .isApprox(expected, 1e-14));
  // A positive pitch (about body y, which points left: nose down) reads f_x = -g s_theta < 0.
  Vector6 pitched = Vector6::Zero();
  pitched(1) = 0.1;
  EXPECT_LT(AttitudeEkf::accelerometer_model(pitched, g, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).x(), 0.0);
  // Jacobian vs central differences, with the w x v_B term active.
  const Eigen::Vector3d gyro(0.3, -0.2, 0.5), v(2.0, -1.0, 0.5);
  const auto h = AttitudeEkf::accelerometer_jacobian(x, g, v);
  double worst = 0.0;
  for (int j = 0; j < 6; ++j) {
    Vector6 xp = x, xm = x;
    xp(j) += 1e-6;
    xm(j) -= 1e-6;
    const Eigen::Vector3d col =
        (AttitudeEkf::accelerometer_model(xp, g, gyro, v) - AttitudeEkf::accelerometer_model(xm, g, gyro, v)) / 2e-6;
    worst = std::max(worst, (col - h.col(j)).cwiseAbs().maxCoeff());
  }
  std::cout << "[ figures  ] accelerometer Jacobian vs central difference: max |error| " << worst << "\n";
  EXPECT_LT(worst, 1e-8);
}

TEST(AttitudeEkf, GravityAndHeadingHelpersInvertTheModels) {
  const Eigen::Vector3d field_world(0.25, 0.0, -0.4330127018922193);  // ImuParams default, 60 deg dip
  for (const Eigen::Vector3d& e : {Eigen::Vector3d(0.2, -0.3, 1.0), Eigen::Vector3d(-0.5, 0.4, -2.9),
                                  Eigen::Vector3d(0.0, 0.0, 3.1)}) {
    const Eigen::Matrix3d r = rotation_matrix(e);
    const Eigen::Vector3d f = 9.8 * r.transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d tilt = euler_from_gravity(f);
    EXPECT_NEAR(tilt.x(), e.x(), 1e-12);
    EXPECT_NEAR(tilt.y(), e.y(), 1e-12);
    const Eigen::Vector3d m = r.transpose() * field_world;
    EXPECT_NEAR(wrap_pi(heading_from_magnetometer(m, e.x(), e.y()) - e.z()), 0.0, 1e-12);
    EXPECT_NEAR(magnetic_dip(m, e.x(), e.y()), 60.0 * kDeg, 1e-12);
    // Declination: north 0.3 rad from +X shifts the heading by 0.3.
    const Eigen::Vector3d m_decl = r.transpose() * (rotation_matrix(Eigen::Vector3d(0, 0, 0.3)) * field_world);
    EXPECT_NEAR(wrap_pi(heading_from_magnetometer(m_decl, e.x(), e.y(), 0.3) - e.z()), 0.0, 1e-12);
  }
}

// ---- filtering on simulated IMU data ----

struct RunFigures {
  double final_bias_error = 0, max_yaw_step = 0;
  Eigen::Vector3d max_late_error_deg = Eigen::Vector3d::Zero();  ///< per axis, last 20 %
  /// As above, roll and pitch less the tilt the accelerometer bias fakes (b_y / g, -b_x / g).
  Eigen::Vector3d max_late_residual_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_accel_bias = Eigen::Vector3d::Zero();
  double min_eigenvalue = 0, asymmetry = 0;
  Eigen::Vector3d final_bias = Eigen::Vector3d::Zero(), true_bias = Eigen::Vector3d::Zero();
};

/// Runs the EKF at 1 kHz on Imu samples of `motion` for `duration`, started with
/// `euler_error` and a zero bias. "late" = the last 20 % of the run.
RunFigures run_ekf(const ScriptedMotion& motion, const ImuParams& imu_params, const AttitudeEkfParams& params,
                   const Eigen::Vector3d& euler_error, double duration, std::uint64_t seed = 7) {
  const double dt = 1e-3;
  Imu imu(imu_params, dt, seed);
  AttitudeEkf ekf(params);
  ekf.reset(motion.euler(0.0) + euler_error, Eigen::Vector3d::Zero());
  RunFigures out;
  const int n = static_cast<int>(std::lround(duration / dt));
  double previous_yaw = ekf.euler().z();
  for (int k = 1; k <= n; ++k) {
    const double t = k * dt;
    // Sample at the middle of the interval: the gyro is the interval's mean rate.
    const ImuMeasurement m = imu.sample(motion.state(t - 0.5 * dt), motion.derivative(t - 0.5 * dt));
    ekf.predict(m.gyro, dt);
    ekf.update_accelerometer(m.accel);
    ekf.update_compass(m.yaw, m.mag);
    out.max_yaw_step = std::max(out.max_yaw_step, std::abs(ekf.euler().z() - previous_yaw));
    previous_yaw = ekf.euler().z();
    Eigen::Vector3d err = ekf.euler() - motion.euler(t - 0.5 * dt);
    err.z() = wrap_pi(err.z());
    if (k > 0.8 * n) {
      out.max_late_error_deg = out.max_late_error_deg.cwiseMax(err.cwiseAbs() / kDeg);
      const Eigen::Vector3d fake_tilt(imu.accel_bias().y() / imu_params.gravity,
                                      -imu.accel_bias().x() / imu_params.gravity, 0.0);
      out.max_late_residual_deg = out.max_late_residual_deg.cwiseMax((err - fake_tilt).cwiseAbs() / kDeg);
    }
  }
  out.final_bias = ekf.gyro_bias();
  out.true_bias = imu.gyro_bias();
  out.true_accel_bias = imu.accel_bias();
  out.final_bias_error = (out.final_bias - out.true_bias).cwiseAbs().maxCoeff();
  const AttitudeEkf::Matrix6& p = ekf.covariance();
  out.asymmetry = (p - p.transpose()).cwiseAbs().maxCoeff();
  out.min_eigenvalue = Eigen::SelfAdjointEigenSolver<AttitudeEkf::Matrix6>(p).eigenvalues().minCoeff();
  return out;
}

ImuParams preset_imu() {
  ImuParams p;  // PX4-SITL noise, the hover preset's constant gyro bias
  p.gyro_bias = Eigen::Vector3d(0.01, -0.008, 0.005);
  return p;
}

TEST(AttitudeEkf, ConvergesFrom20DegreesAndAWrongBias) {
  ScriptedMotion motion;  // +-10 / +-8 / +-17 deg, no translation
  AttitudeEkfParams params;
  const RunFigures r = run_ekf(motion, preset_imu(), params, Eigen::Vector3d(20, -20, 20) * kDeg, 60.0);
  // The accelerometer bias (ImuParams: a 6e-3 m/s^3/sqrt(Hz) walk, ~0.05 m/s^2 after
  // 60 s) is indistinguishable from tilt: roll and pitch settle b_a,y / g and -b_a,x / g
  // off the truth (up to 0.7 deg in this run's last 12 s, depending on the seed), the
  // floor of any gravity-referenced tilt estimate. Less that, the EKF's own error: the
  // bias walks ~0.02 m/s^2 (0.1 deg) per correction time constant (8.6 s) and the EKF
  // follows it with that lag, so ~0.1-0.25 deg (seeds 1-8).
  std::cout << "[ figures  ] start error 20 deg, bias 0: max error over the last 12 s of 60 roll/pitch/yaw "
            << r.max_late_error_deg.transpose() << " deg; less the accel-bias tilt "
            << r.max_late_residual_deg.head<2>().transpose() << " deg (true accel bias "
            << r.true_accel_bias.transpose() << " m/s^2); gyro bias estimate " << r.final_bias.transpose()
            << " vs true " << r.true_bias.transpose() << " rad/s (max error " << r.final_bias_error << ")\n";
  EXPECT_LT(r.max_late_residual_deg.x(), 0.3);
  EXPECT_LT(r.max_late_residual_deg.y(), 0.3);
  EXPECT_LT(r.max_late_error_deg.z(), 0.3);  // the compass (0.01 rad per sample at 1 kHz)
  // 1e-3 rad/s is 10 % of the preset's bias: the bias is learnt, not guessed.
  EXPECT_LT(r.final_bias_error, 1e-3);
}

TEST(AttitudeEkf, CovarianceStaysSymmetricPositiveDefiniteOver1e5Steps) {
  ScriptedMotion motion;
  AttitudeEkfParams params;
  const RunFigures r = run_ekf(motion, preset_imu(), params, Eigen::Vector3d::Zero(), 100.0);
  std::cout << "[ figures  ] after 1e5 steps: min eigenvalue of P " << r.min_eigenvalue << ", max |P - P^T| "
            << r.asymmetry << "\n";
  EXPECT_GT(r.min_eigenvalue, 0.0);
  EXPECT_LT(r.asymmetry, 1e-12);
}

TEST(AttitudeEkf, RankTwoAccelerometerUpdateEqualsTheJosephForm) {
  // Without a body velocity the update runs in the reduced rank-2 form (header
  // "Covariance"); with a body velocity of 1e-200 m/s (no effect on the model) it runs
  // in the full Joseph form. Two filters fed the same tumbling-gyro sequence and tilted
  // specific forces must agree at every step.
  AttitudeEkfParams params;
  params.accel_gate = 0.0;  // every sample fused
  AttitudeEkf reduced(params), joseph(params);
  reduced.reset({0.3, -0.2, 1.0}, {0.01, -0.02, 0.005});
  joseph.reset({0.3, -0.2, 1.0}, {0.01, -0.02, 0.005});
  const Eigen::Vector3d tiny(1e-200, 0.0, 0.0);
  double max_state = 0.0, max_cov = 0.0, max_cov_entry = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = 1e-3 * k;
    const Eigen::Vector3d gyro(0.8 * std::sin(3.0 * t), -0.5 * std::cos(2.0 * t), 0.3);
    const Eigen::Vector3d force(2.0 * std::sin(t), -1.5 + std::cos(5.0 * t), 9.3);
    reduced.predict(gyro, 1e-3);
    joseph.predict(gyro, 1e-3);
    ASSERT_TRUE(reduced.update_accelerometer(force));
    ASSERT_TRUE(joseph.update_accelerometer(force, tiny));
    max_state = std::max(max_state, (reduced.state() - joseph.state()).cwiseAbs().maxCoeff());
    max_cov = std::max(max_cov, (reduced.covariance() - joseph.covariance()).cwiseAbs().maxCoeff());
    max_cov_entry = std::max(max_cov_entry, joseph.covariance().cwiseAbs().maxCoeff());
  }
  std::cout << "[ figures  ] rank-2 vs Joseph over 2000 updates: max |dx| " << max_state << ", max |dP| "
            << max_cov << " (largest |P_ij| " << max_cov_entry << ")\n";
  EXPECT_LT(max_state, 1e-12);
  EXPECT_LT(max_cov, 1e-12 * max_cov_entry);
  EXPECT_EQ(reduced.covariance(), reduced.covariance().transpose());
}

TEST(AttitudeEkf, YawAcrossPlusMinusPiHasNoJump) {
  ScriptedMotion motion;
  motion.offset.z() = 2.8;
  motion.amplitude.z() = 0.0;
  motion.yaw_rate = 0.5;  // crosses +pi after ~0.7 s, and again every 12.6 s
  AttitudeEkfParams params;
  const RunFigures r = run_ekf(motion, preset_imu(), params, Eigen::Vector3d::Zero(), 30.0);
  std::cout << "[ figures  ] yaw through +-pi: largest step of the wrapped yaw state "
            << r.max_yaw_step << " rad (a wrap shows as ~2 pi), largest late yaw error "
            << r.max_late_error_deg.z() << " deg\n";
  // The state itself wraps, so one step of ~2 pi at each crossing is the wrap, not a jump in
  // the estimate: the estimate's wrapped error is what must stay small.
  EXPECT_LT(r.max_late_error_deg.z(), 0.5);
  // And the estimate does cross (the state really is kept in (-pi, pi]).
  AttitudeEkf ekf{params};
  ekf.reset(Eigen::Vector3d(0, 0, kPi - 0.01));
  ekf.predict(Eigen::Vector3d(0, 0, 1.0), 0.02);
  EXPECT_NEAR(ekf.euler().z(), -kPi + 0.01, 1e-9);
  // A heading just across the cut pulls the state the short way round.
  ekf.reset(Eigen::Vector3d(0, 0, kPi - 0.01));
  ekf.update_yaw(-kPi + 0.01);
  EXPECT_GT(std::abs(ekf.euler().z()), kPi - 0.01);
}

TEST(AttitudeEkf, YawErrorIsWrappedNotTwoPiOff) {
  // Continuous yaw error through many crossings: the unwrapped estimate tracks the truth.
  ScriptedMotion motion;
  motion.amplitude.z() = 0.0;
  motion.yaw_rate = 2.0;  // a crossing every 3.1 s
  const double dt = 1e-3;
  Imu imu(preset_imu(), dt, 3);
  AttitudeEkfParams params;
  AttitudeEkf ekf(params);
  ekf.reset(motion.euler(0.0));
  double unwrapped = ekf.euler().z(), previous = unwrapped, worst = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * dt;
    const ImuMeasurement m = imu.sample(motion.state(t - 0.5 * dt), motion.derivative(t - 0.5 * dt));
    ekf.predict(m.gyro, dt);
    ekf.update_accelerometer(m.accel);
    ekf.update_compass(m.yaw, m.mag);
    unwrapped += wrap_pi(ekf.euler().z() - previous);
    previous = ekf.euler().z();
    if (t > 5.0) worst = std::max(worst, std::abs(unwrapped - motion.euler(t - 0.5 * dt).z()));
  }
  std::cout << "[ figures  ] 2 rad/s yaw, 6 crossings of +-pi: max |unwrapped estimate - truth| " << worst / kDeg
            << " deg\n";
  EXPECT_LT(worst, 1.0 * kDeg);
}

TEST(AttitudeEkf, AccelerometerGateSkipsOrDownweights) {
  AttitudeEkfParams params;
  params.accel_gate = 0.1;
  AttitudeEkf ekf(params);
  const Eigen::Vector3d good(0.0, 0.0, 9.8), hard_push(0.0, 3.0, 9.8 * 1.5);
  EXPECT_TRUE(ekf.update_accelerometer(good));
  EXPECT_FALSE(ekf.update_accelerometer(hard_push));
  EXPECT_EQ(ekf.accel_updates_used(), 1u);
  EXPECT_EQ(ekf.accel_updates_skipped(), 1u);
  EXPECT_NEAR(ekf.euler().x(), 0.0, 1e-12);  // the skipped sample changed nothing

  // inflate: fused, but moves a converged state (P small against R) far less than with
  // the gate off: the variance grows by (5.2 / 0.98)^2 = 28 here.
  params.accel_gate_mode = AccelGateMode::inflate;
  params.initial_angle_std = 0.01;
  AttitudeEkf inflated(params);
  params.accel_gate = 0.0;
  AttitudeEkf ungated(params);
  EXPECT_TRUE(inflated.update_accelerometer(hard_push));
  EXPECT_TRUE(ungated.update_accelerometer(hard_push));
  EXPECT_EQ(inflated.accel_updates_downweighted(), 1u);
  std::cout << "[ figures  ] a 1.5 g sample with 3 m/s^2 sideways: roll step " << ungated.euler().x() / kDeg
            << " deg ungated, " << inflated.euler().x() / kDeg << " deg inflated\n";
  EXPECT_LT(std::abs(inflated.euler().x()), 0.2 * std::abs(ungated.euler().x()));
}

TEST(AttitudeEkf, LowPassRejectsVibrationThatBiasesTheGatedTilt) {
  // A level vehicle held still, vibrating at 90 Hz with 20 m/s^2 amplitude along an axis
  // tilted 0.3 rad from body z (real in-flight |accel| reaches 21 m/s^2 at p99 on the
  // PX4 log). The norm gate then accepts the samples with |f| ~= g, which are not only
  // those near zero vibration but also those near s = -2 g cos(0.3) / 20, where the
  // sideways component is large: the gated raw update is biased. Low-passed first (5 Hz),
  // the vibration is gone before the gate sees it.
  const double dt = 1.0 / 200.0, amplitude = 20.0, axis_tilt = 0.3;
  auto run = [&](double cutoff) {
    AttitudeEkfParams params;
    params.accel_lowpass_cutoff = cutoff;
    params.gyro_noise_density = 1.5e-3;
    params.accel_noise_std = 2.0;
    AttitudeEkf ekf(params);
    ekf.reset(Eigen::Vector3d::Zero());
    for (int k = 1; k <= 200 * 60; ++k) {
      const double s = std::sin(2 * kPi * 90.0 * k * dt + 0.1);
      ekf.predict(Eigen::Vector3d::Zero(), dt);
      ekf.update_accelerometer(Eigen::Vector3d(0.0, amplitude * s * std::sin(axis_tilt),
                                               9.8 + amplitude * s * std::cos(axis_tilt)));
    }
    return std::make_pair(ekf.euler().x(), ekf.accel_updates_skipped());
  };
  const auto raw = run(0.0), filtered = run(5.0);
  std::cout << "[ figures  ] 90 Hz, 20 m/s^2 vibration, gate 0.1: roll after 60 s " << raw.first / kDeg
            << " deg raw (" << raw.second << " of 12000 skipped), " << filtered.first / kDeg
            << " deg low-passed at 5 Hz (" << filtered.second << " skipped)\n";
  EXPECT_LT(std::abs(filtered.first), 0.1 * kDeg);
  EXPECT_GT(std::abs(raw.first), 10.0 * std::abs(filtered.first));
  EXPECT_LT(filtered.second, raw.second);
}

TEST(AttitudeEkf, MagnetometerNormGateRejectsADisturbedField) {
  // Clean field for the first 10 s, then a 2.5x stronger, rotated field (motor currents):
  // the gate rejects it and yaw comes from the gyro.
  ScriptedMotion motion;
  const double dt = 1e-3;
  ImuParams imu_params = preset_imu();
  Imu imu(imu_params, dt, 11);
  AttitudeEkfParams params;
  // The heading computed from the noisy field: 4e-4 / sqrt(1e-3) = 0.013 G per axis on a
  // 0.25 G horizontal component, i.e. about 0.05 rad per sample.
  params.yaw_noise_std = 0.05;
  AttitudeEkf gated(params);
  params.mag_norm_gate = 0.0;
  AttitudeEkf ungated(params);
  gated.reset(motion.euler(0.0));
  ungated.reset(motion.euler(0.0));
  const Eigen::Matrix3d disturbance = 2.5 * rotation_matrix(Eigen::Vector3d(0.0, 0.0, 0.8));
  double gated_err = 0, ungated_err = 0;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * dt;
    const ImuMeasurement m = imu.sample(motion.state(t - 0.5 * dt), motion.derivative(t - 0.5 * dt));
    const bool disturbed = t > 10.0;
    const Eigen::Vector3d field = disturbed ? Eigen::Vector3d(disturbance * m.mag) : m.mag;
    for (AttitudeEkf* e : {&gated, &ungated}) {
      e->predict(m.gyro, dt);
      e->update_accelerometer(m.accel);
      e->update_magnetometer(field);  // heading from the field vector
    }
    if (t > 19.0) {
      gated_err = std::max(gated_err, std::abs(wrap_pi(gated.euler().z() - motion.euler(t - 0.5 * dt).z())));
      ungated_err = std::max(ungated_err, std::abs(wrap_pi(ungated.euler().z() - motion.euler(t - 0.5 * dt).z())));
    }
  }
  std::cout << "[ figures  ] disturbed field after 10 s: mag used/rejected " << gated.mag_updates_used() << "/"
            << gated.mag_updates_rejected() << " (reference " << gated.mag_norm_reference()
            << " G); final yaw error " << gated_err / kDeg << " deg gated vs " << ungated_err / kDeg
            << " deg ungated\n";
  EXPECT_GE(gated.mag_updates_rejected(), 9900u);
  EXPECT_NEAR(gated.mag_norm_reference(), imu_params.magnetic_field.norm(), 0.02);
  // Gated, yaw is the gyro's for the last 10 s: its drift is the z-bias error left after
  // 10 s of heading fusion (~1e-3 rad/s here, partly from the tilt error the 60 deg dip
  // turns into heading error), so ~0.6 deg; 2 deg bounds a 3.5e-3 rad/s bias error.
  EXPECT_LT(gated_err, 2.0 * kDeg);
  EXPECT_GT(ungated_err, 20.0 * kDeg);  // the disturbance rotates the heading by 0.8 rad
}

TEST(AttitudeEkf, MagnetometerOffMeansNoHeadingUpdates) {
  AttitudeEkfParams params;
  params.use_magnetometer = false;
  AttitudeEkf ekf(params);
  EXPECT_FALSE(ekf.update_compass(1.0, Eigen::Vector3d(0.25, 0, -0.43)));
  EXPECT_FALSE(ekf.update_magnetometer(Eigen::Vector3d(0.25, 0, -0.43)));
  EXPECT_EQ(ekf.euler().z(), 0.0);
  EXPECT_EQ(ekf.mag_updates_used() + ekf.mag_updates_rejected(), 0u);
}

TEST(AttitudeEkfParams, NoiseAndInitialStdsNeedARepresentableVariance) {
  const std::vector<std::pair<std::string, double AttitudeEkfParams::*>> stds = {
      {"gyro_noise_density", &AttitudeEkfParams::gyro_noise_density},
      {"gyro_bias_random_walk", &AttitudeEkfParams::gyro_bias_random_walk},
      {"accel_noise_std", &AttitudeEkfParams::accel_noise_std},
      {"yaw_noise_std", &AttitudeEkfParams::yaw_noise_std},
      {"initial_angle_std", &AttitudeEkfParams::initial_angle_std},
      {"initial_bias_std", &AttitudeEkfParams::initial_bias_std}};
  for (const auto& [name, member] : stds) {
    AttitudeEkfParams p;
    p.*member = 1e-300;  // positive, but its square is exactly 0: that noise would vanish
    EXPECT_INVALID(p.validate(), "AttitudeEkfParams." + name + " (1e-300) must be finite and > 0 with a representable variance");
    p.*member = 1e300;  // its square overflows to inf
    EXPECT_INVALID(p.validate(), "AttitudeEkfParams." + name + " (1e+300)");
    p.*member = 1e-150;  // tiny but representable: a researcher's "almost noise-free"
    EXPECT_NO_THROW(p.validate()) << name;
  }
}

TEST(AttitudeEkf, InflateGateWhoseVarianceOverflowsSkipsTheSample) {
  // A gate of 1e-300 g scales the variance by (deviation / 1e-300 g)^2 = inf; the update
  // with R = inf used to give 0 * inf = NaN in the covariance. It carries no information:
  // the sample is skipped.
  AttitudeEkfParams params;
  params.accel_gate_mode = AccelGateMode::inflate;
  params.accel_gate = 1e-300;
  AttitudeEkf ekf(params);
  EXPECT_FALSE(ekf.update_accelerometer(Eigen::Vector3d(0.0, 3.0, 9.8 * 1.5)));
  EXPECT_EQ(ekf.accel_updates_skipped(), 1u);
  EXPECT_EQ(ekf.accel_updates_downweighted(), 0u);
  EXPECT_TRUE(ekf.euler().allFinite());
  EXPECT_TRUE(ekf.covariance().allFinite());
}

}  // namespace
}  // namespace quadrobust
