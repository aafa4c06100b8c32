// RotorSpeedFrequencyEstimator: w0 = ratio x mean |rotor speed|, first-order low-pass,
// output limited to [min, max] with in_range() reporting it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "expect_invalid.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"

namespace quadrobust {
namespace {

constexpr double kDt = 1e-3;

TEST(RotorSpeedFrequencyEstimator, ConstantSpeedsGiveRatioTimesTheMean) {
  RotorSpeedFrequencyEstimatorParams p;
  p.ratio = 2.0;
  RotorSpeedFrequencyEstimator est(p, kDt);
  // The first sample initialises the filter: no start-up transient. Signs are ignored.
  EXPECT_DOUBLE_EQ(est.update(Eigen::Vector4d(600.0, -610.0, 590.0, -600.0)), 2.0 * 600.0);
  EXPECT_TRUE(est.in_range());
}

TEST(RotorSpeedFrequencyEstimator, StepFollowsTheFirstOrderLowPassExactly) {
  RotorSpeedFrequencyEstimatorParams p;
  p.ratio = 0.025;  // 15 rad/s at 600 rad/s
  p.time_constant = 0.1;
  RotorSpeedFrequencyEstimator est(p, kDt);
  est.update(Eigen::Vector4d::Constant(600.0));
  for (int k = 1; k <= 300; ++k) {
    const double w = est.update(Eigen::Vector4d::Constant(800.0));
    const double expected = 20.0 - 5.0 * std::exp(-k * kDt / 0.1);
    ASSERT_NEAR(w, expected, 1e-9) << "k = " << k;
  }
}

TEST(RotorSpeedFrequencyEstimator, ZeroTimeConstantPassesThrough) {
  RotorSpeedFrequencyEstimatorParams p;
  p.time_constant = 0.0;
  RotorSpeedFrequencyEstimator est(p, kDt);
  est.update(Eigen::Vector4d::Constant(100.0));
  EXPECT_DOUBLE_EQ(est.update(Eigen::Vector4d(200.0, 300.0, 400.0, 500.0)), 350.0);
}

TEST(RotorSpeedFrequencyEstimator, OutputIsLimitedAndReportedOutOfRange) {
  RotorSpeedFrequencyEstimatorParams p;
  p.min_frequency = 10.0;
  p.max_frequency = 20.0;
  p.time_constant = 0.0;
  RotorSpeedFrequencyEstimator est(p, kDt);
  EXPECT_FALSE(est.in_range()) << "nothing measured yet";
  EXPECT_EQ(est.update(Eigen::Vector4d::Zero()), 10.0);  // rotors stopped
  EXPECT_FALSE(est.in_range());
  EXPECT_EQ(est.unlimited_frequency(), 0.0);
  EXPECT_EQ(est.update(Eigen::Vector4d::Constant(25.0)), 20.0);
  EXPECT_FALSE(est.in_range());
  EXPECT_EQ(est.update(Eigen::Vector4d::Constant(15.0)), 15.0);
  EXPECT_TRUE(est.in_range());
  est.reset(12.0);
  EXPECT_EQ(est.frequency(), 12.0);
  EXPECT_TRUE(est.in_range());
  est.reset();
  EXPECT_FALSE(est.in_range());
}

TEST(RotorSpeedFrequencyEstimator, RejectsBadInputAndParams) {
  RotorSpeedFrequencyEstimator est(RotorSpeedFrequencyEstimatorParams{}, kDt);
  EXPECT_INVALID(est.update(Eigen::Vector4d(1.0, 1.0, std::nan(""), 1.0)),
                 "RotorSpeedFrequencyEstimator.update.rotor_speeds[2] (nan) must be finite");
  EXPECT_INVALID(est.reset(-1.0), "RotorSpeedFrequencyEstimator.reset.frequency (-1)");
  using P = RotorSpeedFrequencyEstimatorParams;
  auto with = [](auto change) {
    P p;
    change(p);
    return p;
  };
  EXPECT_NO_THROW(P{}.validate());
  EXPECT_INVALID(with([](P& p) { p.ratio = 0.0; }).validate(), "RotorSpeedFrequencyEstimatorParams.ratio (0)");
  EXPECT_INVALID(with([](P& p) { p.time_constant = -0.1; }).validate(), "time_constant (-0.1)");
  EXPECT_INVALID(with([](P& p) { p.min_frequency = 0.0; }).validate(), "min_frequency (0)");
  EXPECT_INVALID(with([](P& p) { p.max_frequency = 0.5; }).validate(),
                 "max_frequency (0.5) must be > min_frequency (1)");
  EXPECT_INVALID(with([](P& p) { p.max_frequency = std::numeric_limits<double>::infinity(); }).validate(),
                 "max_frequency (inf)");
  EXPECT_INVALID(RotorSpeedFrequencyEstimator(P{}, 0.0), "RotorSpeedFrequencyEstimator.dt (0)");
}

}  // namespace
}  // namespace quadrobust
