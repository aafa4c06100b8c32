// PeriodicDisturbance / HarmonicSeries: the rotation recurrence against direct sine
// sums, the thesis presets (eq 8.1, 8.2), composition and validation.
#include "quadrobust/environment/periodic_disturbance.hpp"

#include <gtest/gtest.h>

#include "expect_invalid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "quadrobust/common/gaussian_source.hpp"

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;


// Direct sum with one sin/cos per harmonic at the phase theta = w0 t (the same double
// the recurrence starts from). j theta is formed exactly as hi + lo (fma), so the
// reference carries no extra rounding of the argument; any double-precision
// evaluation of sin(j w0 t) inherits the rounding of w0 t itself (~eps w0 t).
double direct_sum(double w0, const std::vector<double>& a, const std::vector<double>& phi, double t) {
  const double theta = w0 * t;
  double sum = 0.0;
  for (std::size_t j = 0; j < a.size(); ++j) {
    const double m = static_cast<double>(j + 1);
    const double hi = m * theta;
    const double lo = std::fma(m, theta, -hi);
    const double s = std::sin(hi) + lo * std::cos(hi);
    const double c = std::cos(hi) - lo * std::sin(hi);
    const double p = phi.empty() ? 0.0 : phi[j];
    sum += a[j] * (s * std::cos(p) + c * std::sin(p));
  }
  return sum;
}

// Sample times spread over [0, span] s from a fixed seed, plus the ends.
std::vector<double> sample_times(double span, int n) {
  GaussianSource rng(99);
  std::vector<double> t{0.0, span};
  for (int i = 0; i < n; ++i) t.push_back(span * rng.uniform_open());
  return t;
}

TEST(PeriodicDisturbance, ThesisPositionPresetIsEq81OnXYZ) {
  const PeriodicDisturbance d = PeriodicDisturbance::thesis_position();
  const std::vector<double> ones(10, 1.0);
  double worst = 0.0;
  for (double t : sample_times(1000.0, 100000)) {
    const Vector6d v = d.evaluate(t);
    const double ref = direct_sum(15.0, ones, {}, t);
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(v(c) - ref));
    for (int c = 3; c < 6; ++c) ASSERT_EQ(v(c), 0.0);
  }
  EXPECT_LT(worst, 1e-12);
  std::printf("eq 8.1 preset vs direct sum over 1000 s: max |error| = %.3g\n", worst);
}

TEST(PeriodicDisturbance, ThesisAttitudePresetIsEq82OnPhiThetaPsi) {
  const PeriodicDisturbance d = PeriodicDisturbance::thesis_attitude();
  const std::vector<double> twos(5, 2.0);
  const double w0 = 2.0 * kPi * 15.0;
  double worst = 0.0;
  for (double t : sample_times(1000.0, 100000)) {
    const Vector6d v = d.evaluate(t);
    const double ref = direct_sum(w0, twos, {}, t);
    for (int c = 0; c < 3; ++c) ASSERT_EQ(v(c), 0.0);
    for (int c = 3; c < 6; ++c) worst = std::max(worst, std::abs(v(c) - ref));
  }
  EXPECT_LT(worst, 1e-12);
  std::printf("eq 8.2 preset vs direct sum over 1000 s: max |error| = %.3g\n", worst);
}

TEST(PeriodicDisturbance, PresetsMatchTheNaiveFormulaOverTheFirstSecond) {
  // Literally sum_j sin(15 j t) and sum_j 2 sin(2 pi 15 j t) in double, where the
  // argument rounding (~eps * 75 * 2 pi * t) is still far below 1e-12.
  const PeriodicDisturbance d = PeriodicDisturbance::thesis();
  for (int i = 0; i <= 10000; ++i) {
    const double t = 1e-4 * i;
    double pos = 0.0, att = 0.0;
    for (int j = 1; j <= 10; ++j) pos += std::sin(15.0 * j * t);
    for (int j = 1; j <= 5; ++j) att += 2.0 * std::sin(2.0 * kPi * 15.0 * j * t);
    const Vector6d v = d.evaluate(t);
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(v(c), pos, 1e-12) << "t " << t;
    for (int c = 3; c < 6; ++c) ASSERT_NEAR(v(c), att, 1e-12) << "t " << t;
  }
}

TEST(HarmonicSeries, ManyHarmonicsWithPhasesMatchTheDirectSum) {
  GaussianSource rng(5);
  HarmonicSeries s;
  s.fundamental = 3.7;
  for (int j = 0; j < 40; ++j) {
    s.amplitudes.push_back(rng.standard_normal());
    s.phases.push_back(6.0 * rng.uniform_open() - 3.0);
  }
  PeriodicDisturbance d;
  d.add_series(4, s, 1.0);
  double scale = 0.0;
  for (double a : s.amplitudes) scale += std::abs(a);
  for (double t : sample_times(500.0, 20000)) {
    const double ref = direct_sum(s.fundamental, s.amplitudes, s.phases, t);
    ASSERT_NEAR(d.evaluate(t)(4), ref, 1e-13 * scale) << "t " << t;
    ASSERT_NEAR(s.evaluate(t), ref, 1e-13 * scale) << "t " << t;
  }
}

TEST(PeriodicDisturbance, SumOfSinesAndAddSineMatchTheFormula) {
  const PeriodicDisturbance d =
      PeriodicDisturbance::sum_of_sines(2, {0.5, -1.5, 2.0}, {1.0, 7.3, 40.0}, {0.1, 0.0, -2.0});
  PeriodicDisturbance e;
  e.add_sine(2, 0.5, 1.0, 0.1).add_sine(2, -1.5, 7.3).add_sine(2, 2.0, 40.0, -2.0);
  for (double t : sample_times(20.0, 1000)) {
    const double ref = 0.5 * std::sin(1.0 * t + 0.1) - 1.5 * std::sin(7.3 * t) +
                       2.0 * std::sin(40.0 * t - 2.0);
    const Vector6d v = d.evaluate(t);
    EXPECT_NEAR(v(2), ref, 1e-12);
    EXPECT_EQ(v.norm(), std::abs(v(2)));
    EXPECT_EQ(e.evaluate(t), v);
  }
  EXPECT_EQ(d, e);
}

TEST(PeriodicDisturbance, CompositionAddsAndThesisIsBothEquations) {
  const PeriodicDisturbance pos = PeriodicDisturbance::thesis_position();
  const PeriodicDisturbance att = PeriodicDisturbance::thesis_attitude();
  Vector6d offset;
  offset << 0.1, -0.2, 0.3, 0.0, 0.5, -0.6;
  const PeriodicDisturbance all = PeriodicDisturbance::thesis() + PeriodicDisturbance::constant(offset);
  EXPECT_EQ(all.series().size(), 2u);
  EXPECT_EQ(all.gains().cols(), 2);
  for (double t : sample_times(10.0, 500)) {
    EXPECT_LT((all.evaluate(t) - (pos.evaluate(t) + att.evaluate(t) + offset)).cwiseAbs().maxCoeff(), 1e-14);
  }
  EXPECT_EQ(PeriodicDisturbance::constant(offset).evaluate(123.4), offset);
  EXPECT_EQ(PeriodicDisturbance().evaluate(1.0), Vector6d::Zero());
  PeriodicDisturbance twice = pos;
  twice += twice;
  EXPECT_NEAR(twice.evaluate(0.3)(0), 2.0 * pos.evaluate(0.3)(0), 1e-14);
}

TEST(PeriodicDisturbance, EvaluateSeriesStacksEvaluate) {
  const PeriodicDisturbance d = PeriodicDisturbance::thesis();
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(257, 0.0, 2.0);
  const RowMatrix<6> out = d.evaluate_series(t);
  ASSERT_EQ(out.rows(), 257);
  for (Eigen::Index k = 0; k < t.size(); ++k) EXPECT_EQ(out.row(k).transpose(), d.evaluate(t(k)));
  EXPECT_EQ(d.evaluate_series(Eigen::VectorXd(0)).rows(), 0);
}

TEST(PeriodicDisturbance, BadInputsThrowNamingTheField) {
  EXPECT_INVALID((HarmonicSeries{0.0, {1.0}, {}}.validate()), "HarmonicSeries.fundamental (0) must be finite and > 0");
  EXPECT_INVALID((HarmonicSeries{-2.0, {1.0}, {}}.validate()), "HarmonicSeries.fundamental (-2)");
  EXPECT_INVALID((HarmonicSeries{NAN, {1.0}, {}}.validate()), "HarmonicSeries.fundamental (nan)");
  EXPECT_INVALID((HarmonicSeries{1.0, {1.0, NAN}, {}}.validate()), "HarmonicSeries.amplitudes[1] (nan) must be finite");
  EXPECT_INVALID((HarmonicSeries{1.0, {1.0, 2.0}, {0.0, INFINITY}}.validate()), "HarmonicSeries.phases[1] (inf)");
  EXPECT_INVALID((HarmonicSeries{1.0, {1.0, 2.0}, {0.0}}.validate()),
                 "HarmonicSeries.phases (size 1) must be empty or have the size of amplitudes (2)");
  EXPECT_INVALID(HarmonicSeries::sine(1.0, -3.0), "HarmonicSeries.fundamental (-3)");

  PeriodicDisturbance d;
  EXPECT_INVALID(d.add_sine(6, 1.0, 1.0), "PeriodicDisturbance.channel (6) must be within [0, 5]");
  EXPECT_INVALID(d.add_sine(-1, 1.0, 1.0), "PeriodicDisturbance.channel (-1)");
  EXPECT_INVALID(d.add_sine(0, NAN, 1.0), "PeriodicDisturbance.amplitude (nan)");
  EXPECT_INVALID(d.add_sine(0, 1.0, 0.0), "PeriodicDisturbance.frequency (0) must be finite and > 0");
  EXPECT_INVALID(d.add_sine(0, 1.0, 1.0, INFINITY), "PeriodicDisturbance.phase (inf)");
  EXPECT_INVALID(d.add_series(0, HarmonicSeries{1.0, {1.0}, {}}, NAN), "PeriodicDisturbance.gain (nan)");
  EXPECT_INVALID(d.add_offset(Vector6d::Constant(NAN)), "PeriodicDisturbance.offset[0] (nan)");
  EXPECT_EQ(d.series().size(), 0u);  // failed builders leave it untouched

  PeriodicDisturbance::GainMatrix gains = PeriodicDisturbance::GainMatrix::Ones(6, 2);
  EXPECT_INVALID(PeriodicDisturbance({HarmonicSeries{}}, gains),
                 "PeriodicDisturbance.gains (6 x 2) must have one column per series (1)");
  gains(3, 1) = NAN;
  EXPECT_INVALID(PeriodicDisturbance({HarmonicSeries{}, HarmonicSeries{}}, gains),
                 "PeriodicDisturbance.gains(3, 1) (nan)");
  EXPECT_INVALID(PeriodicDisturbance({HarmonicSeries{}, HarmonicSeries{0.0, {}, {}}},
                                     PeriodicDisturbance::GainMatrix::Ones(6, 2)),
                 "PeriodicDisturbance.series[1]: HarmonicSeries.fundamental (0)");
  EXPECT_INVALID(PeriodicDisturbance::sum_of_sines(1, {1.0, 2.0}, {1.0}),
                 "PeriodicDisturbance.frequencies (size 1) must have the size of amplitudes (2)");
  EXPECT_INVALID(PeriodicDisturbance::sum_of_sines(1, {1.0, 2.0}, {1.0, -1.0}),
                 "PeriodicDisturbance.frequencies[1] (-1)");
  EXPECT_INVALID(PeriodicDisturbance::sum_of_sines(1, {1.0}, {1.0}, {0.0, 1.0}), "PeriodicDisturbance.phases (size 2)");
  EXPECT_INVALID(PeriodicDisturbance::sum_of_sines(9, {1.0}, {1.0}), "PeriodicDisturbance.channel (9)");
}

}  // namespace
}  // namespace quadrobust
