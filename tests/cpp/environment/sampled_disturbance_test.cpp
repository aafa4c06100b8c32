// The user's sampled six-channel disturbance: linear between samples, zero outside, the
// same value whether the times come in order (the loop's cursor) or not, and named errors.
#include <gtest/gtest.h>

#include <cmath>

#include "expect_invalid.hpp"
#include "quadrobust/environment/sampled_disturbance.hpp"

namespace quadrobust {
namespace {

SampledDisturbanceParams ramp_series() {
  SampledDisturbanceParams p;
  p.time = Eigen::Vector3d(0.0, 1.0, 3.0);
  p.values.resize(3, 6);
  for (int i = 0; i < 3; ++i) {
    for (int c = 0; c < 6; ++c) p.values(i, c) = (c + 1) * p.time(i) * p.time(i);
  }
  return p;
}

TEST(SampledDisturbance, LinearBetweenSamplesZeroOutside) {
  SampledDisturbance d(ramp_series());
  EXPECT_EQ(d.at(-0.1), Vector6d::Zero());
  EXPECT_EQ(d.at(3.0 + 1e-9), Vector6d::Zero());
  for (int c = 0; c < 6; ++c) {
    EXPECT_DOUBLE_EQ(d.at(0.5)(c), (c + 1) * 0.5);          // between 0 and 1
    EXPECT_DOUBLE_EQ(d.at(2.0)(c), (c + 1) * (1.0 + 4.0));  // between 1 (1) and 3 (9): 5
    EXPECT_DOUBLE_EQ(d.at(3.0)(c), (c + 1) * 9.0);
  }
}

TEST(SampledDisturbance, OrderOfQueriesDoesNotMatter) {
  SampledDisturbanceParams p;
  const int n = 5000;
  p.time.resize(n);
  p.values.resize(n, 6);
  for (int i = 0; i < n; ++i) {
    p.time(i) = 0.01 * i + 1e-4 * std::sin(i);
    p.values.row(i).setConstant(std::cos(0.37 * i));
  }
  SampledDisturbance forward(p), scattered(p);
  std::vector<double> probes;
  for (int k = 0; k < 4000; ++k) probes.push_back(0.012345 * k);
  std::vector<Vector6d> in_order;
  for (double t : probes) in_order.push_back(forward.at(t));
  // the same probes backwards and in a jumping order give the same values, to the bit
  for (int k = 3999; k >= 0; k -= 7) EXPECT_EQ(scattered.at(probes[k]), in_order[k]) << k;
}

TEST(SampledDisturbance, ConstantStretchStaysExact) {
  SampledDisturbanceParams p;
  p.time = Eigen::Vector2d(0.0, 10.0);
  p.values.resize(2, 6);
  p.values.row(0) << 0.1, -0.2, 0.3, 1e-3, -7.0, 1.0 / 3.0;
  p.values.row(1) = p.values.row(0);
  SampledDisturbance d(p);
  for (double t = 0.0; t <= 10.0; t += 0.0137) EXPECT_EQ(d.at(t), p.values.row(0).transpose());
}

TEST(SampledDisturbance, BadSamplesAreNamed) {
  SampledDisturbanceParams p = ramp_series();
  p.time(2) = 1.0;
  EXPECT_INVALID(p.validate(), "SampledDisturbanceParams.time[2] (1) must be > time[1]");
  p = ramp_series();
  p.values(1, 4) = NAN;
  EXPECT_INVALID(p.validate(), "SampledDisturbanceParams.values[1, 4] (nan)");
  p = ramp_series();
  p.values.conservativeResize(2, 6);
  EXPECT_INVALID(p.validate(), "SampledDisturbanceParams.values has 2 rows");
  SampledDisturbanceParams one;
  one.time = Eigen::VectorXd::Zero(1);
  one.values = RowMatrix<6>::Zero(1, 6);
  EXPECT_INVALID(SampledDisturbance{one}, "needs 0 (no sampled disturbance) or at least 2");
  EXPECT_NO_THROW(SampledDisturbanceParams{}.validate());  // empty: none
}

}  // namespace
}  // namespace quadrobust
