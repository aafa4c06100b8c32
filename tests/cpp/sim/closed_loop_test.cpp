// The closed loop as physics: zero steady-state error under a constant disturbance
// with a DOB, the ordering oracle <= classical DOB <= no DOB on the hover preset,
// bounded helix tracking, determinism, divergence reporting, and the metrics.
#include <gtest/gtest.h>

#include <cmath>

#include "expect_invalid.hpp"
#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/metrics.hpp"

namespace quadrobust {
namespace {

/// The hover preset with every noise source and error removed.
Scenario quiet_hover() {
  Scenario s = Scenario::hover();
  s.parameter_error = ParameterError{};
  s.wind = WindParams{};
  s.periodic = PeriodicDisturbance{};
  s.imu.accel_noise_density = s.imu.gyro_noise_density = s.imu.mag_noise_density = 0.0;
  s.imu.accel_bias_random_walk = s.imu.gyro_bias_random_walk = 0.0;
  s.imu.accel_bias.setZero();
  s.imu.gyro_bias.setZero();
  s.imu.yaw_noise_std = 0.0;
  s.position_sensor.noise_std.setZero();
  s.estimator.attitude_noise_std = 0.0;
  s.estimator.attitude_bias.setZero();
  return s;
}

TEST(ClosedLoop, QuietHoverStaysOnThePoint) {
  const SimulationLog log = simulate(quiet_hover());
  ASSERT_FALSE(log.diverged) << log.message;
  const RunMetrics m = compute_metrics(log);
  for (int i = 0; i < 3; ++i) EXPECT_LT(m.max[static_cast<std::size_t>(i)], 1e-6);
}

TEST(ClosedLoop, ConstantDisturbanceWithClassicalDobHasZeroSteadyStateError) {
  Scenario s = quiet_hover();
  Vector6d offset;
  offset << 0.8, -0.5, 0.6, 0.0, 0.0, 0.0;
  s.periodic = PeriodicDisturbance::constant(offset);
  s.position_dob.q.n_bandpass = 0;  // classical DOB
  s.duration = 20.0;
  const SimulationLog log = simulate(s);
  ASSERT_FALSE(log.diverged) << log.message;
  const long last = log.steps - 1;
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(log.position(last, i) - log.reference_position(last, i)), 1e-4) << i;
    EXPECT_NEAR(log.disturbance_estimate(last, i), log.disturbance(last, i), 1e-4) << i;
  }
}

double mean_rms_x(Scenario s, DobMode mode, int seeds) {
  s.position_dob.mode = mode;
  s.attitude_dob.mode = mode;
  if (mode == DobMode::observer) {
    s.position_dob.q.n_bandpass = 0;
    s.attitude_dob.q.n_bandpass = 0;
  }
  double sum = 0.0;
  for (int seed = 1; seed <= seeds; ++seed) {
    s.seed = static_cast<std::uint64_t>(seed);
    const SimulationLog log = simulate(s);
    EXPECT_FALSE(log.diverged) << log.message;
    sum += compute_metrics(log).rms[0];
  }
  return sum / seeds;
}

TEST(ClosedLoop, OracleBeatsClassicalDobWhichBeatsNoDobOnTheHoverPreset) {
  const Scenario s = Scenario::hover();
  const double none = mean_rms_x(s, DobMode::none, 3);
  const double classical = mean_rms_x(s, DobMode::observer, 3);
  const double oracle = mean_rms_x(s, DobMode::oracle, 3);
  RecordProperty("rms_x_none", std::to_string(none));
  RecordProperty("rms_x_classical", std::to_string(classical));
  RecordProperty("rms_x_oracle", std::to_string(oracle));
  EXPECT_LE(oracle, classical);
  EXPECT_LE(classical, none);
}

TEST(ClosedLoop, HelixTrackingStaysBounded) {
  const SimulationLog log = simulate(Scenario::helix());
  ASSERT_FALSE(log.diverged) << log.message;
  const RunMetrics m = compute_metrics(log);
  for (int i = 0; i < 3; ++i) EXPECT_LT(m.max[static_cast<std::size_t>(i)], 1.0);
}

TEST(ClosedLoop, SameSeedSameLogOtherSeedDiffers) {
  Scenario s = Scenario::hover();
  s.duration = 3.0;
  const SimulationLog a = simulate(s), b = simulate(s);
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.controls, b.controls);
  EXPECT_EQ(a.disturbance_estimate, b.disturbance_estimate);
  s.seed = 2;
  const SimulationLog c = simulate(s);
  EXPECT_NE(a.position, c.position);
}

TEST(ClosedLoop, PlantSubstepsChangeTheFlightOnlyByIntegrationError) {
  // Same noise (the sensors sample at the control rate), finer plant integration: the
  // periodic disturbance is then taken at twice as many stage times from the sampler.
  Scenario s = Scenario::hover();
  s.duration = 5.0;
  const SimulationLog one = simulate(s);
  s.substeps = 2;
  const SimulationLog two = simulate(s);
  ASSERT_FALSE(one.diverged || two.diverged);
  const double difference = (one.position - two.position).cwiseAbs().maxCoeff();
  RecordProperty("max_position_difference", std::to_string(difference));
  EXPECT_LT(difference, 1e-4);
  EXPECT_GT(difference, 0.0);  // the sub-steps did change something
}

TEST(ClosedLoop, DivergenceIsReportedNotThrown) {
  Scenario s = quiet_hover();
  Vector6d offset = Vector6d::Zero();
  offset(3) = 400.0;  // a roll disturbance far beyond what the rotors can counter
  s.periodic = PeriodicDisturbance::constant(offset);
  s.attitude_dob.mode = DobMode::none;
  const SimulationLog log = simulate(s);
  EXPECT_TRUE(log.diverged);
  EXPECT_LT(log.steps, s.steps());
  EXPECT_EQ(log.time.size(), log.steps);
  EXPECT_GT(log.divergence_time, 0.0);
  EXPECT_NE(log.message.find("diverged at t ="), std::string::npos) << log.message;
}

TEST(ClosedLoop, BadScenariosAreRejectedNamingTheField) {
  Scenario s = Scenario::hover();
  s.dt = 0.0;
  EXPECT_INVALID(simulate(s), "Scenario.dt");
  s = Scenario::hover();
  s.position_dob.q.n_bandpass = -1;
  EXPECT_INVALID(simulate(s), "n_bandpass");
  s = Scenario::hover();
  s.position_dob.q.fundamental = 700.0;  // 5 harmonics above the 3142 rad/s Nyquist
  EXPECT_INVALID(simulate(s), "Scenario.position_dob");
  s = Scenario::hover();
  s.position_control.kp(0) = std::nan("");
  EXPECT_INVALID(simulate(s), "kp");
  s = Scenario::hover();
  s.position_control.nominal_mass = 2.0;
  EXPECT_INVALID(simulate(s), "Scenario.position_control.nominal_mass");
}

TEST(Metrics, ConvexHullAndRmsOfKnownTracks) {
  Eigen::VectorXd x(5), y(5);
  x << 0, 1, 1, 0, 0.5;
  y << 0, 0, 1, 1, 0.5;
  EXPECT_NEAR(convex_hull_area(x, y), 1.0, 1e-15);
  SimulationLog log;
  log.allocate(4);
  log.steps = 4;
  log.time << 0, 1, 2, 3;
  log.position.setZero();
  log.reference_position.setZero();
  log.reference_position.col(0) << 3, 4, 3, 4;  // e_X = 3, 4, 3, 4
  log.euler.setZero();
  log.euler_reference.setZero();
  log.euler_reference.col(2).setConstant(2 * M_PI - 0.01);  // wraps to -0.01 rad
  const RunMetrics m = compute_metrics(log, 1.0);
  EXPECT_EQ(m.samples, 3);
  EXPECT_NEAR(m.rms[0], std::sqrt((16 + 9 + 16) / 3.0), 1e-12);
  EXPECT_NEAR(m.max[0], 4.0, 1e-15);
  EXPECT_NEAR(m.max[5], 0.01 * 180 / M_PI, 1e-9);
  EXPECT_INVALID(compute_metrics(log, 10.0), "window_start");
}

}  // namespace
}  // namespace quadrobust
