// The cascade (section 6.2.1): the Euler accelerations of eq 6.22 with the corrected
// E_dot (against the exact derivative and central differences, O(h^2), and the printed
// eq 6.23 shown wrong), the params checks, and the whole estimator on simulated IMU and
// position data of a known motion: every StateEstimate field against the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "expect_invalid.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"
#include "quadrobust/model/rotations.hpp"
#include "quadrobust/sensors/imu.hpp"
#include "scripted_motion.hpp"

namespace quadrobust {
namespace {

using testing::ScriptedMotion;
using testing::wrap_pi;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

/// E_dot exactly as printed in eq 6.23 (with its typos), times omega.
Eigen::Vector3d printed_e_dot_times(const Eigen::Vector3d& e, const Eigen::Vector3d& ed, const Eigen::Vector3d& w) {
  const double f = e.x(), t = e.y(), fd = ed.x(), td = ed.y();
  const double sec2 = 1.0 / (std::cos(t) * std::cos(t));
  Eigen::Matrix3d m;
  m << 0, fd * std::cos(f) * std::tan(t) + std::sin(f) * td * sec2, fd * std::sin(f) * std::tan(t) + std::cos(f) * td * sec2,
      0, fd * std::sin(f), fd * std::cos(f),
      0, (fd * std::cos(f) * std::tan(t) + std::sin(f) * td * std::sin(t)) * sec2,
      (fd * std::sin(f) * std::cos(t) + std::cos(f) * td * std::sin(t)) * sec2;
  return m * w;
}

TEST(EulerAccelerations, MatchTheExactDerivativeAndCentralDifferences) {
  ScriptedMotion motion;
  motion.amplitude = Eigen::Vector3d(0.6, 0.5, 0.8);  // large angles: T_dot matters
  motion.frequency = Eigen::Vector3d(1.7, 2.3, 1.1);
  double exact_err = 0, printed_err = 0, scale = 0;
  double fd_err[3] = {0, 0, 0};
  const double hs[3] = {1e-2, 5e-3, 2.5e-3};
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.05 * i;
    const EulerTrig trig(motion.euler(t));
    const Eigen::Vector3d lambda = trig.euler_accelerations(motion.body_rates(t), motion.body_acceleration(t));
    exact_err = std::max(exact_err, (lambda - motion.euler_acceleration(t)).cwiseAbs().maxCoeff());
    scale = std::max(scale, motion.euler_acceleration(t).cwiseAbs().maxCoeff());
    // Central differences of T(Theta(t)) omega(t).
    auto euler_rate = [&](double s) { return EulerTrig(motion.euler(s)).euler_rates(motion.body_rates(s)); };
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d numeric = (euler_rate(t + hs[j]) - euler_rate(t - hs[j])) / (2 * hs[j]);
      fd_err[j] = std::max(fd_err[j], (lambda - numeric).cwiseAbs().maxCoeff());
    }
    const Eigen::Vector3d printed = euler_rate_matrix(motion.euler(t)) * motion.body_acceleration(t) +
                                    printed_e_dot_times(motion.euler(t), motion.euler_rate(t), motion.body_rates(t));
    printed_err = std::max(printed_err, (printed - motion.euler_acceleration(t)).cwiseAbs().maxCoeff());
  }
  std::cout << "[ figures  ] T alpha + T_dot omega vs exact Theta'': max error " << exact_err << " (signal "
            << scale << " rad/s^2); central differences h = 10/5/2.5 ms: " << fd_err[0] << " / " << fd_err[1]
            << " / " << fd_err[2] << " (ratios " << fd_err[0] / fd_err[1] << ", " << fd_err[1] / fd_err[2]
            << "); eq 6.23 as printed: " << printed_err << " rad/s^2\n";
  EXPECT_LT(exact_err, 1e-12 * scale);
  EXPECT_NEAR(fd_err[0] / fd_err[1], 4.0, 0.2);  // O(h^2)
  EXPECT_NEAR(fd_err[1] / fd_err[2], 4.0, 0.2);
  EXPECT_GT(printed_err, 0.1 * scale);  // the typos are not harmless
}

TEST(CascadeEstimatorParams, BadFieldsAreNamed) {
  EXPECT_NO_THROW(CascadeEstimatorParams{}.validate());
  CascadeEstimatorParams p;
  p.ekf.accel_noise_std = 0.0;
  EXPECT_INVALID(p.validate(), "AttitudeEkfParams.accel_noise_std (0)");
  EXPECT_INVALID(CascadeEstimator(p, 1e-3), "AttitudeEkfParams.accel_noise_std");
  p = CascadeEstimatorParams{};
  p.rate.measurement_noise_std = -1.0;
  EXPECT_INVALID(p.validate(), "RateKalmanFilterParams.measurement_noise_std (-1)");
  p = CascadeEstimatorParams{};
  p.observer_bandwidth = 0.0;
  EXPECT_INVALID(p.validate(), "CascadeEstimatorParams.observer_bandwidth");
  p = CascadeEstimatorParams{};
  p.gravity = 9.81;
  EXPECT_INVALID(p.validate(), "CascadeEstimatorParams.gravity (9.81) must equal ekf.gravity (9.8)");
  p = CascadeEstimatorParams{};
  EXPECT_INVALID(CascadeEstimator(p, 0.05), "observer_bandwidth * dt < 1");
  EXPECT_INVALID(CascadeEstimator(p, 0.0), "CascadeEstimator.dt");
}

TEST(CascadeEstimator, EstimatesEveryFieldOfAKnownMotion) {
  // Attitude motion of +-10 / +-8 / +-17 deg at 0.4-1.3 rad/s plus a 0.5 m circle at
  // 0.8 rad/s (0.32 m/s^2 centripetal, which the gravity model does not know), the
  // hover preset's IMU (PX4-SITL noise, gyro bias [0.01, -0.008, 0.005] rad/s) and a
  // 1 cm position sensor, 1 kHz. Started 5 deg off with a zero bias; scored after 20 s.
  ScriptedMotion motion;
  motion.radius = 0.5;
  motion.circle_rate = 0.8;
  const double dt = 1e-3;
  ImuParams imu_params;
  imu_params.gyro_bias = Eigen::Vector3d(0.01, -0.008, 0.005);
  imu_params.accel_bias = Eigen::Vector3d(0.05, -0.04, 0.08);
  Imu imu(imu_params, dt, 21);
  GaussianSource position_noise(21, 0xABCD);
  CascadeEstimator est(CascadeEstimatorParams{}, dt);
  est.reset(motion.position(0.0) + Eigen::Vector3d(0.1, -0.1, 0.05), Eigen::Vector3d::Zero(),
            motion.euler(0.0) + Eigen::Vector3d(5, -5, 5) * kDeg);
  double e_angle = 0, e_angle_resid = 0, e_rate = 0, e_euler_rate = 0, e_euler_acc = 0, e_body_acc = 0, e_pos = 0, e_vel = 0,
         e_acc = 0, e_axis = 0;
  double diff_euler_acc = 0;
  Eigen::Vector3d previous_rate = Eigen::Vector3d::Zero();
  int count = 0;
  for (int k = 1; k <= 60000; ++k) {
    const double t = k * dt, tm = t - 0.5 * dt;  // measurements belong to the interval's middle
    const ImuMeasurement m = imu.sample(motion.state(tm), motion.derivative(tm));
    Eigen::Vector3d p_meas = motion.position(tm);
    for (int i = 0; i < 3; ++i) p_meas(i) += 0.01 * position_noise.standard_normal();
    const StateEstimate& e = est.update(m, p_meas);
    // Numerical Euler acceleration from the measured gyro and the estimated angles.
    const Eigen::Vector3d euler_rate_raw = EulerTrig(e.euler).euler_rates(m.gyro - est.gyro_bias());
    const Eigen::Vector3d numeric_acc = (euler_rate_raw - previous_rate) / dt;
    previous_rate = euler_rate_raw;
    if (t < 20.0) continue;
    Eigen::Vector3d da = e.euler - motion.euler(tm);
    da.z() = wrap_pi(da.z());
    e_angle += da.squaredNorm();
    // Less the tilt the accelerometer bias fakes (b_y / g on roll, -b_x / g on pitch).
    const Eigen::Vector3d fake_tilt(imu.accel_bias().y() / imu_params.gravity,
                                    -imu.accel_bias().x() / imu_params.gravity, 0.0);
    e_angle_resid += (da - fake_tilt).squaredNorm();
    e_rate += (e.body_rates - motion.body_rates(tm)).squaredNorm();
    e_euler_rate += (e.euler_rates - motion.euler_rate(tm)).squaredNorm();
    e_euler_acc += (e.euler_accelerations - motion.euler_acceleration(tm)).squaredNorm();
    diff_euler_acc += (numeric_acc - motion.euler_acceleration(tm - 0.5 * dt)).squaredNorm();
    e_body_acc += (est.body_angular_acceleration() - motion.body_acceleration(tm)).squaredNorm();
    e_pos += (e.position - motion.position(tm)).squaredNorm();
    e_vel += (e.velocity - motion.velocity(tm)).squaredNorm();
    e_acc += (e.acceleration - motion.acceleration(tm)).squaredNorm();
    e_axis += (e.thrust_axis - body_z_axis(motion.euler(tm))).squaredNorm();
    ++count;
  }
  auto rms = [&](double s) { return std::sqrt(s / (3.0 * count)); };
  const Eigen::Vector3d bias_error = est.gyro_bias() - imu.gyro_bias();
  std::cout << "[ figures  ] cascade, per-axis RMS after 20 s: angle " << rms(e_angle) / kDeg << " deg ("
            << rms(e_angle_resid) / kDeg << " less the accel-bias tilt), body rate "
            << rms(e_rate) << " rad/s, Euler rate " << rms(e_euler_rate) << " rad/s, Euler acceleration "
            << rms(e_euler_acc) << " rad/s^2 (numerical " << rms(diff_euler_acc) << "), body acceleration "
            << rms(e_body_acc) << " rad/s^2, position " << rms(e_pos) << " m, velocity " << rms(e_vel)
            << " m/s, world acceleration " << rms(e_acc) << " m/s^2, thrust axis " << rms(e_axis)
            << "; final bias error " << bias_error.transpose() << " rad/s\n";
  // Angles: the accel bias (0.05 / -0.04 m/s^2 plus its walk) is indistinguishable from
  // tilt (0.2-0.3 deg each); the 0.32 m/s^2 centripetal acceleration is 1.9 deg of tilt
  // if fully believed, but it turns with the circle and the long correction time
  // constant averages it to a few tenths of a degree. Seeds 21-27: 0.36-0.51 deg in
  // all, 0.32-0.34 less the accel-bias tilt (the circle's share).
  EXPECT_LT(rms(e_angle_resid), 0.4 * kDeg);
  EXPECT_LT(rms(e_angle), 0.8 * kDeg);
  // The same rotating acceleration leaks into the bias: a tilt disturbance of a/g =
  // 0.033 rad turning at 0.8 rad/s is a rate disturbance of 0.026 rad/s, of which the
  // bias states (time constant ~9 s, i.e. (1 / (9 * 0.8))^2 ~ 2 % at 0.8 rad/s) keep
  // ~5e-4..1e-3 rad/s; seeds 21-26 give 0.85-1.25e-3 on y (2.4e-4 without the circle).
  // 2e-3 is 20 % of the preset bias: still learnt, not guessed.
  EXPECT_LT(bias_error.cwiseAbs().maxCoeff(), 2e-3);
  // Rates: gyro noise 5.9e-3 rad/s per sample, filtered by the KF.
  EXPECT_LT(rms(e_rate), 5.9e-3);
  EXPECT_LT(rms(e_euler_rate), 1e-2);
  // Accelerations: far better than differentiating (noise ~8 rad/s^2).
  EXPECT_LT(rms(e_euler_acc), 0.1 * rms(diff_euler_acc));
  EXPECT_LT(rms(e_body_acc), 0.5);
  // Position observer on a 1 cm sensor; world acceleration from R(Theta_hat) f - g e_z
  // carries the accel bias and the tilt error times g.
  EXPECT_LT(rms(e_pos), 0.01);
  EXPECT_LT(rms(e_vel), 0.1);
  EXPECT_LT(rms(e_acc), 0.2);
  EXPECT_LT(rms(e_axis), 0.01);
  EXPECT_EQ(est.update_count(), 60000u);
  EXPECT_GT(est.accel_updates_used(), 59000u);
  EXPECT_EQ(est.mag_updates_used(), 60000u);
  // The reported covariances are those of the filters.
  EXPECT_TRUE(est.ekf_covariance_diagonal().isApprox(est.ekf().covariance_diagonal()));
  EXPECT_TRUE(est.rate_covariance_diagonal().isApprox(est.rate_filter().covariance_diagonal()));
  EXPECT_TRUE((est.ekf_covariance_diagonal().array() > 0).all());
}

TEST(CascadeEstimator, ResetStartsFromTheGivenState) {
  CascadeEstimator est(CascadeEstimatorParams{}, 1e-3);
  est.reset(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.1, -0.2, 3.0),
            Eigen::Vector3d(0.01, 0, 0));
  EXPECT_TRUE(est.estimate().position.isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(est.estimate().euler.isApprox(Eigen::Vector3d(0.1, -0.2, 3.0)));
  EXPECT_TRUE(est.estimate().thrust_axis.isApprox(body_z_axis(Eigen::Vector3d(0.1, -0.2, 3.0))));
  EXPECT_TRUE(est.gyro_bias().isApprox(Eigen::Vector3d(0.01, 0, 0)));
  EXPECT_EQ(est.update_count(), 0u);
  const double a2 = AttitudeEkfParams{}.initial_angle_std * AttitudeEkfParams{}.initial_angle_std;
  EXPECT_DOUBLE_EQ(est.ekf_covariance_diagonal()(0), a2);
}

TEST(CascadeEstimatorParams, SamplingRulesAreTheConstructorsAndNameTheField) {
  CascadeEstimatorParams p;
  EXPECT_NO_THROW(p.validate_sampling(1e-3));
  p.observer_bandwidth = 2000.0;
  EXPECT_NO_THROW(p.validate());  // no dt: nothing to say
  EXPECT_INVALID(p.validate_sampling(1e-3), "CascadeEstimatorParams.observer_bandwidth (2000) must satisfy observer_bandwidth * dt < 1");
  EXPECT_INVALID(CascadeEstimator(p, 1e-3), "CascadeEstimatorParams.observer_bandwidth (2000)");
  p = CascadeEstimatorParams{};
  p.acceleration_aiding_bandwidth = 400.0;
  EXPECT_INVALID(p.validate_sampling(1e-3), "CascadeEstimatorParams.acceleration_aiding_bandwidth (400)");
  EXPECT_INVALID(p.validate_sampling(0.0), "CascadeEstimator.dt (0)");
}

}  // namespace
}  // namespace quadrobust
