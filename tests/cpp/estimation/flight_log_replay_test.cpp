// replay_flight_log: a synthetic "log" with a jittery IMU clock (4.5-9 ms), PX4-like
// noise and a 2 Hz magnetometer that is clean before take-off and disturbed after it;
// the replay tracks the truth, rejects the disturbed field, initialises itself from the
// first samples, and refuses malformed input.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/estimation/flight_log_replay.hpp"
#include "quadrobust/model/rotations.hpp"
#include "quadrobust/sensors/imu.hpp"
#include "scripted_motion.hpp"

namespace quadrobust {
namespace {

using testing::ScriptedMotion;
using testing::wrap_pi;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

struct SyntheticLog {
  Eigen::VectorXd t, t_mag;
  RowMatrix<3> gyro, accel, mag, truth;
  Eigen::Vector3d bias;
};

/// 60 s; the vehicle rests for the first 5 s, then moves (ScriptedMotion). Gyro is the
/// interval's mean rate (rate at the interval's middle) + bias + noise.
SyntheticLog make_log(std::uint64_t seed) {
  ScriptedMotion motion;
  motion.amplitude = Eigen::Vector3d(0.15, 0.12, 0.3);
  motion.offset = Eigen::Vector3d(0.0, 0.0, 1.2);
  const double rest = 5.0;
  auto at = [&](double s) { return s < rest ? 0.0 : s - rest; };
  ImuParams imu_params;
  imu_params.gyro_noise_density = 1.5e-3;  // PX4 EKF2_GYR_NOISE 0.015 rad/s at 100 Hz
  imu_params.accel_noise_density = 0.35 * 0.1;
  imu_params.gyro_bias = Eigen::Vector3d(-0.0009, 0.0011, -0.001);
  imu_params.gyro_bias_random_walk = 0.0;
  imu_params.accel_bias_random_walk = 0.0;
  Imu imu(imu_params, 4.5e-3, seed);
  std::vector<double> times;
  double t = 0.0;
  for (int k = 0; t < 60.0; ++k) {
    times.push_back(t);
    t += (k % 97 == 50) ? 9.0e-3 : 4.5e-3 + 1e-4 * std::sin(0.37 * k);
  }
  SyntheticLog log;
  const Eigen::Index n = static_cast<Eigen::Index>(times.size());
  log.t = Eigen::Map<Eigen::VectorXd>(times.data(), n);
  log.gyro.resize(n, 3);
  log.accel.resize(n, 3);
  log.truth.resize(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double tk = log.t(k), tm = k == 0 ? tk : 0.5 * (tk + log.t(k - 1));
    // Rest: zero motion, the attitude frozen at the motion's start.
    QuadrotorState s = motion.state(at(tm));
    if (tm < rest) s.body_rates().setZero();
    StateVector d = motion.derivative(at(tm));
    d.segment<3>(3).setZero();
    const ImuMeasurement m = imu.sample(s, d);
    log.gyro.row(k) = m.gyro.transpose();
    log.accel.row(k) = m.accel.transpose();
    log.truth.row(k) = motion.euler(at(tk)).transpose();
  }
  log.bias = imu_params.gyro_bias;
  // Magnetometer at 2 Hz; after take-off the field is 1.5-3x stronger and rotated.
  const int m_count = 119;
  log.t_mag.resize(m_count);
  log.mag.resize(m_count, 3);
  for (int j = 0; j < m_count; ++j) {
    const double tj = 0.3 + 0.5 * j;
    log.t_mag(j) = tj;
    const Eigen::Vector3d field = rotation_matrix(motion.euler(at(tj))).transpose() * imu_params.magnetic_field;
    const double gain = 1.5 + 0.75 * (1.0 + std::sin(0.9 * j));
    log.mag.row(j) = (tj < rest ? field : Eigen::Vector3d(gain * (rotation_matrix(Eigen::Vector3d(0, 0, 0.5 * j)) * field)))
                         .transpose();
  }
  return log;
}

TEST(FlightLogReplay, TracksTheTruthAndRejectsTheDisturbedField) {
  const SyntheticLog log = make_log(3);
  CascadeEstimatorParams params;
  params.ekf.gyro_noise_density = 1.5e-3;
  params.ekf.gyro_bias_random_walk = 1e-4;
  params.ekf.accel_noise_std = 0.5;
  params.ekf.yaw_noise_std = 0.05;
  params.ekf.mag_reference_samples = 3;
  params.rate.measurement_noise_std = 1.5e-3 / std::sqrt(4.5e-3);
  // The start bias is the mean of 1000 rest samples: 0.022 / sqrt(1000) = 7e-4 rad/s.
  params.ekf.initial_bias_std = 1e-3;
  // Initial state from the rest period, as flight_data.replay does.
  const Eigen::Index rest_samples = 1000;
  const Eigen::Vector3d mean_accel = log.accel.topRows(rest_samples).colwise().mean().transpose();
  const Eigen::Vector3d mean_gyro = log.gyro.topRows(rest_samples).colwise().mean().transpose();
  Eigen::Vector3d euler0 = euler_from_gravity(mean_accel);
  euler0.z() = heading_from_magnetometer(log.mag.row(0).transpose(), euler0.x(), euler0.y());
  const FlightLogReplayResult r =
      replay_flight_log(params, log.t, log.gyro, log.accel, log.t_mag, log.mag, euler0, mean_gyro);
  ASSERT_EQ(r.euler.rows(), log.t.size());
  double sq = 0, worst = 0;
  int count = 0;
  for (Eigen::Index k = 0; k < log.t.size(); ++k) {
    if (log.t(k) < 5.0) continue;
    for (int i = 0; i < 2; ++i) {
      const double e = r.euler(k, i) - log.truth(k, i);
      sq += e * e;
      worst = std::max(worst, std::abs(e));
      ++count;
    }
  }
  double yaw_worst = 0;
  for (Eigen::Index k = 0; k < log.t.size(); ++k) {
    yaw_worst = std::max(yaw_worst, std::abs(wrap_pi(r.euler(k, 2) - log.truth(k, 2))));
  }
  const Eigen::Vector3d bias_error = r.gyro_bias.bottomRows<1>().transpose() - log.bias;
  int used = 0, rejected = 0;
  for (Eigen::Index j = 0; j < r.mag_used.size(); ++j) (r.mag_used(j) == 1 ? used : rejected) += 1;
  std::cout << "[ figures  ] synthetic log (" << log.t.size() << " samples, dt 4.5-9 ms): roll/pitch RMS "
            << std::sqrt(sq / count) / kDeg << " deg, max " << worst / kDeg << " deg; yaw max error "
            << yaw_worst / kDeg << " deg; final bias error " << bias_error.transpose() << " rad/s; mag used "
            << used << ", rejected " << rejected << "\n";
  EXPECT_LT(std::sqrt(sq / count), 0.3 * kDeg);
  EXPECT_LT(worst, 1.0 * kDeg);
  // Bias: the start is the rest mean, std sigma0 = 0.022 / sqrt(1000) = 7e-4 rad/s per
  // axis. x and y are then learnt through the tilt (seeds 3-8: <= 6.2e-4); z is nearly
  // unobservable once the mag is rejected and keeps its start error (seeds 3-8: up to
  // 1.3e-3), so it is held to 3 sigma0.
  EXPECT_LT(bias_error.head<2>().cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(std::abs(bias_error.z()), 3 * 7e-4);
  // Every disturbed sample (after 5 s) is rejected: the field is >= 1.5x the reference.
  for (Eigen::Index j = 0; j < log.t_mag.size(); ++j) {
    if (log.t_mag(j) > 5.0) {
      EXPECT_EQ(r.mag_used(j), 0) << "mag sample " << j;
    }
  }
  EXPECT_EQ(used, 10);
  EXPECT_EQ(r.mag_updates_used, 10u);
  EXPECT_EQ(r.mag_updates_rejected, 109u);
  // Yaw from the gyro for 55 s: at most the 3 sigma0 z-bias error times 55 s (6.6 deg;
  // seeds 3-8: 0.6-5.3 deg). Fusing the disturbed field would turn it by up to 0.5 j rad.
  EXPECT_LT(yaw_worst, 3 * 7e-4 * 55.0 + 1.0 * kDeg);
  EXPECT_NEAR(r.mag_norm_reference, 0.5, 0.01);
  EXPECT_TRUE(r.initial_euler.isApprox(euler0));
  EXPECT_GT(r.ekf_covariance_diagonal.minCoeff(), 0.0);
  EXPECT_GT(r.rate_covariance_diagonal.minCoeff(), 0.0);
}

TEST(FlightLogReplay, InitialisesFromTheFirstSamplesWhenNoStartIsGiven) {
  const SyntheticLog log = make_log(4);
  CascadeEstimatorParams params;
  const FlightLogReplayResult r = replay_flight_log(params, log.t, log.gyro, log.accel, log.t_mag, log.mag);
  const Eigen::Vector3d expected_tilt = euler_from_gravity(log.accel.row(0).transpose());
  EXPECT_NEAR(r.initial_euler.x(), expected_tilt.x(), 1e-12);
  EXPECT_NEAR(r.initial_euler.y(), expected_tilt.y(), 1e-12);
  EXPECT_NEAR(r.initial_euler.z(),
              heading_from_magnetometer(log.mag.row(0).transpose(), expected_tilt.x(), expected_tilt.y()), 1e-12);
  EXPECT_TRUE(r.initial_gyro_bias.isZero());
  // No magnetometer at all: yaw starts at 0 and mag_used is empty.
  const FlightLogReplayResult no_mag = replay_flight_log(params, log.t, log.gyro, log.accel, Eigen::VectorXd(0),
                                                         RowMatrix<3>(0, 3));
  EXPECT_EQ(no_mag.initial_euler.z(), 0.0);
  EXPECT_EQ(no_mag.mag_used.size(), 0);
}

TEST(FlightLogReplay, MalformedInputRaises) {
  const SyntheticLog log = make_log(5);
  CascadeEstimatorParams params;
  Eigen::VectorXd t = log.t;
  t(10) = t(9);
  EXPECT_INVALID(replay_flight_log(params, t, log.gyro, log.accel, log.t_mag, log.mag),
                 "t must be strictly increasing (t[10]");
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro.topRows(100), log.accel, log.t_mag, log.mag),
                 "gyro has 100 rows");
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro, log.accel.topRows(5), log.t_mag, log.mag),
                 "accel has 5 rows");
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro, log.accel, log.t_mag.head(3), log.mag),
                 "mag has 119 rows; t_mag has 3");
  EXPECT_INVALID(replay_flight_log(params, log.t.head(1), log.gyro.topRows(1), log.accel.topRows(1), log.t_mag,
                                   log.mag),
                 "at least 2");
  RowMatrix<3> bad = log.accel;
  bad(7, 1) = std::nan("");
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro, bad, log.t_mag, log.mag), "accel row 7");
  params.rate.steady_state_gain = true;
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro, log.accel, log.t_mag, log.mag), "steady_state_gain");
  params = CascadeEstimatorParams{};
  params.ekf.yaw_noise_std = 0.0;
  EXPECT_INVALID(replay_flight_log(params, log.t, log.gyro, log.accel, log.t_mag, log.mag),
                 "AttitudeEkfParams.yaw_noise_std");
}

}  // namespace
}  // namespace quadrobust
