// ClosedLoop, the stepper behind simulate(): stepping in pieces gives the same log bit for
// bit, run_until stops at the right step, the setters validate and act from the next
// step (a rotor fault shows in the true disturbance at exactly that step), and the
// position-controller hook reproduces the PID and undoes a step whose hook throws.
#include <gtest/gtest.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "expect_invalid.hpp"
#include "quadrobust/sim/closed_loop.hpp"

namespace quadrobust {
namespace {

/// Calls f(name, a_series, b_series) for every per-step series of two logs.
template <typename F>
void for_each_series(const SimulationLog& a, const SimulationLog& b, F&& f) {
  f("time", a.time, b.time);
  f("position", a.position, b.position);
  f("reference_position", a.reference_position, b.reference_position);
  f("velocity", a.velocity, b.velocity);
  f("reference_velocity", a.reference_velocity, b.reference_velocity);
  f("euler", a.euler, b.euler);
  f("euler_reference", a.euler_reference, b.euler_reference);
  f("body_rates", a.body_rates, b.body_rates);
  f("controls", a.controls, b.controls);
  f("rotor_speeds", a.rotor_speeds, b.rotor_speeds);
  f("rotor_thrust", a.rotor_thrust, b.rotor_thrust);
  f("disturbance", a.disturbance, b.disturbance);
  f("disturbance_estimate", a.disturbance_estimate, b.disturbance_estimate);
  f("euler_accelerations", a.euler_accelerations, b.euler_accelerations);
  f("euler_estimate", a.euler_estimate, b.euler_estimate);
  f("euler_rate_estimate", a.euler_rate_estimate, b.euler_rate_estimate);
  f("euler_acceleration_estimate", a.euler_acceleration_estimate, b.euler_acceleration_estimate);
  f("gyro_bias_estimate", a.gyro_bias_estimate, b.gyro_bias_estimate);
  f("attitude_covariance", a.attitude_covariance, b.attitude_covariance);
  f("rate_covariance", a.rate_covariance, b.rate_covariance);
  f("attitude_command", a.attitude_command, b.attitude_command);
  f("fundamental_estimate", a.fundamental_estimate, b.fundamental_estimate);
  f("fundamental_true", a.fundamental_true, b.fundamental_true);
  f("allocation_iterations", a.allocation_iterations, b.allocation_iterations);
  f("status", a.status, b.status);
}

/// Every series byte for byte (NaN entries included), and the run's outcome.
void expect_identical_logs(const SimulationLog& a, const SimulationLog& b) {
  ASSERT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.diverged, b.diverged);
  EXPECT_EQ(a.message, b.message);
  EXPECT_EQ(a.allocation_fallbacks, b.allocation_fallbacks);
  for_each_series(a, b, [](const char* name, const auto& x, const auto& y) {
    ASSERT_EQ(x.size(), y.size()) << name;
    EXPECT_EQ(std::memcmp(x.data(), y.data(), sizeof(*x.data()) * static_cast<std::size_t>(x.size())), 0)
        << name << " differs";
  });
  EXPECT_EQ(std::memcmp(a.metrics.rms.data(), b.metrics.rms.data(), sizeof(a.metrics.rms)), 0);
  EXPECT_EQ(std::memcmp(a.metrics.max.data(), b.metrics.max.data(), sizeof(a.metrics.max)), 0);
  EXPECT_EQ(a.metrics.samples, b.metrics.samples);
}

/// Rows [0, rows) of every series equal, byte for byte.
void expect_identical_prefix(const SimulationLog& a, const SimulationLog& b, long rows) {
  for_each_series(a, b, [rows](const char* name, const auto& x, const auto& y) {
    const auto bytes = sizeof(*x.data()) * static_cast<std::size_t>(x.cols()) * static_cast<std::size_t>(rows);
    EXPECT_EQ(std::memcmp(x.data(), y.data(), bytes), 0) << name << " differs before row " << rows;
  });
}

TEST(ClosedLoopStepper, ThousandStepsOfTwentyEqualRunAndSimulate) {
  for (const Scenario& s : {Scenario::hover(), Scenario::helix_af()}) {
    ASSERT_EQ(s.steps(), 20000);
    const SimulationLog reference = simulate(s);
    ClosedLoop whole(s);
    EXPECT_EQ(whole.run(), 20000);
    EXPECT_TRUE(whole.done());
    const SimulationLog run_log = whole.release_log();
    ClosedLoop pieces(s);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(pieces.step(20), 20) << "call " << i;
    EXPECT_TRUE(pieces.done());
    EXPECT_EQ(pieces.step(20), 0);  // a finished run takes no more steps
    const SimulationLog pieces_log = pieces.release_log();
    expect_identical_logs(reference, run_log);
    expect_identical_logs(reference, pieces_log);
  }
}

TEST(ClosedLoopStepper, LogSoFarIsThePrefixOfTheWholeRun) {
  Scenario s = Scenario::hover();
  s.log_every = 7;
  const SimulationLog whole = simulate(s);
  ClosedLoop loop(s);
  loop.run_until(3.0);
  const SimulationLog partial = loop.log();
  EXPECT_EQ(partial.steps, 3000);
  EXPECT_EQ(partial.rows(), (3000 + 6) / 7);
  // the copy holds what has run, not the whole run's block (it was 20 s of rows)
  EXPECT_EQ(partial.capacity(), partial.rows());
  EXPECT_EQ(SimulationLog(partial).capacity(), partial.rows());
  expect_identical_prefix(whole, partial, partial.rows());
  loop.run();  // log() did not disturb the run
  expect_identical_logs(whole, loop.release_log());
}

TEST(ClosedLoopStepper, RunUntilStopsAtTheFirstStepTimeAtOrAfterT) {
  ClosedLoop loop(Scenario::hover());
  EXPECT_EQ(loop.run_until(8.0), 8000);  // 8.0 / 1e-3 is 8000.000000000001: still step 8000
  EXPECT_EQ(loop.steps(), 8000);
  EXPECT_DOUBLE_EQ(loop.time(), 8.0);
  EXPECT_EQ(loop.run_until(8.0004), 1);  // next step time >= 8.0004 is 8.001
  EXPECT_EQ(loop.run_until(3.0), 0);     // never steps back
  EXPECT_EQ(loop.run_until(1e9), 20000 - 8001);  // clipped to the scenario's end
  EXPECT_TRUE(loop.done());
  EXPECT_INVALID(loop.run_until(std::nan("")), "ClosedLoop.t");
}

TEST(ClosedLoopStepper, SettersValidateNamingTheFieldAndChangeNothingOnError) {
  ClosedLoop loop(Scenario::hover());
  EXPECT_INVALID(loop.step(-1), "ClosedLoop.n");
  EXPECT_INVALID(loop.set_rotor_efficiency(4, 0.5), "ClosedLoop.rotor");
  EXPECT_INVALID(loop.set_rotor_efficiency(-1, 0.5), "ClosedLoop.rotor");
  EXPECT_INVALID(loop.set_rotor_efficiency(0, 0.0), "ClosedLoop.efficiency");
  EXPECT_INVALID(loop.set_rotor_efficiency(0, 1.2), "ClosedLoop.efficiency");
  EXPECT_INVALID(loop.set_rotor_efficiency(0, std::nan("")), "ClosedLoop.efficiency");
  EXPECT_EQ(loop.rotor_efficiency(), Eigen::Vector4d::Ones());
  ParameterError bad;
  bad.mass_scale = -1.0;
  EXPECT_INVALID(loop.set_parameter_error(bad), "mass_scale");
  EXPECT_EQ(loop.parameter_error().mass_scale, Scenario::hover().parameter_error.mass_scale);
  EXPECT_INVALID(loop.set_wind_mean(Eigen::Vector3d(400.0, 0.0, 0.0)), "mean_velocity");
  EXPECT_INVALID(loop.set_wind_mean(Eigen::Vector3d(std::nan(""), 0.0, 0.0)), "mean_velocity");
  EXPECT_INVALID(loop.set_gust_intensity(-1.0), "wind_speed_at_20ft");
  ReferenceParams bad_reference;
  bad_reference.kind = ReferenceKind::helix;
  bad_reference.radius = -2.0;
  EXPECT_INVALID(loop.set_reference(bad_reference), "radius");
  // Gusts cannot be rescaled where there are none.
  Scenario calm = Scenario::hover();
  calm.wind.turbulence_enabled = false;
  ClosedLoop calm_loop(calm);
  EXPECT_INVALID(calm_loop.set_gust_intensity(5.0), "turbulence_enabled");
  // After all the refused changes the run is still the preset's.
  loop.run();
  expect_identical_logs(simulate(Scenario::hover()), loop.release_log());
}

TEST(ClosedLoopStepper, NeutralSettersLeaveTheRunBitIdentical) {
  const Scenario s = Scenario::hover();
  ClosedLoop loop(s);
  loop.run_until(8.0);
  loop.set_rotor_efficiency(1, 1.0);
  loop.set_parameter_error(s.parameter_error);
  loop.set_reference(s.reference);
  loop.run();
  expect_identical_logs(simulate(s), loop.release_log());
}

TEST(ClosedLoopStepper, RotorFaultShowsInTheTrueDisturbanceAtExactlyItsStep) {
  // helix_af: at t = 8 s its rotor 1 turns at 342 rad/s (the hover preset's is clipped
  // at 0 there, where a lost share of thrust is no loss).
  const Scenario s = Scenario::helix_af();
  const SimulationLog healthy = simulate(s);
  ClosedLoop loop(s);
  loop.run_until(8.0);
  const QuadrotorState x = loop.state();  // the state at t = 8 s, the fault's first step
  loop.set_rotor_efficiency(1, 0.7);
  loop.run();
  const SimulationLog faulty = loop.release_log();
  ASSERT_FALSE(faulty.diverged) << faulty.message;
  expect_identical_prefix(healthy, faulty, 8000);
  // Row 8000: same state, rotor 1 gives 30 % less thrust. The position part of the true
  // disturbance is a_true - nominal, so it moves by body_z * (-0.3 b w1^2 / m) exactly.
  const QuadrotorParams truth = s.parameter_error.apply(s.nominal);
  const double w1 = x.rotor_speeds()(1);
  const Eigen::Vector3d body_z = EulerTrig(x.euler()).body_z();
  const Eigen::Vector3d expected = body_z * (-0.3 * truth.thrust_factor * w1 * w1 / truth.mass);
  const Eigen::Vector3d change =
      (faulty.disturbance.row(8000).head<3>() - healthy.disturbance.row(8000).head<3>()).transpose();
  EXPECT_LT((change - expected).norm(), 1e-9 * expected.norm()) << change.transpose();
  ASSERT_GT(w1, 300.0);
  EXPECT_LT(expected.z(), -0.5);  // 30 % of a quarter of the hover thrust: a visible drop
  // The roll torque of rotor 1 (-l b w1^2 in U2) loses 30 %: the true roll disturbance moves.
  EXPECT_GT(std::abs(faulty.disturbance(8000, 3) - healthy.disturbance(8000, 3)), 1.0);
  // Row 8000's state is the healthy one (the fault acts over [8, 8.001] s); the IMU already
  // feels the changed acceleration, so the commands of that row may differ. Later the
  // trajectory does.
  EXPECT_EQ(faulty.position.row(8000), healthy.position.row(8000));
  EXPECT_NE(faulty.position.row(8001), healthy.position.row(8001));
}

TEST(ClosedLoopStepper, PayloadChangeActsFromTheNextStep) {
  const Scenario s = Scenario::hover();
  const SimulationLog before = simulate(s);
  ClosedLoop loop(s);
  loop.run_until(10.0);
  ParameterError heavier = s.parameter_error;
  heavier.mass_scale *= 1.3;
  loop.set_parameter_error(heavier);
  loop.run();
  const SimulationLog after = loop.release_log();
  ASSERT_FALSE(after.diverged) << after.message;
  expect_identical_prefix(before, after, 10000);
  // Heavier, same thrust: the true vertical disturbance drops at once.
  EXPECT_LT(after.disturbance(10000, 2), before.disturbance(10000, 2) - 1.0);
}

TEST(ClosedLoopStepper, WindSettersActFromTheNextStepAndKeepTheGustState) {
  const Scenario s = Scenario::hover();
  ASSERT_TRUE(s.wind.turbulence_enabled);
  const SimulationLog base = simulate(s);
  ClosedLoop loop(s);
  loop.run_until(6.0);
  loop.set_wind_mean(s.wind.mean_velocity);  // the same mean, the same W20: unchanged physics
  loop.set_gust_intensity(s.wind.turbulence.wind_speed_at_20ft);
  loop.step(500);
  const SimulationLog same = loop.log();
  for (long k = 0; k < same.rows(); ++k) {
    // (air - mean) + mean rounds: equal to round-off, not bit for bit.
    ASSERT_LT((same.position.row(k) - base.position.row(k)).norm(), 1e-9) << "row " << k;
  }
  ClosedLoop windy(s);
  windy.run_until(6.0);
  windy.set_wind_mean(s.wind.mean_velocity + Eigen::Vector3d(4.0, 0.0, 0.0));
  windy.run_until(12.0);
  const SimulationLog gust = windy.log();
  expect_identical_prefix(base, gust, 6000);
  // 4 m/s more along X pushes the vehicle downwind before the integral catches up.
  double largest = 0.0;
  for (long k = 6000; k < 12000; ++k) largest = std::max(largest, gust.position(k, 0) - base.position(k, 0));
  EXPECT_GT(largest, 0.01);
}

TEST(ClosedLoopStepper, ReferenceChangeIsFlownFromTheCurrentTime) {
  Scenario s = Scenario::hover();
  ClosedLoop loop(s);
  loop.run_until(5.0);
  ReferenceParams moved = s.reference;
  moved.center += Eigen::Vector3d(0.2, 0.0, 0.0);  // (a 1 m step is beyond what this preset's loop takes)
  loop.set_reference(moved);
  EXPECT_EQ(loop.reference().position, moved.center);
  loop.run();
  const SimulationLog log = loop.release_log();
  EXPECT_EQ(log.reference_position(4999, 0), s.reference.center.x());
  EXPECT_EQ(log.reference_position(5000, 0), moved.center.x());
  ASSERT_FALSE(log.diverged) << log.message;
  // The last 5 s hover about the new point (the preset's gusts move it by centimetres).
  EXPECT_NEAR(log.position.col(0).tail(5000).mean(), moved.center.x(), 0.05);
}

/// The hook computing the PID's own mu with its own PositionController: the same law, fed
/// the same inputs, so the run must be simulate()'s bit for bit.
PositionControlHook pid_hook(PositionController& pid) {
  return [&pid](const PositionControlInput& in) {
    return pid.update(*in.reference, in.estimate->position, in.estimate->velocity, in.disturbance_estimate)
        .mu_requested;
  };
}

TEST(ClosedLoopStepper, HookWithThePidReproducesSimulate) {
  const Scenario s = Scenario::hover();  // analytical allocation: the hook's mu is update()'s
  PositionController pid(s.position_control, s.dt);
  ClosedLoop loop(s);
  const PositionControlHook hook = pid_hook(pid);
  while (!loop.done()) loop.step(1000, hook);
  expect_identical_logs(simulate(s), loop.release_log());
}

TEST(ClosedLoopStepper, ThrowingHookUndoesItsStepAndTheRunCanGoOn) {
  const Scenario s = Scenario::hover();
  PositionController pid(s.position_control, s.dt);
  const PositionControlHook good = pid_hook(pid);
  ClosedLoop loop(s);
  loop.step(5000, good);
  long calls = 0;
  const PositionControlHook failing = [&](const PositionControlInput& in) -> Eigen::Vector3d {
    if (++calls == 3) throw std::runtime_error("controller failed");
    return good(in);
  };
  EXPECT_THROW(loop.step(10, failing), std::runtime_error);
  EXPECT_EQ(loop.steps(), 5002);  // two steps done, the third undone
  EXPECT_FALSE(loop.done());
  // The undone step left no trace: going on with the PID gives simulate()'s run.
  // (The failing hook's third call never reached pid.update, so pid is in step.)
  while (!loop.done()) loop.step(1000, good);
  expect_identical_logs(simulate(s), loop.release_log());
  const PositionControlHook not_finite = [](const PositionControlInput&) {
    return Eigen::Vector3d(std::nan(""), 0.0, 0.0);
  };
  ClosedLoop other(s);
  EXPECT_INVALID(other.step(1, not_finite), "must be finite");
  EXPECT_EQ(other.steps(), 0);
  EXPECT_INVALID(other.step(1, PositionControlHook{}), "position_controller");
}

TEST(ClosedLoopStepper, HookCallingBackIntoTheLoopIsRefusedAndTheStepUndone) {
  const Scenario s = Scenario::hover();
  ClosedLoop loop(s);
  const PositionControlHook reentrant = [&loop](const PositionControlInput&) -> Eigen::Vector3d {
    loop.step(1);  // throws std::logic_error: a step call is running
    return Eigen::Vector3d::Zero();
  };
  EXPECT_THROW(loop.step(5, reentrant), std::logic_error);
  const PositionControlHook setter = [&loop](const PositionControlInput&) -> Eigen::Vector3d {
    loop.set_rotor_efficiency(0, 0.5);
    return Eigen::Vector3d::Zero();
  };
  EXPECT_THROW(loop.step(5, setter), std::logic_error);
  EXPECT_EQ(loop.steps(), 0);
  EXPECT_EQ(loop.rotor_efficiency(), Eigen::Vector4d::Ones());
  loop.run();  // the refused calls left no trace
  expect_identical_logs(simulate(s), loop.release_log());
}

TEST(ClosedLoopStepper, ReleasedLoopRefusesToStep) {
  ClosedLoop loop(Scenario::hover());
  loop.step(10);
  const SimulationLog log = loop.release_log();
  EXPECT_EQ(log.steps, 10);
  EXPECT_TRUE(loop.done());
  EXPECT_THROW(loop.step(1), std::logic_error);
  EXPECT_THROW(loop.log(), std::logic_error);
  EXPECT_THROW(loop.set_rotor_efficiency(0, 0.5), std::logic_error);
}

}  // namespace
}  // namespace quadrobust
