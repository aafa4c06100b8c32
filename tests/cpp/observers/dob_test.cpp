// Disturbance observers on ideal plants without noise: constant disturbances are
// estimated with zero steady-state error, sinusoids with the gain and phase the
// Q filter's discrete response predicts.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "expect_invalid.hpp"
#include "quadrobust/observers/acceleration_dob.hpp"
#include "quadrobust/observers/velocity_dob.hpp"

namespace quadrobust {
namespace {

QFilterParams thesis_bank() {
  QFilterParams q;
  q.kind = QFilterKind::thesis;
  q.cutoff = 10.0;
  q.fundamental = 15.0;
  q.n_bandpass = 5;
  q.bandwidth = 20.0;
  return q;
}

TEST(AccelerationDob, ConstantDisturbanceInClosedLoopHasZeroSteadyStateError) {
  // Double integrator x'' = mu + d, integrated exactly with mu held over each step;
  // PD control with the estimate fed back: mu = -kp x - kd v - D_hat.
  const double dt = 1e-3, kp = 16.0, kd = 8.0;
  const Eigen::Vector3d d(0.7, -1.2, 0.4);
  AccelerationDob dob(thesis_bank(), dt);
  Eigen::Vector3d x = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  Eigen::Vector3d mu_prev = Eigen::Vector3d::Zero();
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector3d a_meas = mu_prev + d;  // what an ideal accelerometer reads now
    const Eigen::Vector3d d_hat = dob.update(a_meas, mu_prev);
    const Eigen::Vector3d mu = -kp * x - kd * v - d_hat;
    x += v * dt + 0.5 * (mu + d) * dt * dt;
    v += (mu + d) * dt;
    mu_prev = mu;
  }
  EXPECT_LT((dob.estimate() - d).norm(), 1e-9);
  EXPECT_LT(x.norm(), 1e-8);  // the disturbance is fully rejected, not just estimated
}

TEST(AccelerationDob, HarmonicIsEstimatedWithThePredictedGainAndPhase) {
  const double dt = 1e-3, w = 30.0;  // second harmonic of w0 = 15 rad/s
  AccelerationDob dob(thesis_bank(), dt);
  const std::complex<double> q = dob.filter(0).discrete_response(w);
  double max_error = 0.0;
  for (int k = 0; k < 40000; ++k) {
    const double t = k * dt;
    const double d = std::sin(w * t);
    const Eigen::Vector3d mu(0.3 * std::cos(3.0 * t), 0.0, -0.2);  // arbitrary applied command
    const double estimate = dob.update(mu + Eigen::Vector3d(d, d, d), mu)(0);
    if (t > 30.0) {
      const double predicted = std::abs(q) * std::sin(w * t + std::arg(q));
      max_error = std::max(max_error, std::abs(estimate - predicted));
    }
  }
  EXPECT_LT(max_error, 1e-6);
  // and the discrete prediction is the analytic Q within 1 % (far below Nyquist)
  EXPECT_LT(std::abs(q - dob.filter(0).response(w)), 0.01);
}

TEST(VelocityDob, ConstantDisturbanceIsEstimatedFromRatesAlone) {
  // theta'' = U / I + d with a time-varying torque; only the rate is measured.
  const double dt = 1e-3, inertia = 0.11, d = 2.5;
  QFilterParams q = thesis_bank();
  q.fundamental = 2.0 * M_PI * 15.0;
  q.cutoff = 30.0;
  VelocityDob dob(q, Eigen::Vector3d::Constant(inertia), dt);
  double rate = 0.0, u_prev = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double u = 0.05 * std::sin(2.0 * k * dt);
    dob.update(Eigen::Vector3d::Constant(rate), Eigen::Vector3d::Constant(u_prev),
               Eigen::Vector3d::Zero());
    rate += (u / inertia + d) * dt;  // exact for u held over the step
    u_prev = u;
  }
  // The torque keeps changing, so the estimate carries Q's (small) error at 2 rad/s.
  EXPECT_NEAR(dob.estimate()(0), d, 1e-3);
}

TEST(VelocityDob, RejectsNonPositiveInertia) {
  EXPECT_INVALID(VelocityDob(thesis_bank(), Eigen::Vector3d(0.1, 0.0, 0.1), 1e-3),
                 "VelocityDob.nominal_inertia[1]");
}

}  // namespace
}  // namespace quadrobust
