// Bias-augmented aided inertial EKF: a synthetic flight with known constant gyro and
// accelerometer biases (exact IMU of ScriptedMotion plus seeded noise, velocity and
// position aiding at 10 Hz) against the thesis EKF on the same data; what the filter
// does without aiding (biases held, attitude from gravity, covariance bounded); gates;
// and every params check.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>

#include "expect_invalid.hpp"
#include "quadrobust/estimation/attitude_ekf.hpp"
#include "quadrobust/estimation/bias_augmented_ekf.hpp"
#include "quadrobust/model/rotations.hpp"
#include "scripted_motion.hpp"

namespace quadrobust {
namespace {

using testing::ScriptedMotion;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.80665;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(BiasAugmentedEkfParams, DefaultsAreValid) { EXPECT_NO_THROW(BiasAugmentedEkfParams{}.validate()); }

TEST(BiasAugmentedEkfParams, EveryBadFieldIsNamed) {
  auto bad = [](auto mutate, const char* needle) {
    BiasAugmentedEkfParams p;
    mutate(p);
    EXPECT_INVALID(p.validate(), needle);
    EXPECT_INVALID(BiasAugmentedEkf{p}, needle);
  };
  bad([](auto& p) { p.gyro_noise_density = 0.0; }, "BiasAugmentedEkfParams.gyro_noise_density (0)");
  bad([](auto& p) { p.gyro_bias_random_walk = -1.0; }, "gyro_bias_random_walk");
  bad([](auto& p) { p.accel_noise_density = kNaN; }, "accel_noise_density");
  bad([](auto& p) { p.accel_bias_random_walk = 1e-300; }, "accel_bias_random_walk");
  bad([](auto& p) { p.velocity_noise_std = 0.0; }, "velocity_noise_std");
  bad([](auto& p) { p.position_noise_std = -0.1; }, "position_noise_std");
  bad([](auto& p) { p.velocity_gate = -1.0; }, "velocity_gate");
  bad([](auto& p) { p.position_gate = kNaN; }, "position_gate");
  bad([](auto& p) { p.aiding_timeout = 0.0; }, "aiding_timeout");
  bad([](auto& p) { p.unaided_position_std = 0.0; }, "unaided_position_std");
  bad([](auto& p) { p.gravity_noise_std = 0.0; }, "gravity_noise_std");
  bad([](auto& p) { p.accel_gate = -0.1; }, "accel_gate");
  bad([](auto& p) { p.accel_lowpass_cutoff = -5.0; }, "accel_lowpass_cutoff");
  bad([](auto& p) { p.yaw_noise_std = 0.0; }, "yaw_noise_std");
  bad([](auto& p) { p.mag_norm_gate = -0.1; }, "mag_norm_gate");
  bad([](auto& p) { p.mag_dip_gate = 4.0; }, "mag_dip_gate");
  bad([](auto& p) { p.mag_reference_samples = 0; }, "mag_reference_samples");
  bad([](auto& p) { p.mag_declination = kNaN; }, "mag_declination");
  bad([](auto& p) { p.bias_learning_accel_limit = 0.0; }, "bias_learning_accel_limit");
  bad([](auto& p) { p.bias_learning_gyro_limit = 0.0; }, "bias_learning_gyro_limit");
  bad([](auto& p) { p.accel_bias_limit = 0.0; }, "accel_bias_limit");
  bad([](auto& p) { p.initial_tilt_std = 0.0; }, "initial_tilt_std");
  bad([](auto& p) { p.initial_yaw_std = 0.0; }, "initial_yaw_std");
  bad([](auto& p) { p.initial_velocity_std = 0.0; }, "initial_velocity_std");
  bad([](auto& p) { p.initial_position_std = 0.0; }, "initial_position_std");
  bad([](auto& p) { p.initial_gyro_bias_std = 0.0; }, "initial_gyro_bias_std");
  bad([](auto& p) { p.initial_accel_bias_std = 0.0; }, "initial_accel_bias_std");
  bad([](auto& p) { p.gravity = 0.0; }, "gravity");
}

TEST(BiasAugmentedEkf, BadCallsAreRefused) {
  BiasAugmentedEkf ekf{BiasAugmentedEkfParams{}};
  EXPECT_INVALID(ekf.predict(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, kG), 0.0), "dt (0)");
  EXPECT_INVALID(ekf.reset(Eigen::Vector3d(kNaN, 0, 0), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
                 "euler");
  EXPECT_INVALID(ekf.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                           Eigen::Vector3d::Zero(), Eigen::Vector3d(0, kNaN, 0)),
                 "accel_bias");
}

/// Exact IMU of a scripted motion plus constant biases and seeded white noise.
struct SyntheticFlight {
  ScriptedMotion motion;
  Eigen::Vector3d gyro_bias{0.004, -0.003, 0.002};
  Eigen::Vector3d accel_bias{0.15, -0.12, 0.10};
  double dt = 0.005;              // 200 Hz IMU
  double gyro_noise = 2e-3;       // per sample [rad/s]
  double accel_noise = 0.05;      // per sample [m/s^2]
  double aid_velocity_noise = 0.03, aid_position_noise = 0.03;
  int aid_every = 20;             // 10 Hz aiding
  std::mt19937 rng{12345};
  std::normal_distribution<double> unit{0.0, 1.0};

  SyntheticFlight() {
    // gentle manoeuvres: +-10 / 8 deg of roll / pitch and a full yaw turn per ~60 s,
    // on a 2 m circle at 0.3 rad/s
    motion.amplitude = Eigen::Vector3d(10 * kDeg, 8 * kDeg, 0.3);
    motion.frequency = Eigen::Vector3d(0.5, 0.7, 0.2);
    motion.yaw_rate = 0.1;
    motion.radius = 2.0;
    motion.circle_rate = 0.3;
  }
  Eigen::Vector3d noise(double std) { return std * Eigen::Vector3d(unit(rng), unit(rng), unit(rng)); }
  /// The rate at the middle of the interval ending at t (what a real IMU's mean rate is, to O(dt^2)).
  Eigen::Vector3d gyro(double t) { return motion.body_rates(t - 0.5 * dt) + gyro_bias + noise(gyro_noise); }
  Eigen::Vector3d accel(double t) {
    const double s = t - 0.5 * dt;
    const Eigen::Matrix3d r = rotation_matrix(motion.euler(s));
    return r.transpose() * (motion.acceleration(s) + Eigen::Vector3d(0, 0, kG)) + accel_bias + noise(accel_noise);
  }
};

double wrap(double a) { return std::remainder(a, 2.0 * kPi); }

TEST(BiasAugmentedEkf, RecoversConstantAccelerometerBiasesThatTheThesisEkfCannot) {
  SyntheticFlight flight;
  BiasAugmentedEkfParams params;
  params.gyro_noise_density = flight.gyro_noise * std::sqrt(flight.dt);
  params.accel_noise_density = flight.accel_noise * std::sqrt(flight.dt);
  params.velocity_noise_std = flight.aid_velocity_noise;
  params.position_noise_std = flight.aid_position_noise;
  params.initial_gyro_bias_std = 0.01;
  params.initial_yaw_std = 0.1;
  BiasAugmentedEkf ekf(params);

  AttitudeEkfParams thesis_params;  // eq 6.15 with the same gyro noise; level start
  thesis_params.gyro_noise_density = params.gyro_noise_density;
  thesis_params.use_magnetometer = false;
  AttitudeEkf thesis(thesis_params);

  // Start from the level truth +- a wrong (zero) bias: roll/pitch from the first
  // accelerometer sample carry the bias as a tilt error, as on a real vehicle.
  const Eigen::Vector3d f0 = flight.accel(0.0);
  Eigen::Vector3d euler0 = euler_from_gravity(f0);
  euler0.z() = flight.motion.euler(0.0).z() + 0.05;
  ekf.reset(euler0, flight.motion.velocity(0.0), flight.motion.position(0.0));
  ekf.couple_tilt_to_accel_bias();
  thesis.reset(euler0);

  const int steps = static_cast<int>(240.0 / flight.dt);
  double ext_sq = 0.0, thesis_sq = 0.0;
  Eigen::Vector2d thesis_mean = Eigen::Vector2d::Zero();
  int scored = 0;
  for (int k = 1; k <= steps; ++k) {
    const double t = k * flight.dt;
    const Eigen::Vector3d w = flight.gyro(t), f = flight.accel(t);
    ekf.predict(w, f, flight.dt);
    thesis.predict(w, flight.dt);
    thesis.update_accelerometer(f);
    if (k % flight.aid_every == 0) {
      ekf.update_velocity(flight.motion.velocity(t) + flight.noise(flight.aid_velocity_noise));
      ekf.update_position(flight.motion.position(t) + flight.noise(flight.aid_position_noise));
    }
    if (t > 120.0) {  // second half: converged
      const Eigen::Vector3d truth = flight.motion.euler(t);
      const Eigen::Vector3d e_ext = ekf.euler() - truth, e_thesis = thesis.euler() - truth;
      ext_sq += e_ext.head<2>().squaredNorm();
      thesis_sq += e_thesis.head<2>().squaredNorm();
      thesis_mean += e_thesis.head<2>();
      ++scored;
    }
  }
  const double ext_rms = std::sqrt(ext_sq / (2 * scored)), thesis_rms = std::sqrt(thesis_sq / (2 * scored));
  thesis_mean /= scored;
  const Eigen::Vector3d b = ekf.accel_bias(), b_true = flight.accel_bias;
  std::cout << "accel bias estimate " << b.transpose() << " (true " << b_true.transpose() << "), gyro bias "
            << ekf.gyro_bias().transpose() << "; roll/pitch RMS error extended " << ext_rms / kDeg
            << " deg, thesis " << thesis_rms / kDeg << " deg (mean " << thesis_mean.transpose() / kDeg
            << " deg)\n";
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b(i), b_true(i), 0.1 * std::abs(b_true(i))) << "axis " << i;
    EXPECT_NEAR(ekf.gyro_bias()(i), flight.gyro_bias(i), 2e-4) << "axis " << i;
  }
  // The thesis EKF reads the bias as gravity: a roll error of b_y / g and a pitch error
  // of -b_x / g (f = g [-s_theta, s_phi c_theta, ...] + b), which no tuning removes.
  EXPECT_NEAR(thesis_mean(0), b_true.y() / kG, 0.25 * std::abs(b_true.y() / kG));
  EXPECT_NEAR(thesis_mean(1), -b_true.x() / kG, 0.25 * std::abs(b_true.x() / kG));
  EXPECT_LT(ext_rms, 0.2 * thesis_rms);
  EXPECT_EQ(ekf.position_updates_rejected() + ekf.velocity_updates_rejected(), 0u);
  EXPECT_TRUE(ekf.aided());
  EXPECT_EQ(ekf.accel_bias_limited(), 0u);
}

TEST(BiasAugmentedEkf, AtAConstantAttitudeAidingCannotTellTiltFromHorizontalBias) {
  // Hovering level and still with a horizontal bias: the start's tilt, read from the
  // accelerometer, is off by b / g. Velocity and position aiding at a constant attitude
  // see only the sum, so the estimate keeps the prior's split (bias ~ 0, tilt off by b/g),
  // while the vertical bias is observed. With the coupled P0 nothing is "learnt" wrongly.
  const Eigen::Vector3d bias(0.15, -0.12, 0.10);
  const Eigen::Vector3d f_true(0.0, 0.0, kG);
  BiasAugmentedEkfParams params;
  params.accel_noise_density = 0.01;
  params.velocity_noise_std = params.position_noise_std = 0.02;
  BiasAugmentedEkf ekf(params);
  const Eigen::Vector3d euler0 = euler_from_gravity(f_true + bias);
  ekf.reset(euler0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  ekf.couple_tilt_to_accel_bias();
  for (int k = 1; k <= 6000; ++k) {  // 30 s at 200 Hz
    ekf.predict(Eigen::Vector3d::Zero(), f_true + bias, 0.005);
    if (k % 20 == 0) {
      ekf.update_velocity(Eigen::Vector3d::Zero());
      ekf.update_position(Eigen::Vector3d::Zero());
    }
  }
  EXPECT_NEAR(ekf.accel_bias().z(), bias.z(), 0.01);          // vertical: observed
  EXPECT_LT(ekf.accel_bias().head<2>().norm(), 0.02);          // horizontal: not
  EXPECT_NEAR(ekf.euler().x(), euler0.x(), 0.05 * kDeg);       // the tilt keeps b / g
  EXPECT_NEAR(ekf.euler().y(), euler0.y(), 0.05 * kDeg);
  const double sd = std::sqrt(ekf.covariance()(BiasAugmentedEkf::kAccelBias, BiasAugmentedEkf::kAccelBias));
  EXPECT_GT(sd, 0.9 * params.initial_accel_bias_std);           // and the filter knows it
  // the pair is consistent with the measurement: R' g e_z + b_a = f
  const Eigen::Vector3d predicted = rotation_matrix(ekf.euler()).transpose() * Eigen::Vector3d(0, 0, kG) + ekf.accel_bias();
  EXPECT_LT((predicted - (f_true + bias)).norm(), 0.01);
}

TEST(BiasAugmentedEkf, WithoutAidingTheBiasesAreHeldAndTheTiltComesFromGravity) {
  SyntheticFlight flight;
  flight.motion.radius = 0.0;  // no translation: the gravity reference is right
  BiasAugmentedEkfParams params;
  params.gyro_noise_density = flight.gyro_noise * std::sqrt(flight.dt);
  params.accel_noise_density = flight.accel_noise * std::sqrt(flight.dt);
  params.gravity_noise_std = 0.5;
  BiasAugmentedEkf ekf(params);
  const Eigen::Vector3d held(0.05, -0.02, 0.01);
  Eigen::Vector3d euler0 = flight.motion.euler(0.0);
  euler0.x() += 3 * kDeg;  // a tilt error the gravity reference must remove
  ekf.reset(euler0, Eigen::Vector3d::Zero(), flight.motion.position(0.0), Eigen::Vector3d::Zero(), held);
  const double p_ba0 = ekf.covariance()(BiasAugmentedEkf::kAccelBias, BiasAugmentedEkf::kAccelBias);
  double worst_tilt_late = 0.0;
  for (int k = 1; k <= static_cast<int>(120.0 / flight.dt); ++k) {
    const double t = k * flight.dt;
    ekf.predict(flight.gyro(t), flight.accel(t), flight.dt);
    if (t > 60.0) {
      const Eigen::Vector3d e = ekf.euler() - flight.motion.euler(t);
      worst_tilt_late = std::max(worst_tilt_late, std::max(std::abs(e.x()), std::abs(e.y())));
    }
  }
  EXPECT_FALSE(ekf.aided());
  EXPECT_FALSE(ekf.accel_bias_learning());
  // held: exactly the start value, variance unchanged
  EXPECT_EQ(ekf.accel_bias(), held);
  EXPECT_DOUBLE_EQ(ekf.covariance()(BiasAugmentedEkf::kAccelBias, BiasAugmentedEkf::kAccelBias), p_ba0);
  // the tilt is the thesis EKF's: good to the uncorrected part of the bias, (b - held) / g
  const double expected = (flight.accel_bias - held).head<2>().cwiseAbs().maxCoeff() / kG;
  std::cout << "unaided: worst late tilt error " << worst_tilt_late / kDeg << " deg (bias residual "
            << expected / kDeg << " deg)\n";
  EXPECT_LT(worst_tilt_late, expected + 1.0 * kDeg);
  EXPECT_GT(ekf.gravity_updates_used(), 0u);
  // velocity and position stay bounded by the fake position
  EXPECT_LT(ekf.velocity().norm(), 5.0);
  EXPECT_LT((ekf.position() - flight.motion.position(0.0)).norm(), 50.0);
  EXPECT_TRUE(ekf.covariance().allFinite());
  const Eigen::SelfAdjointEigenSolver<BiasAugmentedEkf::Matrix15> eig(ekf.covariance());
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  EXPECT_EQ(ekf.unaided_steps(), static_cast<std::uint64_t>(120.0 / flight.dt));
}

TEST(BiasAugmentedEkf, AidingLostAfterTheTimeoutAndRegained) {
  BiasAugmentedEkfParams params;
  params.aiding_timeout = 0.5;
  BiasAugmentedEkf ekf(params);
  ekf.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const Eigen::Vector3d w = Eigen::Vector3d::Zero(), f(0, 0, kG);
  EXPECT_FALSE(ekf.aided());
  ekf.predict(w, f, 0.01);
  EXPECT_EQ(ekf.update_velocity(Eigen::Vector3d::Zero()), 3);
  EXPECT_TRUE(ekf.aided());
  for (int k = 0; k < 49; ++k) ekf.predict(w, f, 0.01);
  EXPECT_TRUE(ekf.aided());
  ekf.predict(w, f, 0.011);
  EXPECT_FALSE(ekf.aided());
  // a partial measurement (NaN axes are not measured) counts as aiding
  EXPECT_EQ(ekf.update_position(Eigen::Vector3d(kNaN, kNaN, 0.0)), 1);
  EXPECT_TRUE(ekf.aided());
}

TEST(BiasAugmentedEkf, VelocityOutliersAreGated) {
  BiasAugmentedEkfParams params;
  params.velocity_gate = 3.0;
  BiasAugmentedEkf ekf(params);
  ekf.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const Eigen::Vector3d w = Eigen::Vector3d::Zero(), f(0, 0, kG);
  for (int k = 0; k < 200; ++k) {
    ekf.predict(w, f, 0.005);
    if (k % 20 == 0) ekf.update_velocity(Eigen::Vector3d::Zero());
  }
  const Eigen::Vector3d before = ekf.velocity();
  EXPECT_EQ(ekf.update_velocity(Eigen::Vector3d(50.0, 0.0, 0.0)), 2);  // x rejected
  EXPECT_EQ(ekf.velocity_updates_rejected(), 1u);
  EXPECT_NEAR(ekf.velocity().x(), before.x(), 1e-9);
}

TEST(BiasAugmentedEkf, TransitionMatrixBlocks) {
  // The blocks of F = I + A dt against the error dynamics they stand for.
  const Eigen::Vector3d euler(0.2, -0.15, 0.7), w(0.3, -0.2, 0.1), f(0.5, -0.4, 9.6);
  const double dt = 1e-3;
  const BiasAugmentedEkf::Matrix15 fm =
      BiasAugmentedEkf::transition_matrix(rotation_matrix(euler), f - Eigen::Vector3d(0.1, 0.0, 0.05), dt);
  const Eigen::Matrix3d f_v_ba = fm.block<3, 3>(BiasAugmentedEkf::kVelocity, BiasAugmentedEkf::kAccelBias);
  EXPECT_TRUE(f_v_ba.isApprox(-dt * rotation_matrix(euler)));
  // dv+ / dtheta = -[R u_f]x dt: a small world rotation of the attitude turns the
  // specific force in the world by dtheta x (R u_f).
  const Eigen::Vector3d dtheta(1e-6, -2e-6, 3e-6);
  const Eigen::Vector3d a0 = rotation_matrix(euler) * (f - Eigen::Vector3d(0.1, 0.0, 0.05));
  const Eigen::Matrix3d r_pert = Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()).toRotationMatrix();
  const Eigen::Vector3d a1 = r_pert * a0;
  const Eigen::Vector3d predicted = fm.block<3, 3>(BiasAugmentedEkf::kVelocity, BiasAugmentedEkf::kAttitude) * dtheta;
  EXPECT_LT((dt * (a1 - a0) - predicted).norm(), 1e-12);
  const Eigen::Matrix3d f_p_v = fm.block<3, 3>(BiasAugmentedEkf::kPosition, BiasAugmentedEkf::kVelocity);
  EXPECT_TRUE(f_p_v.isApprox(dt * Eigen::Matrix3d::Identity()));
}

}  // namespace
}  // namespace quadrobust
