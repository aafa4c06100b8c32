// design_summary against direct evaluation of the analytic response.
#include "quadrobust/filters/q_filter_design.hpp"

#include <gtest/gtest.h>

#include "expect_invalid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<QFilterParams> designs() {
  std::vector<QFilterParams> out;
  QFilterParams p;  // classical DOB
  out.push_back(p);
  p.n_bandpass = 5;
  p.bandwidth = 20.0;
  out.push_back(p);  // thesis, Table 8.5 2 sigma = 20
  p.bandwidth = 30.0;
  p.lower_corner_floor = 1.0;
  out.push_back(p);  // thesis, Table 8.5 2 sigma = 30 (floor)
  p.lower_corner_floor = 0.0;
  p.bandwidth = 20.0;
  p.kind = QFilterKind::notch;
  out.push_back(p);
  p.fundamental = 2.0 * kPi * 15.0;
  out.push_back(p);
  p.kind = QFilterKind::binomial;
  p.order = 3;
  out.push_back(p);
  return out;
}

TEST(QFilterDesign, MaxGainMatchesAnIndependentDenseSearch) {
  for (const QFilterParams& p : designs()) {
    const QFilterDesign d = design_summary(p);
    // Independent search: 200000 log points over 1e-4 .. 1e5 rad/s plus 0, then a
    // linear grid of 20001 points over the two cells around the best point.
    constexpr int kPoints = 200000;
    const double ratio = std::pow(1e9, 1.0 / (kPoints - 1));
    double best = std::abs(q_filter_response(p, 0.0));
    double best_w = 0.0;
    for (int i = 0; i < kPoints; ++i) {
      const double w = 1e-4 * std::pow(ratio, i);
      const double m = std::abs(q_filter_response(p, w));
      if (m > best) {
        best = m;
        best_w = w;
      }
    }
    const double lo = best_w / ratio;
    const double hi = best_w * ratio;
    for (int i = 0; i <= 20000; ++i) {
      best = std::max(best, std::abs(q_filter_response(p, lo + (hi - lo) * i / 20000.0)));
    }
    EXPECT_GE(d.max_gain, best * (1.0 - 1e-12)) << to_string(p.kind) << " N " << p.n_bandpass;
    EXPECT_NEAR(d.max_gain, best, 1e-9 * best);
    EXPECT_DOUBLE_EQ(d.max_gain, std::abs(q_filter_response(p, d.max_gain_frequency)));
    std::printf("  %-8s N=%d 2s=%g w0=%.1f: max|Q| %.4f at %.2f rad/s, |1-Q| at 0.1g %.4f, "
                "harmonic 1..3: %.3g %.3g %.3g\n",
                std::string(to_string(p.kind)).c_str(), p.n_bandpass, p.bandwidth, p.fundamental,
                d.max_gain, d.max_gain_frequency, d.low_frequency_sensitivity,
                d.harmonic_sensitivity(0), d.harmonic_sensitivity(1), d.harmonic_sensitivity(2));
  }
}

TEST(QFilterDesign, SensitivitiesAreDirectEvaluations) {
  for (const QFilterParams& p : designs()) {
    const QFilterDesign d = design_summary(p, 7, 0.0);
    ASSERT_EQ(d.harmonic_frequencies.size(), 7);
    ASSERT_EQ(d.harmonic_sensitivity.size(), 7);
    for (int i = 0; i < 7; ++i) {
      const double w = (i + 1) * p.fundamental;
      EXPECT_DOUBLE_EQ(d.harmonic_frequencies(i), w);
      EXPECT_NEAR(d.harmonic_sensitivity(i), std::abs(1.0 - q_filter_response(p, w)), 1e-14);
    }
    EXPECT_DOUBLE_EQ(d.low_frequency, 0.1 * p.cutoff);
    EXPECT_NEAR(d.low_frequency_sensitivity, std::abs(1.0 - q_filter_response(p, 0.1 * p.cutoff)),
                1e-14);
    const QFilterDesign e = design_summary(p, 0, 0.25);
    EXPECT_EQ(e.harmonic_frequencies.size(), 0);
    EXPECT_DOUBLE_EQ(e.low_frequency, 0.25);
    EXPECT_NEAR(e.low_frequency_sensitivity, std::abs(1.0 - q_filter_response(p, 0.25)), 1e-14);
  }
  // The notch's harmonics are rejected exactly (first N), the classical DOB's barely.
  QFilterParams notch;
  notch.kind = QFilterKind::notch;
  notch.n_bandpass = 5;
  const QFilterDesign d = design_summary(notch, 6);
  for (int i = 0; i < 5; ++i) EXPECT_LT(d.harmonic_sensitivity(i), 1e-12);
  EXPECT_GT(d.harmonic_sensitivity(5), 0.5);
}

TEST(QFilterDesign, Validation) {
  QFilterParams p;
  EXPECT_INVALID(design_summary(p, -1), "design_summary.n_harmonics (-1)");
  // Bounded like QFilterParams.n_bandpass (2^31 - 1 harmonics used to exhaust memory).
  EXPECT_NO_THROW(design_summary(p, QFilterParams::kMaxBands));
  EXPECT_INVALID(design_summary(p, 2147483647), "design_summary.n_harmonics (2147483647) must be within [0, 1000]");
  QFilterParams far = p;
  far.fundamental = 1e306;  // 1e2 x 10 harmonics of it overflows
  EXPECT_INVALID(design_summary(far), "design_summary.frequency range (inf)");
  EXPECT_INVALID(design_summary(p, 3, -1.0), "design_summary.low_frequency (-1)");
  p.bandwidth = -1.0;
  EXPECT_INVALID(design_summary(p), "QFilterParams.bandwidth (-1)");
}

}  // namespace
}  // namespace quadrobust
