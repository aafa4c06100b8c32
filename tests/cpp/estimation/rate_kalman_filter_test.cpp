// Rate / angular-acceleration KF (eq 6.19-6.20): params checks, the stationary gain,
// exact tracking of a constant angular acceleration with a varying dt, and the angular
// acceleration error against numerically differentiating the gyro.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iostream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/estimation/rate_kalman_filter.hpp"
#include "quadrobust/sensors/imu.hpp"
#include "scripted_motion.hpp"

namespace quadrobust {
namespace {

using testing::ScriptedMotion;

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(RateKalmanFilterParams, EveryBadFieldIsNamed) {
  EXPECT_NO_THROW(RateKalmanFilterParams{}.validate());
  auto bad = [](auto mutate, const char* needle) {
    RateKalmanFilterParams p;
    mutate(p);
    EXPECT_INVALID(p.validate(), needle);
    EXPECT_INVALID(RateKalmanFilter(p, 1e-3), needle);
  };
  bad([](auto& p) { p.jerk_noise_density = 0.0; }, "RateKalmanFilterParams.jerk_noise_density (0)");
  bad([](auto& p) { p.jerk_noise_density = kNaN; }, "RateKalmanFilterParams.jerk_noise_density");
  bad([](auto& p) { p.measurement_noise_std = -1e-3; }, "RateKalmanFilterParams.measurement_noise_std");
  bad([](auto& p) { p.initial_rate_std = 0.0; }, "RateKalmanFilterParams.initial_rate_std");
  bad([](auto& p) { p.initial_acceleration_std = 0.0; }, "RateKalmanFilterParams.initial_acceleration_std");
  EXPECT_INVALID(RateKalmanFilter(RateKalmanFilterParams{}, 0.0), "RateKalmanFilter.dt (0)");
  RateKalmanFilter kf(RateKalmanFilterParams{}, 1e-3);
  EXPECT_INVALID(kf.update(Eigen::Vector3d::Zero(), -1e-3), "dt");
}

TEST(RateKalmanFilter, RecursionConvergesToTheStationaryGain) {
  RateKalmanFilterParams params;
  RateKalmanFilter kf(params, 1e-3);
  for (int k = 0; k < 20000; ++k) kf.update(Eigen::Vector3d::Zero());
  std::cout << "[ figures  ] stationary gain [K_Omega, K_alpha] = " << kf.steady_state_gain().transpose()
            << "; natural frequency " << kf.natural_frequency() << " rad/s\n";
  EXPECT_TRUE(kf.gain().isApprox(kf.steady_state_gain(), 1e-9));
  // Continuous-limit loop: K_Omega ~ sqrt(2) w_n dt, K_alpha ~ w_n^2 dt for w_n dt << 1.
  const double wn = kf.natural_frequency(), dt = 1e-3;
  EXPECT_NEAR(kf.steady_state_gain()(0), std::sqrt(2.0) * wn * dt, 0.15 * std::sqrt(2.0) * wn * dt);
  EXPECT_NEAR(kf.steady_state_gain()(1), wn * wn * dt, 0.15 * wn * wn * dt);
  // The three axes share one covariance.
  const auto d = kf.covariance_diagonal();
  EXPECT_EQ(d(0), d(2));
  EXPECT_EQ(d(3), d(5));

  // Steady-state mode gives the same estimates as the converged recursion.
  params.steady_state_gain = true;
  RateKalmanFilter fixed(params, 1e-3);
  EXPECT_TRUE(fixed.covariance_diagonal().isApprox(kf.covariance_diagonal(), 1e-9));
  kf.reset();
  for (int k = 0; k < 20000; ++k) kf.update(Eigen::Vector3d::Zero());  // converged again
  for (int k = 0; k < 1000; ++k) {
    const Eigen::Vector3d z(std::sin(0.01 * k), 0.5 * std::cos(0.02 * k), 0.1);
    kf.update(z);
    fixed.update(z);
  }
  EXPECT_TRUE(kf.acceleration().isApprox(fixed.acceleration(), 1e-8));
  EXPECT_INVALID(fixed.update(Eigen::Vector3d::Zero(), 2e-3), "steady_state_gain");
}

TEST(RateKalmanFilter, TracksAConstantAccelerationExactlyWithVaryingDt) {
  // Omega = alpha0 t is in the model (zero jerk): without noise the estimate converges to
  // alpha0 whatever the sample intervals.
  RateKalmanFilter kf(RateKalmanFilterParams{}, 4.5e-3);
  const Eigen::Vector3d alpha0(2.0, -3.0, 0.5);
  double t = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const double dt = (k % 7 == 3) ? 9.0e-3 : 4.5e-3 + 1e-4 * std::sin(0.3 * k);
    t += dt;
    kf.update(alpha0 * t, dt);
  }
  std::cout << "[ figures  ] constant alpha, varying dt: alpha error " << (kf.acceleration() - alpha0).norm()
            << " rad/s^2, rate error " << (kf.rate() - alpha0 * t).norm() << " rad/s\n";
  EXPECT_LT((kf.acceleration() - alpha0).norm(), 1e-6);
  EXPECT_LT((kf.rate() - alpha0 * t).norm(), 1e-8);
}

TEST(RateKalmanFilter, AngularAccelerationBeatsDifferentiatingTheGyro) {
  // A brisk motion (2 Hz, +-11 deg: angular accelerations up to ~35 rad/s^2), the
  // simulator's gyro noise at 1 kHz, bias removed (this tests the KF alone).
  ScriptedMotion motion;
  motion.amplitude = Eigen::Vector3d(0.2, 0.15, 0.1);
  motion.frequency = Eigen::Vector3d(2 * kPi * 2.0, 2 * kPi * 1.5, 2 * kPi * 1.0);
  const double dt = 1e-3;
  Imu imu(ImuParams{}, dt, 5);
  RateKalmanFilter kf(RateKalmanFilterParams{}, dt);
  kf.reset(motion.body_rates(0.0), motion.body_acceleration(0.0));
  Eigen::Vector3d previous = motion.body_rates(0.0);
  double kf_sq = 0, diff_sq = 0, truth_sq = 0;
  int count = 0;
  for (int k = 1; k <= 20000; ++k) {
    const double t = k * dt;
    const Eigen::Vector3d z = imu.sample(motion.state(t), motion.derivative(t)).gyro - imu.gyro_bias();
    kf.update(z);
    const Eigen::Vector3d difference = (z - previous) / dt;  // backward difference
    previous = z;
    if (t < 1.0) continue;
    kf_sq += (kf.acceleration() - motion.body_acceleration(t)).squaredNorm();
    // The backward difference is centred half a sample back: score it there.
    diff_sq += (difference - motion.body_acceleration(t - 0.5 * dt)).squaredNorm();
    truth_sq += motion.body_acceleration(t).squaredNorm();
    ++count;
  }
  const double kf_rms = std::sqrt(kf_sq / (3 * count)), diff_rms = std::sqrt(diff_sq / (3 * count));
  // What the KF's error should be: in steady state alpha_hat / alpha is the low-pass
  // w_n^2 / (s^2 + sqrt(2) w_n s + w_n^2), so a sinusoidal alpha of amplitude A w^2 at w
  // leaves |1 - H(jw)| A w^2 of lag error (plus the alpha noise, ~0.3 rad/s^2).
  const double wn = kf.natural_frequency();
  double lag_sq = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double w = motion.frequency(i);
    const std::complex<double> h = wn * wn / std::complex<double>(wn * wn - w * w, std::sqrt(2.0) * wn * w);
    const double amplitude = std::abs(1.0 - h) * motion.amplitude(i) * w * w;
    lag_sq += 0.5 * amplitude * amplitude;
  }
  const double predicted = std::sqrt(lag_sq / 3.0 + 0.3 * 0.3);
  std::cout << "[ figures  ] angular acceleration RMS error: KF " << kf_rms << " rad/s^2 (lag + noise model "
            << predicted << "), backward difference " << diff_rms << " rad/s^2 (" << diff_rms / kf_rms
            << "x worse); signal RMS " << std::sqrt(truth_sq / (3 * count)) << " rad/s^2\n";
  EXPECT_LT(kf_rms, 0.5 * diff_rms);
  // The KF's error is what its bandwidth implies, not more.
  EXPECT_LT(kf_rms, 1.3 * predicted);
}

TEST(RateKalmanFilterParams, StdsNeedARepresentableVariance) {
  const std::vector<std::pair<std::string, double RateKalmanFilterParams::*>> stds = {
      {"jerk_noise_density", &RateKalmanFilterParams::jerk_noise_density},
      {"measurement_noise_std", &RateKalmanFilterParams::measurement_noise_std},
      {"initial_rate_std", &RateKalmanFilterParams::initial_rate_std},
      {"initial_acceleration_std", &RateKalmanFilterParams::initial_acceleration_std}};
  for (const auto& [name, member] : stds) {
    RateKalmanFilterParams p;
    p.*member = 3.9e-259;  // a fuzzed jerk density that flew with the rate estimate frozen
    EXPECT_INVALID(p.validate(), "RateKalmanFilterParams." + name + " (3.9e-259) must be finite and > 0 with a representable variance");
    EXPECT_INVALID(RateKalmanFilter(p, 1e-3), "RateKalmanFilterParams." + name);
    p.*member = 2e154;
    EXPECT_INVALID(p.validate(), "RateKalmanFilterParams." + name + " (2e+154)");
  }
}

}  // namespace
}  // namespace quadrobust
