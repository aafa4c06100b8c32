// QFilter::retune: after a retune the filter is the filter a fresh design at the new
// fundamental gives (response, poles, coefficients, steady states), the output stays
// continuous (q_filter.hpp, "State mapping across a retune"), and invalid retunes
// throw and change nothing. The allocation check is in q_filter_allocation_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <string>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/filters/q_filter.hpp"

namespace quadrobust {
namespace {

using cd = std::complex<double>;
constexpr double kDt = 1e-3;

QFilterParams thesis(int n, double bandwidth, double w0, double floor = 0.0, double cutoff = 10.0) {
  QFilterParams p;
  p.kind = QFilterKind::thesis;
  p.cutoff = cutoff;
  p.fundamental = w0;
  p.n_bandpass = n;
  p.bandwidth = bandwidth;
  p.lower_corner_floor = floor;
  return p;
}

QFilterParams notch(int n, double bandwidth, double w0) {
  QFilterParams p = thesis(n, bandwidth, w0);
  p.kind = QFilterKind::notch;
  return p;
}

struct Case {
  std::string name;
  QFilterParams params;
  std::vector<double> fundamentals;  // the retune sequence
};

// Sequences that cross the coincidences of the thesis kind (2 sigma = 30 at w0 = 15:
// a_i = b_{i+2}; floored bands merging) and move the bank both ways.
std::vector<Case> cases() {
  return {
      {"thesis N=1", thesis(1, 20.0, 15.0), {14.0, 22.5, 11.0, 15.0}},
      {"thesis N=5", thesis(5, 20.0, 15.0), {16.0, 12.5, 30.0, 15.0, 10.5}},
      {"thesis N=5 floored (Table 8.5)", thesis(5, 30.0, 15.0, 1.0), {15.5, 15.0, 14.0, 7.5, 15.0, 20.0}},
      {"thesis N=5 attitude", thesis(5, 30.0, 2.0 * M_PI * 15.0, 1.0, 30.0), {80.0, 100.0, 94.2}},
      {"thesis N=20 floored", thesis(20, 10.0, 7.0, 0.5), {6.0, 5.0, 7.5, 2.5, 7.0}},
      {"notch N=1", notch(1, 8.0, 15.0), {12.0, 30.0, 15.0}},
      {"notch N=5", notch(5, 20.0, 15.0), {16.0, 12.5, 30.0, 15.0, 10.5}},
      {"notch N=20", notch(20, 10.0, 7.0), {6.0, 7.5, 5.5, 7.0}},
  };
}

double rel(cd a, cd b) { return std::abs(a - b) / std::max(1.0, std::abs(b)); }

// Every observable of `f` equals the fresh design `g` to 1e-12 (relative to max(1, |.|)).
void expect_same_filter(const QFilter& f, const QFilter& g, const std::string& what) {
  ASSERT_EQ(f.order(), g.order()) << what;
  EXPECT_EQ(f.params().fundamental, g.params().fundamental) << what;
  const Eigen::VectorXcd pf = f.poles(), pg = g.poles(), zf = f.discrete_poles(), zg = g.discrete_poles();
  for (Eigen::Index i = 0; i < pf.size(); ++i) {
    EXPECT_LE(rel(pf(i), pg(i)), 1e-12) << what << " pole " << i;
    EXPECT_LE(rel(zf(i), zg(i)), 1e-12) << what << " discrete pole " << i;
  }
  for (double w : {0.0, 0.7, 10.0, 15.0, 31.0, 94.2, 250.0, 1200.0}) {
    EXPECT_LE(rel(f.discrete_response(w), g.discrete_response(w)), 1e-12) << what << " Q_d at " << w;
    EXPECT_LE(rel(f.realised_response(w), g.realised_response(w)), 1e-12) << what << " realised at " << w;
    EXPECT_LE(rel(f.response(w), g.response(w)), 1e-12) << what << " response at " << w;
  }
}

TEST(QFilterRetune, EqualsAFreshDesignAtTheNewFundamental) {
  for (const Case& c : cases()) {
    for (bool derivative : {false, true}) {
      QFilter f(c.params, kDt, derivative);
      for (int n = 0; n < 50; ++n) f.update(std::sin(0.05 * n));  // a non-trivial state
      for (double w0 : c.fundamentals) {
        f.retune(w0);
        QFilterParams p = c.params;
        p.fundamental = w0;
        const QFilter fresh(p, kDt, derivative);
        const std::string what = c.name + (derivative ? " s Q" : " Q") + " at w0 = " + std::to_string(w0);
        expect_same_filter(f, fresh, what);
        for (int n = 0; n < 30; ++n) f.update(std::cos(0.2 * n));
      }
    }
  }
}

TEST(QFilterRetune, RetuneThenResetRunsLikeAFreshFilterReset) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> input(-2.0, 2.0);
  for (const Case& c : cases()) {
    for (bool derivative : {false, true}) {
      QFilter f(c.params, kDt, derivative);
      for (double w0 : c.fundamentals) {
        for (int n = 0; n < 20; ++n) f.update(input(rng));
        f.retune(w0);
        QFilterParams p = c.params;
        p.fundamental = w0;
        QFilter fresh(p, kDt, derivative);
        const double u0 = input(rng);
        f.reset(u0);
        fresh.reset(u0);
        for (int n = 0; n < 200; ++n) {
          const double u = input(rng);
          const double expected = fresh.update(u);
          ASSERT_NEAR(f.update(u), expected, 1e-12 * std::max(1.0, std::abs(expected)))
              << c.name << (derivative ? " s Q" : " Q") << " w0 " << w0 << " step " << n;
        }
      }
    }
  }
}

TEST(QFilterRetune, ThesisOrderFollowsTheMergedCorners) {
  // 2 sigma = 30 with a floor: at w0 = 15 the corners a_i = b_{i+2} cancel (order 5,
  // q_filter_test's OrderCountsMergedModes); off it every corner is its own mode.
  QFilter f(thesis(5, 30.0, 15.5, 1.0), kDt);
  EXPECT_EQ(f.order(), 11);
  f.retune(15.0);
  EXPECT_EQ(f.order(), 5);
  f.retune(15.5);
  EXPECT_EQ(f.order(), 11);
  // w0 = 7.5: lower corners of bands 1 and 2 floored to 1 (merged); a_i = b_{i+4}.
  f.retune(7.5);
  EXPECT_EQ(f.order(), QFilter(thesis(5, 30.0, 7.5, 1.0), kDt).order());
  EXPECT_LT(f.order(), 11);
}

// The feedthrough F of a filter: its first output from the zero state for a unit input.
double feedthrough(const QFilterParams& p, bool derivative) {
  QFilter f(p, kDt, derivative);
  return f.update(1.0);
}

// Output jump at a retune: J = |y_retuned(u_n) - y_kept(u_n)|, the first output after the
// retune against the output the same filter gives without the retune, for the same
// input u_n. The mapping makes J = |F' - F| |u_n - u_{n-1}| (header); the goal is
// J <= |u_n - u_{n-1}| for Q and <= |u_n - u_{n-1}| / dt for s Q (the step as a slope).
TEST(QFilterRetune, OutputDoesNotJumpOverRandomFundamentalSequences) {
  std::mt19937 rng(2026);
  for (const Case& c : cases()) {
    const double base = c.params.fundamental;
    std::uniform_real_distribution<double> factor(0.8, 1.25);
    std::normal_distribution<double> noise(0.0, 0.3);
    for (bool derivative : {false, true}) {
      QFilter f(c.params, kDt, derivative);
      double u_prev = 0.0, worst = 0.0;
      for (int retune = 0; retune < 40; ++retune) {
        // Drive with harmonics at the current fundamental plus a random walk, so every
        // mode is excited, then retune and compare one step.
        const int steps = 1 + static_cast<int>(rng() % 60);
        for (int n = 0; n < steps; ++n) {
          u_prev += 0.05 * noise(rng);
          f.update(u_prev + std::sin(f.params().fundamental * kDt * (retune * 60 + n)));
        }
        u_prev = u_prev + std::sin(f.params().fundamental * kDt * (retune * 60 + steps - 1));
        // The last input fed was u_prev (reconstructed above the same way).
        QFilterParams next = c.params;
        next.fundamental = base * factor(rng);
        const double f_before = feedthrough(f.params(), derivative);
        const double f_after = feedthrough(next, derivative);
        // Held input (u_n = u_{n-1}) and a random step.
        for (double step : {0.0, noise(rng)}) {
          QFilter kept = f;
          QFilter moved = f;
          moved.retune(next.fundamental);
          const double u = u_prev + step;
          const double y_kept = kept.update(u);
          const double y_moved = moved.update(u);
          const double jump = std::abs(y_moved - y_kept);
          const double scale = std::max(1.0, std::abs(y_kept));
          const std::string what = c.name + (derivative ? " s Q" : " Q") + " retune " + std::to_string(retune);
          EXPECT_NEAR(jump, std::abs(f_after - f_before) * std::abs(step), 1e-9 * scale) << what;
          const double bound = derivative ? std::abs(step) / kDt : std::abs(step);
          EXPECT_LE(jump, bound + 1e-9 * scale) << what;
          if (step != 0.0) worst = std::max(worst, jump / (derivative ? std::abs(step) / kDt : std::abs(step)));
        }
        f.update(u_prev);  // keep the history going with the held input,
        f.retune(next.fundamental);  // then retune for real
      }
      // The jump is a small fraction of the step (|F' - F| << 1): the bound is far off.
      EXPECT_LT(worst, 0.5) << c.name << (derivative ? " s Q" : " Q");
    }
  }
}

TEST(QFilterRetune, SteadyStateSurvivesARetune) {
  // A constant input held through the retune: the output stays at Q(0) u0 = u0 (s Q: 0)
  // and keeps it, since every term keeps its steady contribution -r u0 / p.
  for (const Case& c : cases()) {
    for (bool derivative : {false, true}) {
      QFilter f(c.params, kDt, derivative);
      f.reset(1.7);
      for (double w0 : c.fundamentals) {
        f.retune(w0);
        const double expected = derivative ? 0.0 : 1.7;
        for (int n = 0; n < 5; ++n) {
          EXPECT_NEAR(f.update(1.7), expected, 1e-9) << c.name << (derivative ? " s Q" : " Q") << " w0 " << w0;
        }
      }
    }
  }
}

TEST(QFilterRetune, RejectsOtherKindsAndInvalidFundamentalsChangingNothing) {
  QFilterParams binomial;
  binomial.kind = QFilterKind::binomial;
  binomial.order = 3;
  QFilter b(binomial, kDt);
  EXPECT_INVALID(b.retune(20.0), "binomial");
  QFilterParams tf;
  tf.kind = QFilterKind::transfer_function;
  tf.numerator = {100.0};
  tf.denominator = {1.0, 20.0, 100.0};
  QFilter t(tf, kDt, true);
  EXPECT_INVALID(t.retune(20.0), "transfer_function");

  struct Bad {
    QFilterParams params;
    double w0;
    std::string needle;
  };
  const std::vector<Bad> bad = {
      {thesis(5, 20.0, 15.0), -1.0, "fundamental"},
      {thesis(5, 20.0, 15.0), 0.0, "fundamental"},
      {thesis(5, 20.0, 15.0), std::nan(""), "fundamental"},
      {thesis(5, 20.0, 15.0), 9.0, "bandwidth"},      // lower corner 9 - 10 < 0, no floor
      {thesis(5, 20.0, 15.0), 700.0, "n_bandpass"},   // 5 * 700 + 10 above Nyquist (3142)
      {thesis(5, 2.0, 15.0, 3.0), 1.5, "lower_corner_floor"},  // floor 3 above band 1's top 2.5
      {notch(5, 20.0, 15.0), 10.0, "bandwidth"},      // sigma = w0: not underdamped
      {notch(5, 20.0, 15.0), 650.0, "n_bandpass"},
  };
  for (const Bad& c : bad) {
    for (bool derivative : {false, true}) {
      QFilter f(c.params, kDt, derivative);
      for (int n = 0; n < 40; ++n) f.update(std::sin(0.1 * n));
      QFilter before = f;
      EXPECT_INVALID(f.retune(c.w0), c.needle);
      EXPECT_EQ(f.params().fundamental, c.params.fundamental);
      ASSERT_EQ(f.order(), before.order());
      for (int n = 0; n < 40; ++n) {
        const double u = std::cos(0.3 * n);
        ASSERT_EQ(f.update(u), before.update(u)) << c.needle << " step " << n;
      }
    }
  }
}

}  // namespace
}  // namespace quadrobust
