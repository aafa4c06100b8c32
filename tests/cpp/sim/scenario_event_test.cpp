// Scheduled events: applied by the loop at their step (the motor-fault preset's rotor
// thrust drops at exactly t = 8.000 s), the schedule validated against the run, the
// discrete gust's 1 - cosine shape, and a run with events stepped in pieces equal to one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#define QUADROBUST_ALLOCATION_COUNT_ONLY  // the hook is in reference_trajectory_test.cpp
#include "counting_allocator.hpp"
#include "expect_invalid.hpp"
#include "quadrobust/sim/closed_loop.hpp"

namespace quadrobust {
namespace {

Scenario short_hover(double duration) {
  Scenario s = Scenario::hover();
  s.duration = duration;
  return s;
}

TEST(ScenarioEvent, MotorFaultPresetDropsRotorThrustAtEightSeconds) {
  Scenario fault = Scenario::hover_motor_fault();
  ASSERT_EQ(fault.events.size(), 1u);
  fault.duration = 8.01;
  Scenario healthy = Scenario::hover();
  healthy.duration = 8.01;
  const SimulationLog a = simulate(healthy);
  const SimulationLog b = simulate(fault);
  const long k = 8000;
  ASSERT_DOUBLE_EQ(b.time(k), 8.0);
  for (long i = 0; i < k; ++i) {
    ASSERT_EQ(a.rotor_thrust.row(i), b.rotor_thrust.row(i)) << "row " << i;
  }
  EXPECT_EQ(a.position.row(k), b.position.row(k));  // the same state at t = 8 s
  EXPECT_NEAR(b.rotor_thrust(k, 0), 0.7 * a.rotor_thrust(k, 0), 1e-14 * a.rotor_thrust(k, 0));
  for (int r = 1; r < 4; ++r) EXPECT_EQ(b.rotor_thrust(k, r), a.rotor_thrust(k, r));
  EXPECT_NE(a.position.row(k + 5), b.position.row(k + 5));  // and the flight changes after
}

TEST(ScenarioEvent, EventsAtTheSameStepApplyInListOrder) {
  Scenario s = short_hover(0.01);
  s.events = {ScenarioEvent::rotor_fault(0.005, 1, 0.5), ScenarioEvent::rotor_fault(0.005, 1, 0.9)};
  ClosedLoop loop(s);
  loop.run_until(0.005);
  EXPECT_EQ(loop.events_applied(), 0);
  loop.step(1);
  EXPECT_EQ(loop.events_applied(), 2);
  EXPECT_EQ(loop.rotor_efficiency()(1), 0.9);
  // out of time order in the list: applied by time
  s.events = {ScenarioEvent::rotor_fault(0.006, 2, 0.5), ScenarioEvent::rotor_fault(0.002, 2, 0.9)};
  ClosedLoop later(s);
  later.run_until(0.0031);
  EXPECT_EQ(later.events_applied(), 1);
  EXPECT_EQ(later.rotor_efficiency()(2), 0.9);
  later.run();
  EXPECT_EQ(later.rotor_efficiency()(2), 0.5);
}

TEST(ScenarioEvent, SteppingInPiecesWithEventsEqualsOneRun) {
  Scenario s = short_hover(0.6);
  s.events = {ScenarioEvent::mass(0.1, 0.25), ScenarioEvent::gust(0.15, Eigen::Vector3d(1, 2, 0), 3.0),
              ScenarioEvent::dropout(0.2, 0.05, DropoutSensor::imu),
              ScenarioEvent::dropout(0.3, 0.1, DropoutSensor::position),
              ScenarioEvent::wind(0.45, Eigen::Vector3d(0, 4, 0)), ScenarioEvent::rotor_fault(0.5, 3, 0.75)};
  const SimulationLog whole = simulate(s);
  ClosedLoop loop(s);
  while (!loop.done()) loop.step(13);
  const SimulationLog pieces = loop.release_log();
  ASSERT_EQ(whole.rows(), pieces.rows());
  EXPECT_EQ(std::memcmp(whole.position.data(), pieces.position.data(), sizeof(double) * 3 * whole.rows()), 0);
  EXPECT_EQ(std::memcmp(whole.disturbance.data(), pieces.disturbance.data(), sizeof(double) * 6 * whole.rows()), 0);
  EXPECT_EQ(std::memcmp(whole.rotor_thrust.data(), pieces.rotor_thrust.data(), sizeof(double) * 4 * whole.rows()), 0);
}

TEST(ScenarioEvent, SteppingWithEventsAllocatesNothing) {
  Scenario s = short_hover(0.5);
  s.events = {ScenarioEvent::gust(0.05, Eigen::Vector3d(1, 0, 0), 2.0), ScenarioEvent::mass(0.1, 0.1),
              ScenarioEvent::dropout(0.15, 0.05, DropoutSensor::position),
              ScenarioEvent::gust(0.2, Eigen::Vector3d(0, -1, 0), 2.0), ScenarioEvent::rotor_fault(0.3, 0, 0.8)};
  ClosedLoop loop(s);
  const long before = testing::allocation_count();
  loop.run();
  EXPECT_EQ(testing::allocation_count(), before);
  EXPECT_EQ(loop.events_applied(), 5);
}

TEST(ScenarioEvent, DiscreteGustShape) {
  const ScenarioEvent g = ScenarioEvent::gust(1.0, Eigen::Vector3d(3.0, 0.0, -1.0), 6.0);
  const double v = 2.0;  // builds up over 3 s
  EXPECT_EQ(discrete_gust_velocity(g, -1.0, v), Eigen::Vector3d::Zero());
  EXPECT_EQ(discrete_gust_velocity(g, 0.0, v), Eigen::Vector3d::Zero());
  EXPECT_TRUE(discrete_gust_velocity(g, 1.5, v).isApprox(0.5 * g.gust_amplitude, 1e-15));
  EXPECT_EQ(discrete_gust_velocity(g, 3.0, v), g.gust_amplitude);
  EXPECT_EQ(discrete_gust_velocity(g, 100.0, v), g.gust_amplitude);
  // continuous with a continuous slope at both ends (1 - cos starts and ends flat)
  const double h = 1e-6;
  EXPECT_LT(discrete_gust_velocity(g, h, v).norm(), 1e-10);
  EXPECT_LT((g.gust_amplitude - discrete_gust_velocity(g, 3.0 - h, v)).norm(), 1e-10);
}

TEST(ScenarioEvent, ValidationNamesTheField) {
  EXPECT_INVALID(ScenarioEvent::rotor_fault(1.0, -1, 0.5), "ScenarioEvent.rotor (-1)");
  EXPECT_INVALID(ScenarioEvent::rotor_fault(1.0, 0, 1.2), "ScenarioEvent.efficiency (1.2)");
  EXPECT_INVALID(ScenarioEvent::mass(1.0, NAN), "ScenarioEvent.mass_change (nan)");
  EXPECT_INVALID(ScenarioEvent::gust(1.0, Eigen::Vector3d::Zero(), 1.0), "ScenarioEvent.gust_amplitude");
  EXPECT_INVALID(ScenarioEvent::dropout(1.0, 0.0, DropoutSensor::imu), "ScenarioEvent.duration (0)");
  ScenarioEvent e = ScenarioEvent::wind(1.0, Eigen::Vector3d(1, 0, 0));
  e.rotor = 2;
  EXPECT_INVALID(e.validate(), "ScenarioEvent.rotor is not used by kind 'wind_step'");

  Scenario s = short_hover(1.0);
  s.events = {ScenarioEvent::rotor_fault(1.5, 0, 0.5)};
  EXPECT_INVALID(s.validate(), "Scenario.events[0].time (1.5) must be < Scenario.duration");
  s.events = {ScenarioEvent::mass(0.5, -2.0)};
  EXPECT_INVALID(s.validate(), "Scenario.events[0].mass_change (-2 kg) leaves a true mass of");
  s.events = {ScenarioEvent::gust(0.5, Eigen::Vector3d(400, 0, 0), 1.0)};
  EXPECT_INVALID(s.validate(), "Scenario.events[0].gust_amplitude");
  s.events = {ScenarioEvent::wind(0.5, Eigen::Vector3d(0, 0, 1e3))};
  EXPECT_INVALID(ClosedLoop loop(s), "Scenario.events[0]");
}

TEST(ScenarioEvent, MassChangeThatBecomesUnflyableStopsTheStepWithTheEventNamed) {
  Scenario s = short_hover(0.1);
  // The plant is 1.15 x the nominal 1.15 kg = 1.3225 kg: dropping 1.2 kg leaves 0.1225 kg.
  s.events = {ScenarioEvent::mass(0.05, -1.2)};
  ASSERT_NO_THROW(s.validate());
  ClosedLoop loop(s);
  ParameterError lighter = s.parameter_error;
  lighter.mass_scale = 1.0;  // 1.15 kg: the drop would now leave a negative mass
  loop.set_parameter_error(lighter);
  EXPECT_INVALID(loop.run(), "Scenario.events[0] (mass_change -1.2 kg at t = 0.05 s) cannot apply");
  EXPECT_EQ(loop.steps(), 50);
  EXPECT_EQ(loop.events_applied(), 0);
  EXPECT_INVALID(loop.step(1), "Scenario.events[0]");  // still due, still refused
}

}  // namespace
}  // namespace quadrobust
