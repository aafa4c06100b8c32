// The ziggurat normal source against the normal distribution: moments, tail
// mass, a chi-square goodness of fit, and reproducibility.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "quadrobust/common/gaussian_source.hpp"

namespace quadrobust {
namespace {

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(GaussianSource, MomentsMatchStandardNormal) {
  GaussianSource g(42);
  const int n = 4'000'000;
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = g.standard_normal();
    s1 += x;
    s2 += x * x;
    s3 += x * x * x;
    s4 += x * x * x * x;
  }
  const double mean = s1 / n, var = s2 / n - mean * mean;
  // Standard errors of the sample moments of N(0,1): mean 1/sqrt(n), var sqrt(2/n),
  // third moment sqrt(15/n), fourth sqrt(96/n). Allow 5 standard errors.
  EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(s3 / n, 0.0, 5.0 * std::sqrt(15.0 / n));
  EXPECT_NEAR(s4 / n, 3.0, 5.0 * std::sqrt(96.0 / n));
}

TEST(GaussianSource, ChiSquareAgainstNormalCdfIncludingTails) {
  // 60 equal-width bins on [-4.5, 4.5] plus two tail bins; the ziggurat's base
  // strip and tail (|x| > 3.654) and its wedges are all exercised.
  GaussianSource g(7, 3);
  const int n = 4'000'000, bins = 60;
  const double lo = -4.5, hi = 4.5, width = (hi - lo) / bins;
  std::vector<long> count(bins + 2, 0);
  for (int i = 0; i < n; ++i) {
    const double x = g.standard_normal();
    const int b = x < lo ? 0 : x >= hi ? bins + 1 : 1 + static_cast<int>((x - lo) / width);
    ++count[b];
  }
  double chi2 = 0.0;
  for (int b = 0; b < bins + 2; ++b) {
    const double a = b == 0 ? -INFINITY : lo + (b - 1) * width;
    const double c = b == bins + 1 ? INFINITY : lo + b * width;
    const double expected = n * (normal_cdf(c) - normal_cdf(a));
    chi2 += (count[b] - expected) * (count[b] - expected) / expected;
  }
  // 61 degrees of freedom: mean 61, std 11; 110 is beyond the 99.99th percentile.
  EXPECT_LT(chi2, 110.0);
  // The tail beyond the ziggurat's r = 3.654 holds 2 * (1 - Phi(3.654)) = 2.58e-4 of the mass.
  long beyond = 0;
  GaussianSource h(9);
  for (int i = 0; i < n; ++i) beyond += std::abs(h.standard_normal()) > 3.6541528853610088;
  const double p = 2.0 * (1.0 - normal_cdf(3.6541528853610088));
  EXPECT_NEAR(static_cast<double>(beyond) / n, p, 5.0 * std::sqrt(p / n));
}

TEST(GaussianSource, SameSeedSameSeriesOtherSeedOrStreamDiffers) {
  GaussianSource a(123), b(123), c(124), d(123, 1);
  bool differs_seed = false, differs_stream = false;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.standard_normal();
    EXPECT_EQ(x, b.standard_normal());
    differs_seed |= x != c.standard_normal();
    differs_stream |= x != d.standard_normal();
  }
  EXPECT_TRUE(differs_seed);
  EXPECT_TRUE(differs_stream);
  a.reseed(123);
  GaussianSource fresh(123);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.standard_normal(), fresh.standard_normal());
}

TEST(GaussianSource, UniformIsInsideTheOpenUnitInterval) {
  GaussianSource g(5);
  double lo = 1.0, hi = 0.0, sum = 0.0;
  const int n = 1'000'000;
  for (int i = 0; i < n; ++i) {
    const double u = g.uniform_open();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  EXPECT_GT(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_NEAR(sum / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
}

}  // namespace
}  // namespace quadrobust
