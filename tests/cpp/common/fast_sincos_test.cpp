// fast_sincos against the standard library over the ranges the simulator uses
// (Euler angles, periodic-disturbance phases up to ~1e5 rad) and beyond.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/gaussian_source.hpp"

namespace quadrobust {
namespace {

TEST(FastSincos, AgreesWithStdWithinAFewUlp) {
  GaussianSource g(3);
  double worst = 0.0;
  for (double scale : {1e-8, 0.1, 1.0, 3.2, 100.0, 1e4, 9e5}) {
    for (int i = 0; i < 200000; ++i) {
      const double x = scale * (2.0 * g.uniform_open() - 1.0);
      double s, c;
      fast_sincos(x, s, c);
      worst = std::max({worst, std::abs(s - std::sin(x)), std::abs(c - std::cos(x))});
    }
  }
  RecordProperty("worst_abs_error", std::to_string(worst));
  EXPECT_LT(worst, 4.0 * std::numeric_limits<double>::epsilon());
}

TEST(FastSincos, QuadrantBoundariesAndSpecialValues) {
  for (int k = -8; k <= 8; ++k) {
    const double x = k * M_PI / 4.0;
    double s, c;
    fast_sincos(x, s, c);
    EXPECT_NEAR(s, std::sin(x), 1e-15) << x;
    EXPECT_NEAR(c, std::cos(x), 1e-15) << x;
  }
  double s, c;
  fast_sincos(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
  fast_sincos(std::nan(""), s, c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  fast_sincos(3e7, s, c);  // beyond the reduction's range: the standard library
  EXPECT_EQ(s, std::sin(3e7));
}

}  // namespace
}  // namespace quadrobust
