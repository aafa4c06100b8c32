// QFilter: the modal realisation against the defining formulas, the first-order-hold
// discretisation against the analytic response, the time-domain filter against
// discrete_response, steady states, the derivative filter, and validation.
#include "quadrobust/filters/q_filter.hpp"

#include <gtest/gtest.h>

#include "expect_invalid.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace quadrobust {
namespace {

using cd = std::complex<double>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 1e-3;

struct Preset {
  std::string name;
  QFilterParams params;
};

QFilterParams thesis(int n, double bandwidth, double w0 = 15.0, double floor = 0.0) {
  QFilterParams p;
  p.kind = QFilterKind::thesis;
  p.cutoff = 10.0;
  p.fundamental = w0;
  p.n_bandpass = n;
  p.bandwidth = bandwidth;
  p.lower_corner_floor = floor;
  return p;
}

QFilterParams notch(int n, double bandwidth, double w0 = 15.0) {
  QFilterParams p = thesis(n, bandwidth, w0);
  p.kind = QFilterKind::notch;
  return p;
}

QFilterParams binomial(int k, double cutoff = 10.0) {
  QFilterParams p;
  p.kind = QFilterKind::binomial;
  p.cutoff = cutoff;
  p.order = k;
  return p;
}

// Table 8.4/8.5 designs on eq 8.1's w0 = 15 rad/s (2 sigma = 30 puts band 1's lower
// corner at 0, so those need a floor; 1 rad/s is our choice), the notch and binomial
// alternatives, and attitude-like designs on eq 8.2's w0 = 2 pi 15 rad/s.
std::vector<Preset> presets() {
  const double w_att = 2.0 * kPi * 15.0;
  return {
      {"thesis N=0", thesis(0, 20.0)},
      {"thesis N=3 2s=20", thesis(3, 20.0)},
      {"thesis N=5 2s=20", thesis(5, 20.0)},
      {"thesis N=3 2s=30 floor=1", thesis(3, 30.0, 15.0, 1.0)},
      {"thesis N=5 2s=30 floor=1", thesis(5, 30.0, 15.0, 1.0)},
      {"notch N=5 2s=20", notch(5, 20.0)},
      {"notch N=5 2s=2", notch(5, 2.0)},
      {"binomial k=1", binomial(1)},
      {"binomial k=2", binomial(2)},
      {"binomial k=3", binomial(3)},
      {"binomial k=4", binomial(4)},
      {"attitude thesis N=5 2s=20", thesis(5, 20.0, w_att)},
      {"attitude thesis N=5 2s=30", thesis(5, 30.0, w_att)},
      {"attitude notch N=5 2s=20", notch(5, 20.0, w_att)},
      {"attitude notch N=5 2s=30", notch(5, 30.0, w_att)},
  };
}

/// omega grid: log-spaced from 1e-3 to omega_max plus every harmonic below omega_max.
std::vector<double> omega_grid(const QFilterParams& p, double omega_max, int points = 3000) {
  std::vector<double> w;
  for (int i = 0; i < points; ++i) {
    w.push_back(1e-3 * std::pow(omega_max / 1e-3, static_cast<double>(i) / (points - 1)));
  }
  for (int i = 1; i <= std::max(p.n_bandpass, 1); ++i) {
    if (i * p.fundamental < omega_max) w.push_back(i * p.fundamental);
  }
  return w;
}

// ------------------------------------------------------------------ DC and bands

TEST(QFilter, UnitDcGainForEveryKindAndN) {
  for (QFilterKind kind : {QFilterKind::thesis, QFilterKind::notch, QFilterKind::binomial}) {
    for (int n = 0; n <= 8; ++n) {
      QFilterParams p = thesis(n, 20.0);
      p.kind = kind;
      p.order = n + 1;
      const QFilter q(p, kDt);
      SCOPED_TRACE(std::string(to_string(kind)) + " n=" + std::to_string(n));
      EXPECT_EQ(q.response(0.0), cd(1.0, 0.0));
      EXPECT_NEAR(std::abs(q.realised_response(0.0) - 1.0), 0.0, 1e-12);
      EXPECT_NEAR(std::abs(q.discrete_response(0.0) - 1.0), 0.0, 1e-12);
    }
  }
}

TEST(QFilter, EveryBandPassTermIsZeroAtDc) {
  for (const auto& p : {thesis(5, 20.0), thesis(5, 30.0, 15.0, 1.0), thesis(8, 10.0, 40.0)}) {
    const QFilter q(p, kDt);
    EXPECT_EQ(q.band_response(0, 0.0), cd(1.0, 0.0));  // the low-pass
    for (int i = 1; i <= p.n_bandpass; ++i) {
      EXPECT_EQ(q.band_response(i, 0.0), cd(0.0, 0.0)) << "band " << i;
      // and each band-pass peaks between its corners
      const double centre = i * p.fundamental;
      EXPECT_GT(std::abs(q.band_response(i, centre)), std::abs(q.band_response(i, 0.01 * centre)));
    }
    // The bank sums to Q.
    for (double w : {0.3, 7.0, 15.0, 44.0, 300.0}) {
      cd sum = 0.0;
      for (int i = 0; i <= p.n_bandpass; ++i) sum += q.band_response(i, w);
      EXPECT_NEAR(std::abs(sum - q.response(w)), 0.0, 1e-14);
    }
  }
  EXPECT_INVALID(QFilter(thesis(3, 20.0), kDt).band_response(4, 1.0), "band");
  EXPECT_INVALID(QFilter(notch(3, 20.0), kDt).band_response(1, 1.0), "kind thesis");
}

// ------------------------------------------------------------------ realisation

TEST(QFilter, PolesAreStableInBothDomains) {
  for (const auto& [name, p] : presets()) {
    for (bool derivative : {false, true}) {
      const QFilter q(p, kDt, derivative);
      const Eigen::VectorXcd s = q.poles();
      const Eigen::VectorXcd z = q.discrete_poles();
      ASSERT_EQ(s.size(), q.order()) << name;
      ASSERT_EQ(z.size(), q.order()) << name;
      for (Eigen::Index i = 0; i < s.size(); ++i) {
        EXPECT_LT(s(i).real(), 0.0) << name << " pole " << s(i);
        EXPECT_LT(std::abs(z(i)), 1.0) << name << " discrete pole " << z(i);
        EXPECT_NEAR(std::abs(z(i) - std::exp(s(i) * kDt)), 0.0, 1e-15) << name;
      }
    }
  }
}

TEST(QFilter, OrderCountsMergedModes) {
  EXPECT_EQ(QFilter(thesis(0, 20.0), kDt).order(), 1);
  EXPECT_EQ(QFilter(thesis(5, 20.0), kDt).order(), 11);
  // 2 sigma = 30, w0 = 15: a_1 = b_3 = 30, a_2 = b_4 = 45, a_3 = b_5 = 60 cancel;
  // left: g = 10, a_4 = 75, a_5 = 90, b_1 = floor = 1, b_2 = 15.
  EXPECT_EQ(QFilter(thesis(5, 30.0, 15.0, 1.0), kDt).order(), 5);
  EXPECT_EQ(QFilter(notch(5, 20.0), kDt).order(), 11);
  EXPECT_EQ(QFilter(binomial(4), kDt).order(), 4);
  EXPECT_EQ(QFilter(binomial(4), kDt, true).order(), 4);
}

TEST(QFilter, RealisationMatchesDefiningFormula) {
  for (const auto& [name, p] : presets()) {
    for (bool derivative : {false, true}) {
      const QFilter q(p, kDt, derivative);
      double worst = 0.0;
      for (double w : omega_grid(p, 1e5)) {
        const cd ref = q.response(w);
        const double scale = std::max(1.0, std::abs(ref)) * (derivative ? std::max(1.0, w) : 1.0);
        worst = std::max(worst, std::abs(q.realised_response(w) - ref) / scale);
      }
      EXPECT_LT(worst, 1e-12) << name << (derivative ? " (derivative)" : "");
    }
  }
}

// ------------------------------------------------------------------ discretisation accuracy

// Norm: |Q_d - Q| <= 0.01 max(1, |Q|). The Q filter reconstructs a disturbance, so
// its error matters in units of the disturbance it passes: Q ~ 1 in the passband,
// where an absolute 1 % of the unit gain is the natural yardstick; in the stop band
// |Q| << 1 and a relative bound would demand accuracy nobody needs (and no
// discretisation gives near Nyquist); where |Q| > 1 (peaking) it becomes relative.
// For the derivative filter the ideal is j omega Q, so the same norm is applied to
// (D_d - D)/(j omega): |D_d - D| <= 0.01 omega max(1, |Q|).
TEST(QFilter, DiscreteResponseWithinOnePercentBelowATenthOfNyquist) {
  const double omega_max = 0.1 * kPi / kDt;
  double worst_q = 0.0;
  double worst_d = 0.0;
  for (const auto& [name, p] : presets()) {
    for (bool derivative : {false, true}) {
      const QFilter q(p, kDt, derivative);
      double worst = 0.0;
      double at = 0.0;
      for (double w : omega_grid(p, omega_max)) {
        const cd qc = q_filter_response(p, w);
        const double scale = 0.01 * std::max(1.0, std::abs(qc)) * (derivative ? w : 1.0);
        const double e = std::abs(q.discrete_response(w) - q.response(w)) / scale;
        if (e > worst) {
          worst = e;
          at = w;
        }
      }
      EXPECT_LE(worst, 1.0) << name << (derivative ? " (derivative)" : "") << " at " << at;
      // worst is the error in percent of max(1, |Q|) (times omega for the derivative).
      std::printf("  %-28s %s worst error %.3f %% at %.1f rad/s\n", name.c_str(),
                  derivative ? "sQ" : "Q ", worst, at);
      (derivative ? worst_d : worst_q) = std::max(derivative ? worst_d : worst_q, worst);
    }
  }
  std::printf("worst |Qd - Q| / max(1,|Q|) = %.3f %%, derivative %.3f %%\n", worst_q, worst_d);
}

// The first-order-hold signature: Q_d(e^{j w dt}) = sum_k Q(j(w + k ws)) sinc^2((w + k ws) dt/2);
// the k = 0 term dominates for strictly proper Q, so Q_d ~ Q sinc^2(w dt/2).
TEST(QFilter, DiscreteResponseIsTheTriangleHoldEquivalent) {
  for (const auto& [name, p] : presets()) {
    const QFilter q(p, kDt);
    const double ws = 2.0 * kPi / kDt;
    for (double w : omega_grid(p, 0.5 * kPi / kDt, 300)) {
      cd sum = 0.0;
      for (int k = -500; k <= 500; ++k) {
        const double wk = w + k * ws;
        const double x = 0.5 * wk * kDt;
        const double sinc = x == 0.0 ? 1.0 : std::sin(x) / x;
        sum += q_filter_response(p, wk) * sinc * sinc;
      }
      // The truncated alias tail is below 1e-7 (|Q| <= ~200/|w| there, sinc^2 ~ 1/k^2).
      EXPECT_NEAR(std::abs(q.discrete_response(w) - sum), 0.0, 1e-6) << name << " at " << w;
    }
  }
}

TEST(QFilter, NotchIsExactlyZeroAtEveryHarmonic) {
  for (double w0 : {15.0, 2.0 * kPi * 15.0}) {
    for (double bw : {2.0, 20.0, 29.0}) {
      const QFilterParams p = notch(5, bw, w0);
      const QFilter q(p, kDt);
      for (int i = 1; i <= 5; ++i) {
        const double w = i * w0;
        EXPECT_LT(std::abs(1.0 - q.response(w)), 1e-9);
        // The modal realisation (what is discretised) keeps the notch to rounding.
        EXPECT_LT(std::abs(1.0 - q.realised_response(w)), 1e-9) << "w0 " << w0 << " i " << i;
        // Discrete: |1 - Q_d| ~ 1 - sinc^2(w dt/2) ~ (w dt)^2/12 (2e-5 at 15 rad/s,
        // 7e-4 at 15 Hz, 1.8e-2 at 75 Hz for dt = 1 ms).
        const double discrete = std::abs(1.0 - q.discrete_response(w));
        const double predicted = (w * kDt) * (w * kDt) / 12.0;
        EXPECT_NEAR(discrete / predicted, 1.0, 0.1) << "w0 " << w0 << " bw " << bw << " i " << i;
        if (bw == 20.0) {
          std::printf("  notch w0=%.2f harmonic %d: |1 - Q_d| = %.2e\n", w0, i, discrete);
        }
      }
    }
  }
}

// ------------------------------------------------------------------ time domain

TEST(QFilter, SinusoidAtAHarmonicReachesThePredictedAmplitudeAndPhase) {
  for (const auto& [name, p] : presets()) {
    for (bool derivative : {false, true}) {
      const QFilter proto(p, kDt, derivative);
      const std::vector<double> harmonics =
          p.n_bandpass > 0 ? std::vector<double>{p.fundamental, 3.0 * p.fundamental}
                           : std::vector<double>{15.0, 45.0};
      for (double w : harmonics) {
        QFilter q = proto;
        const cd h = q.discrete_response(w);
        const int settle = 30000;  // 30 s: slowest pole here is the 1 rad/s floor, e^-30
        double worst = 0.0;
        for (int n = 0; n < settle + 2000; ++n) {
          const double phase = w * n * kDt;
          const double y = q.update(std::sin(phase));
          if (n >= settle) {
            worst = std::max(worst, std::abs(y - std::abs(h) * std::sin(phase + std::arg(h))));
          }
        }
        EXPECT_LT(worst, 1e-6 * (derivative ? w : 1.0))
            << name << (derivative ? " (derivative)" : "") << " w " << w;
      }
    }
  }
}

TEST(QFilter, ConstantInputGivesZeroSteadyStateError) {
  for (const auto& [name, p] : presets()) {
    QFilter q(p, kDt);
    double y = 0.0;
    for (int n = 0; n < 30000; ++n) y = q.update(2.5);
    EXPECT_NEAR(y, 2.5, 1e-9) << name;
    QFilter d(p, kDt, true);
    for (int n = 0; n < 30000; ++n) y = d.update(2.5);
    EXPECT_NEAR(y, 0.0, 1e-9) << name << " (derivative)";
  }
}

TEST(QFilter, ResetGivesTheSteadyState) {
  for (const auto& [name, p] : presets()) {
    QFilter q(p, kDt);
    QFilter d(p, kDt, true);
    for (int n = 0; n < 100; ++n) {  // leave some arbitrary state behind
      q.update(std::sin(0.1 * n));
      d.update(std::sin(0.1 * n));
    }
    q.reset(-3.0);
    d.reset(-3.0);
    for (int n = 0; n < 500; ++n) {
      EXPECT_NEAR(q.update(-3.0), -3.0, 1e-12) << name << " n " << n;
      EXPECT_NEAR(d.update(-3.0), 0.0, 1e-10) << name << " n " << n;
    }
    // reset() without argument: zero state, zero output for zero input.
    q.reset();
    EXPECT_EQ(q.update(0.0), 0.0);
    // A fresh filter and one reset to 0 behave identically.
    QFilter fresh(p, kDt);
    q.reset();
    for (int n = 0; n < 50; ++n) EXPECT_EQ(q.update(std::cos(0.3 * n)), fresh.update(std::cos(0.3 * n)));
  }
}

TEST(QFilter, FilterEqualsRepeatedUpdate) {
  QFilter a(notch(5, 20.0), kDt);
  QFilter b(notch(5, 20.0), kDt);
  Eigen::VectorXd u(500);
  for (int n = 0; n < 500; ++n) u(n) = std::sin(0.05 * n) + 0.1 * n * kDt;
  const Eigen::VectorXd y = a.filter(u);
  for (int n = 0; n < 500; ++n) EXPECT_EQ(y(n), b.update(u(n)));
}

// ------------------------------------------------------------------ derivative filter

TEST(QFilterDerivative, ResponseIsJOmegaTimesQ) {
  for (const auto& [name, p] : presets()) {
    const QFilter q(p, kDt);
    const QFilter d(p, kDt, true);
    EXPECT_TRUE(d.is_derivative());
    EXPECT_FALSE(q.is_derivative());
    for (double w : {0.0, 0.5, 15.0, 94.0, 250.0, 2000.0}) {
      EXPECT_EQ(d.response(w), cd(0.0, w) * q.response(w)) << name;
    }
    EXPECT_NEAR(std::abs(d.discrete_response(0.0)), 0.0, 1e-10) << name;
  }
}

TEST(QFilterDerivative, RampGivesItsSlope) {
  // The first-order hold is exact for piecewise-linear inputs, so after the
  // transient the derivative of a ramp is its slope to rounding.
  for (const auto& [name, p] : presets()) {
    QFilter d(p, kDt, true);
    const double slope = -1.7;
    double y = 0.0;
    for (int n = 0; n < 30000; ++n) y = d.update(0.4 + slope * n * kDt);
    EXPECT_NEAR(y, slope, 1e-8) << name;
  }
}

// ------------------------------------------------------------------ validation

TEST(QFilterParamsValidation, DefaultsAreValid) {
  QFilterParams p;
  EXPECT_NO_THROW(p.validate());
  EXPECT_NO_THROW(QFilter(p, kDt));
  EXPECT_EQ(p.kind, QFilterKind::thesis);
  EXPECT_EQ(p.n_bandpass, 0);
  for (const auto& [name, preset] : presets()) EXPECT_NO_THROW(preset.validate_sampling(kDt)) << name;
}

TEST(QFilterParamsValidation, EachFieldThrowsNamingIt) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  QFilterParams p;
  auto with = [](QFilterParams q, auto change) {
    change(q);
    return q;
  };
  EXPECT_INVALID(with(p, [](auto& q) { q.kind = static_cast<QFilterKind>(7); }).validate(),
                 "QFilterParams.kind (7)");
  EXPECT_INVALID(with(p, [&](auto& q) { q.cutoff = nan; }).validate(), "QFilterParams.cutoff (nan)");
  EXPECT_INVALID(with(p, [](auto& q) { q.cutoff = -1.0; }).validate(), "QFilterParams.cutoff (-1)");
  EXPECT_INVALID(with(p, [](auto& q) { q.fundamental = 0.0; }).validate(), "QFilterParams.fundamental (0)");
  EXPECT_INVALID(with(p, [](auto& q) { q.n_bandpass = -1; }).validate(), "QFilterParams.n_bandpass (-1) must be >= 0");
  EXPECT_INVALID(with(p, [](auto& q) { q.bandwidth = 0.0; }).validate(), "QFilterParams.bandwidth (0)");
  EXPECT_INVALID(with(p, [](auto& q) { q.bandwidth = -3.0; }).validate(), "QFilterParams.bandwidth (-3)");
  EXPECT_INVALID(with(binomial(1), [](auto& q) { q.order = 0; }).validate(), "QFilterParams.order (0) must be >= 1");
  EXPECT_INVALID(with(p, [](auto& q) { q.lower_corner_floor = -1.0; }).validate(),
                 "QFilterParams.lower_corner_floor (-1)");
  EXPECT_INVALID(with(p, [&](auto& q) { q.lower_corner_floor = nan; }).validate(),
                 "QFilterParams.lower_corner_floor (nan)");
}

TEST(QFilterParamsValidation, KindRules) {
  // thesis: band 1's lower corner w0 - sigma = 15 - 15 = 0 without a floor (Table 8.5).
  EXPECT_INVALID(thesis(5, 30.0).validate(), "QFilterParams.bandwidth (30) must be < 2 * fundamental");
  EXPECT_INVALID(thesis(5, 40.0).validate(), "lower_corner_floor > 0");
  EXPECT_NO_THROW(thesis(5, 30.0, 15.0, 0.5).validate());
  EXPECT_NO_THROW(thesis(0, 30.0).validate());  // no bands, no corner rule
  EXPECT_INVALID(thesis(5, 30.0, 15.0, 30.0).validate(),
                 "QFilterParams.lower_corner_floor (30) must be < fundamental + bandwidth/2");
  // notch: sigma must be below w0 (complex pole pairs).
  EXPECT_INVALID(notch(5, 30.0).validate(), "QFilterParams.bandwidth (30)");
  EXPECT_INVALID(notch(5, 30.0).validate(), "complex");
  EXPECT_NO_THROW(notch(5, 29.9).validate());
  // binomial ignores bands and floor.
  QFilterParams b = binomial(3);
  b.n_bandpass = 5;
  b.bandwidth = 1000.0;
  EXPECT_NO_THROW(QFilter(b, kDt));
}

TEST(QFilterParamsValidation, SamplingRules) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_INVALID(QFilter(thesis(5, 20.0), 0.0), "QFilter.dt (0)");
  EXPECT_INVALID(QFilter(thesis(5, 20.0), -1e-3), "QFilter.dt (-0.001)");
  EXPECT_INVALID(QFilter(thesis(5, 20.0), nan), "QFilter.dt (nan)");
  // 5 * 2 pi 15 + 10 = 481 rad/s is above pi/dt at dt = 10 ms (314 rad/s).
  EXPECT_INVALID(QFilter(thesis(5, 20.0, 2.0 * kPi * 15.0), 1e-2), "QFilterParams.n_bandpass (5)");
  EXPECT_INVALID(QFilter(thesis(5, 20.0, 2.0 * kPi * 15.0), 1e-2), "harmonics above Nyquist");
  EXPECT_INVALID(QFilter(notch(5, 20.0, 2.0 * kPi * 15.0), 1e-2), "fundamental");
  EXPECT_INVALID(QFilter(binomial(2, 4000.0), kDt), "QFilterParams.cutoff (4000) must be < the Nyquist");
  EXPECT_NO_THROW(QFilter(thesis(5, 20.0, 2.0 * kPi * 15.0), 5e-3));
  // Bad params are reported before dt.
  EXPECT_INVALID(QFilter(thesis(-1, 20.0), 0.0), "n_bandpass");
}

// The integer bounds of q_filter.hpp: at the bound the realisation still meets the
// accuracy criterion above (with margin in the part that grows with the order), one
// beyond is rejected naming the field, and absurd values are rejected at once (an
// order of 2^31 - 1 used to hang the constructor; orders >= 60 flew garbage).
double worst_error(const QFilter& q, double omega_min, double omega_max) {
  double worst = 0.0;
  for (int i = 0; i < 600; ++i) {
    const double w = omega_min * std::pow(omega_max / omega_min, i / 599.0);
    const double scale =
        0.01 * std::max(1.0, std::abs(q_filter_response(q.params(), w))) * (q.is_derivative() ? w : 1.0);
    const double e = std::abs(q.discrete_response(w) - q.response(w)) / scale;
    if (!(e <= worst)) worst = e;  // NaN counts as the worst
  }
  return worst;  // in percent of the 1 % budget's unit
}

TEST(QFilterParamsValidation, BinomialOrderBoundKeepsTheRealisationAccurate) {
  const int k = QFilterParams::kMaxBinomialOrder;
  for (double dt : {1e-4, 1e-3, 1e-2}) {
    for (double g_dt : {1e-4, 1e-3, 1e-2}) {
      const QFilterParams p = binomial(k, g_dt / dt);
      for (bool derivative : {false, true}) {
        const QFilter q(p, dt, derivative);
        const std::string what = "dt " + std::to_string(dt) + " g dt " + std::to_string(g_dt) +
                                 (derivative ? " sQ" : " Q");
        EXPECT_LE(worst_error(q, 1e-3, 0.1 * kPi / dt), 1.0) << what;
        // Below g / 10 the first-order hold is exact to (omega dt)^2 / 12 <= 1e-6: what is
        // left is the cancellation that grows as 2^k. Measured at most 1.7 % of the budget
        // here (s Q, g = 100 rad/s at dt = 0.1 ms): 2^6 below the k = 31 where that case fails.
        EXPECT_LE(worst_error(q, 1e-3, 0.1 * p.cutoff), 0.05) << what;
      }
      // A unit step settles to Q(0) = 1 (the step response of 1 - Q is e^{-g t} L_{k-1}(g t),
      // below 1e-13 by g t = 100) up to the same cancellation, about eps 2^k = 4e-9 at
      // k = 24 (measured 1.9e-9; it reaches 1e-2 near k = 46, where Q fails the criterion).
      if (g_dt < 1e-3) continue;
      QFilter q(p, dt);
      q.reset(0.0);
      double y = 0.0;
      for (int n = 0; n < static_cast<int>(100.0 / g_dt); ++n) y = q.update(1.0);
      EXPECT_NEAR(y, 1.0, 1e-8) << "dt " << dt << " g dt " << g_dt;
    }
  }
  EXPECT_INVALID(binomial(k + 1).validate(), "QFilterParams.order (25) must be <= 24");
  EXPECT_INVALID(QFilter(binomial(60), kDt), "QFilterParams.order (60)");
  EXPECT_INVALID(QFilter(binomial(2147483647), kDt), "QFilterParams.order (2147483647) must be <= 24");
  // The bound holds for every kind (fields a kind ignores are still checked).
  QFilterParams t = thesis(5, 20.0);
  t.order = 100;
  EXPECT_INVALID(t.validate(), "QFilterParams.order (100)");
}

TEST(QFilterParamsValidation, BandCountBoundKeepsTheRealisationAccurate) {
  const int n = QFilterParams::kMaxBands;
  // The largest bank, below a tenth of Nyquist at 1 kHz (top band at half of it).
  const double w0 = 0.5 * 0.1 * kPi / kDt / n;
  for (QFilterKind kind : {QFilterKind::thesis, QFilterKind::notch}) {
    QFilterParams p = thesis(n, 0.5 * w0, w0);
    p.kind = kind;
    p.cutoff = w0;
    for (bool derivative : {false, true}) {
      const QFilter q(p, kDt, derivative);
      EXPECT_LE(worst_error(q, 1e-3, 0.1 * kPi / kDt), 1.0)
          << to_string(kind) << (derivative ? " sQ" : " Q");
    }
    QFilterParams over = p;
    over.n_bandpass = n + 1;
    EXPECT_INVALID(over.validate(), "QFilterParams.n_bandpass (1001) must be <= 1000");
    // A tiny fundamental keeps N w0 below Nyquist, so only the count bound stops this one.
    over.fundamental = 1e-300;
    over.bandwidth = 1e-301;
    over.n_bandpass = 2147483647;
    EXPECT_INVALID(QFilter(over, kDt), "QFilterParams.n_bandpass (2147483647)");
  }
}

TEST(QFilterParamsValidation, EveryModeMustBeResolvedAtDt) {
  // A cutoff of 1e-300 rad/s is positive, but e^{-g dt} rounds to 1 and the mode's steady
  // state in / (1 - e^{-g dt}) is 0/0: the filter flew NaN.
  EXPECT_INVALID(QFilter(binomial(1, 1e-300), kDt), "QFilterParams.cutoff (1e-300) must make the cutoff");
  EXPECT_INVALID(QFilter(binomial(1, 1e-300), kDt), "at least 1e-10 / dt = 1e-07 rad/s");
  // Table 8.5's floored band with a floor of 1.2e-38 rad/s (fuzzed; flew NaN at step 1).
  EXPECT_INVALID(QFilter(thesis(5, 30.0, 15.0, 1.1754943508222875e-38), kDt),
                 "QFilterParams.lower_corner_floor (1.1754943508222875e-38)");
  // Unfloored, the lowest corner is w0 - sigma: here 15 - (15 - 1e-12).
  EXPECT_INVALID(QFilter(thesis(5, 30.0 - 2e-12, 15.0), kDt), "QFilterParams.bandwidth (");
  // A notch of damping sigma = 1e-13 rad/s is undamped at the resolution of e^{p dt}.
  EXPECT_INVALID(QFilter(notch(5, 2e-13), kDt), "QFilterParams.bandwidth (2e-13) must make the notch damping");
  // The slowest resolvable modes are accepted and keep Q_d(1) = 1.
  QFilter slow(binomial(1, 1.0001e-7), kDt);
  slow.reset(1.0);
  EXPECT_NEAR(slow.update(1.0), 1.0, 1e-5);  // 1 - e^{p dt} = 1e-10 carries ~1e-6 rounding
  EXPECT_NO_THROW(QFilter(thesis(5, 30.0, 15.0, 1e-6), kDt));
}

TEST(QFilterKindNames, RoundTripAndReject) {
  for (QFilterKind k : {QFilterKind::thesis, QFilterKind::notch, QFilterKind::binomial}) {
    EXPECT_EQ(q_filter_kind_from_string(to_string(k)), k);
  }
  EXPECT_INVALID(q_filter_kind_from_string("lowpass"), "QFilterParams.kind ('lowpass') must be one of");
}

}  // namespace
}  // namespace quadrobust
