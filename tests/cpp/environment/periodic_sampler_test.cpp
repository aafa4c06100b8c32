// The grid sampler equals direct evaluation over long runs (phasor rotation with
// periodic re-anchoring does not drift).
#include <gtest/gtest.h>

#include <cmath>

#include "expect_invalid.hpp"
#include "quadrobust/environment/periodic_sampler.hpp"

namespace quadrobust {
namespace {

TEST(PeriodicSampler, MatchesDirectEvaluationOverAMillionPoints) {
  PeriodicDisturbance d = PeriodicDisturbance::thesis();
  d.add_sine(2, 0.3, 7.7, 0.4);
  const double spacing = 5e-4;  // half of a 1 kHz control step
  PeriodicSampler sampler(d, spacing);
  double worst = (sampler.value() - d.evaluate(0.0)).cwiseAbs().maxCoeff();
  for (long n = 1; n <= 1'000'000; ++n) {  // 500 s
    const Vector6d& v = sampler.advance();
    if (n % 997 == 0 || n % 1024 == 1023) {
      worst = std::max(worst, (v - d.evaluate(static_cast<double>(n) * spacing)).cwiseAbs().maxCoeff());
    }
  }
  // The reference itself is the less accurate one at large t: rounding w0 t (up to
  // 94 rad/s * 500 s = 4.7e4 rad) costs eps w0 t per radian of phase, times j |a_j| per
  // harmonic. Bound that, with a factor 4, over every series of the channel sum.
  double bound = 0.0;
  const double t_max = 1'000'000 * spacing;
  for (const HarmonicSeries& series : d.series()) {
    double weighted = 0.0;
    for (std::size_t j = 0; j < series.amplitudes.size(); ++j) {
      weighted += static_cast<double>(j + 1) * std::abs(series.amplitudes[j]);
    }
    bound += 4.0 * 2.220446049250313e-16 * series.fundamental * t_max * weighted;
  }
  RecordProperty("worst", std::to_string(worst));
  RecordProperty("bound", std::to_string(bound));
  EXPECT_LT(worst, bound);
  EXPECT_LT(bound, 2e-9);  // the test stays meaningful: far below the 10 m/s^2 amplitudes
  EXPECT_EQ(sampler.index(), 1'000'000);
}

TEST(PeriodicSampler, RejectsNonPositiveSpacing) {
  const PeriodicDisturbance d = PeriodicDisturbance::thesis();
  EXPECT_INVALID(PeriodicSampler(d, 0.0), "PeriodicSampler.spacing");
}

TEST(PeriodicSampler, RejectsHarmonicsAboveTheGridNyquistFrequency) {
  // Eq 8.2's top harmonic is 5 * 2 pi 15 = 471 rad/s; on the 1 kHz loop's RK4 stage grid
  // (spacing 0.5 ms, Nyquist 6283 rad/s) it is resolved, on a 10 ms loop (spacing 5 ms,
  // Nyquist 628 rad/s) still, on a 20 ms loop (Nyquist 314 rad/s) it would be aliased.
  const PeriodicDisturbance d = PeriodicDisturbance::thesis();
  EXPECT_NO_THROW(PeriodicSampler(d, 0.5e-3));
  EXPECT_NO_THROW(d.validate_sampling(5e-3));
  EXPECT_INVALID(d.validate_sampling(10e-3), "PeriodicDisturbance.series[1].fundamental (94.24777960769379)");
  EXPECT_INVALID(PeriodicSampler(d, 10e-3), "below the Nyquist frequency pi / spacing");
  // A fundamental of 1e300 rad/s is finite and positive, but samples nothing but aliases.
  const PeriodicDisturbance fast({HarmonicSeries::sine(1.0, 1e300)}, PeriodicDisturbance::GainMatrix::Ones(6, 1));
  EXPECT_INVALID(PeriodicSampler(fast, 0.5e-3), "PeriodicDisturbance.series[0].fundamental (1e+300)");
  // A series without harmonics and the constant disturbance sample at any spacing.
  EXPECT_NO_THROW(PeriodicSampler(PeriodicDisturbance::constant(Vector6d::Ones()), 1.0));
}

}  // namespace
}  // namespace quadrobust
