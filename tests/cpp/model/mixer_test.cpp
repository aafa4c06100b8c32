// Mixer of eq 3.25: exact round trip, closed-form inverse, saturation reporting.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "quadrobust/model/mixer.hpp"

namespace quadrobust {
namespace {

TEST(Mixer, AllocationMatrixIsEquation325) {
  QuadrotorParams p;
  Mixer mixer(p);
  const Eigen::Vector4d w2(1.0, 2.0, 3.0, 4.0);
  const Eigen::Vector4d u = mixer.controls_from_squared_speeds(w2);
  const double b = p.thrust_factor, l = p.arm_length, d = p.drag_factor;
  EXPECT_NEAR(u(0), b * (1 + 2 + 3 + 4), 1e-18);
  EXPECT_NEAR(u(1), l * b * (-2 + 4), 1e-18);
  EXPECT_NEAR(u(2), l * b * (-1 + 3), 1e-18);
  EXPECT_NEAR(u(3), d * (-1 + 2 - 3 + 4), 1e-18);
}

TEST(Mixer, RoundTripUToSquaredSpeedsToU) {
  QuadrotorParams p;
  Mixer mixer(p);
  const Eigen::Vector4d controls[] = {{p.hover_thrust(), 0, 0, 0},
                                      {12.0, 0.3, -0.2, 0.05},
                                      {20.0, -1.1, 0.7, -0.1}};
  for (const auto& u : controls) {
    const Eigen::Vector4d back =
        mixer.controls_from_squared_speeds(mixer.squared_speeds_from_controls(u));
    EXPECT_LT((back - u).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, u.cwiseAbs().maxCoeff()));
  }
}

TEST(Mixer, ClosedFormInverseEqualsMatrixInverse) {
  Mixer mixer{QuadrotorParams{}};
  const Eigen::Vector4d u(13.0, 0.4, -0.3, 0.02);
  const Eigen::Vector4d w2_solve = mixer.allocation_matrix().fullPivLu().solve(u);
  EXPECT_LT((mixer.squared_speeds_from_controls(u) - w2_solve).norm(), 1e-9 * w2_solve.norm());
}

TEST(Mixer, FeasibleCommandIsNotClipped) {
  QuadrotorParams p;
  Mixer mixer(p);
  const Eigen::Vector4d u(p.hover_thrust(), 0.1, -0.1, 0.01);
  const MixerOutput out = mixer.allocate(u);
  EXPECT_FALSE(out.saturated());
  EXPECT_LT((out.realised_controls - u).norm(), 1e-12);
}

TEST(Mixer, SaturationIsReportedPerRotor) {
  QuadrotorParams p;
  Mixer mixer(p);
  // Far more thrust than four rotors at full speed give: all clipped high.
  MixerOutput high = mixer.allocate({100.0, 0, 0, 0});
  EXPECT_TRUE(high.saturated());
  EXPECT_EQ(high.clipped, Eigen::Vector4i(1, 1, 1, 1));
  EXPECT_NEAR(high.realised_controls(0), 4 * p.thrust_factor * p.rotor_speed_max * p.rotor_speed_max, 1e-9);
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(high.rotor_speeds(i), p.rotor_speed_max);
  // A large positive roll torque at low thrust asks rotor 2 for a negative w^2.
  MixerOutput roll = mixer.allocate({2.0, 1.0, 0, 0});
  EXPECT_EQ(roll.clipped(1), -1);
  EXPECT_EQ(roll.clipped(0), 0);
  EXPECT_DOUBLE_EQ(roll.rotor_speeds(1), p.rotor_speed_min);
  EXPECT_LT(roll.realised_controls(1), 1.0);  // the realised torque is what it could do
  EXPECT_GT(roll.realised_controls(1), 0.0);
}

}  // namespace
}  // namespace quadrobust

namespace quadrobust {
namespace {

TEST(MixerPrioritized, FeasibleCommandIsRealisedExactly) {
  QuadrotorParams p;
  Mixer mixer(p);
  const Eigen::Vector4d u(p.hover_thrust(), 0.3, -0.2, 0.05);
  const MixerOutput out = mixer.allocate_prioritized(u);
  EXPECT_FALSE(out.saturated());
  EXPECT_LT((out.realised_controls - u).norm(), 1e-12);
}

TEST(MixerPrioritized, KeepsThrustAndRollPitchDirectionAndGivesUpYawFirst) {
  QuadrotorParams p;
  Mixer mixer(p);
  // Roll/pitch within reach at hover thrust, yaw far beyond it.
  const Eigen::Vector4d u(p.hover_thrust(), 0.5, 0.4, 3.0);
  const MixerOutput out = mixer.allocate_prioritized(u);
  EXPECT_NEAR(out.realised_controls(0), u(0), 1e-9);
  EXPECT_NEAR(out.realised_controls(1), u(1), 1e-9);
  EXPECT_NEAR(out.realised_controls(2), u(2), 1e-9);
  EXPECT_GT(out.realised_controls(3), 0.0);
  EXPECT_LT(out.realised_controls(3), u(3));
  EXPECT_TRUE(out.saturated());
  // Roll/pitch far beyond reach: scaled together (direction kept), thrust kept.
  const Eigen::Vector4d big(p.hover_thrust(), 6.0, -3.0, 0.0);
  const MixerOutput o2 = mixer.allocate_prioritized(big);
  EXPECT_NEAR(o2.realised_controls(0), big(0), 1e-9);
  EXPECT_NEAR(o2.realised_controls(1) / o2.realised_controls(2), -2.0, 1e-9);
  EXPECT_LT(std::abs(o2.realised_controls(1)), 6.0);
  // The per-rotor clip of allocate() changes the thrust for the same command.
  EXPECT_GT(std::abs(mixer.allocate(big).realised_controls(0) - big(0)), 0.1);
}

TEST(MixerPrioritized, NeverLeavesTheRotorLimits) {
  QuadrotorParams p;
  Mixer mixer(p);
  for (double u1 : {0.0, 5.0, 11.0, 40.0, 80.0}) {
    for (double t : {-5.0, -0.5, 0.0, 0.7, 5.0}) {
      const MixerOutput out = mixer.allocate_prioritized({u1, t, -0.8 * t, 2.0 * t});
      for (int i = 0; i < 4; ++i) {
        EXPECT_GE(out.rotor_speeds(i), p.rotor_speed_min);
        EXPECT_LE(out.rotor_speeds(i), p.rotor_speed_max * (1 + 1e-12));
      }
    }
  }
}

}  // namespace
}  // namespace quadrobust
