// Reference angle filter: exact ZOH discretisation of x'' = wn^2 (r - x) - 2 zeta wn x'
// against the analytic step responses, the matrix exponential's defining properties,
// frequency response, rate as the derivative of the angle, reset, params checks.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/control/reference_angle_filter.hpp"

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Analytic unit-step response (x, x', x'') from rest at 0.
Eigen::Vector3d step_response(double wn, double zeta, double t) {
  const double e = std::exp(-zeta * wn * t);
  if (zeta == 1.0) {
    return {1.0 - (1.0 + wn * t) * e, wn * wn * t * e, wn * wn * (1.0 - wn * t) * e};
  }
  if (zeta < 1.0) {
    const double wd = wn * std::sqrt(1.0 - zeta * zeta);
    const double c = std::cos(wd * t), s = std::sin(wd * t);
    const double x = 1.0 - e * (c + zeta * wn / wd * s);
    const double v = e * wn * wn / wd * s;
    const double a = e * wn * wn / wd * (wd * c - zeta * wn * s);
    return {x, v, a};
  }
  const double r = wn * std::sqrt(zeta * zeta - 1.0);
  const double l1 = -zeta * wn + r, l2 = -zeta * wn - r;  // x = 1 + c1 e^{l1 t} + c2 e^{l2 t}
  const double c1 = l2 / (l1 - l2), c2 = -l1 / (l1 - l2);
  return {1.0 + c1 * std::exp(l1 * t) + c2 * std::exp(l2 * t),
          c1 * l1 * std::exp(l1 * t) + c2 * l2 * std::exp(l2 * t),
          c1 * l1 * l1 * std::exp(l1 * t) + c2 * l2 * l2 * std::exp(l2 * t)};
}

void expect_step_matches(double wn, double zeta, double dt, double tol) {
  ReferenceAngleFilter f({wn, zeta}, dt);
  const Eigen::Vector3d r(0.2, -0.1, 1.5);
  double worst = 0.0;
  for (int k = 1; k <= 400; ++k) {
    const AttitudeReference out = f.update(r);
    const Eigen::Vector3d expected = step_response(wn, zeta, k * dt);
    for (int i = 0; i < 3; ++i) {
      worst = std::max({worst, std::abs(out.angle(i) - r(i) * expected(0)),
                        std::abs(out.rate(i) - r(i) * expected(1)) / wn,
                        std::abs(out.acceleration(i) - r(i) * expected(2)) / (wn * wn)});
    }
  }
  EXPECT_LT(worst, tol) << "wn " << wn << " zeta " << zeta;
}

TEST(ReferenceAngleFilter, CriticallyDampedStepMatchesTheAnalyticResponse) {
  expect_step_matches(50.0, 1.0, 0.001, 1e-9);
  expect_step_matches(50.0, 1.0, 0.01, 1e-9);
  expect_step_matches(8.0, 1.0, 0.004, 1e-9);
}

TEST(ReferenceAngleFilter, UnderAndOverdampedStepsMatchTheAnalyticResponses) {
  expect_step_matches(50.0, 0.3, 0.001, 1e-9);
  expect_step_matches(50.0, 0.9, 0.002, 1e-9);
  expect_step_matches(50.0, 1.8, 0.001, 1e-9);
  expect_step_matches(20.0, 5.0, 0.005, 1e-9);
}

TEST(ReferenceAngleFilter, TransitionIsContinuousAcrossCriticalDamping) {
  const Eigen::Matrix2d crit = ReferenceAngleFilter::transition_matrix(50.0, 1.0, 0.01);
  for (double zeta : {1.0 - 1e-9, 1.0 + 1e-9, 1.0 - 1e-4, 1.0 + 1e-4}) {
    const Eigen::Matrix2d near = ReferenceAngleFilter::transition_matrix(50.0, zeta, 0.01);
    EXPECT_LT((near - crit).cwiseAbs().maxCoeff(), 50.0 * std::abs(zeta - 1.0) + 1e-15) << zeta;
  }
}

TEST(ReferenceAngleFilter, TransitionIsTheMatrixExponential) {
  for (double zeta : {0.2, 1.0, 1.3, 4.0}) {
    const double wn = 30.0;
    Eigen::Matrix2d a;
    a << 0.0, 1.0, -wn * wn, -2.0 * zeta * wn;
    auto phi = [&](double t) { return ReferenceAngleFilter::transition_matrix(wn, zeta, t); };
    EXPECT_LT((phi(0.0) - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
    // Semigroup: Phi(t1 + t2) = Phi(t1) Phi(t2).
    EXPECT_LT((phi(0.013) - phi(0.005) * phi(0.008)).cwiseAbs().maxCoeff(), 1e-12);
    // d/dt Phi = A Phi (central difference, scaled by wn^2).
    const double t = 0.02, h = 1e-6;
    const Eigen::Matrix2d d = (phi(t + h) - phi(t - h)) / (2 * h);
    EXPECT_LT((d - a * phi(t)).cwiseAbs().maxCoeff() / (wn * wn), 1e-7) << zeta;
  }
}

TEST(ReferenceAngleFilter, SteadyStateEqualsTheInput) {
  ReferenceAngleFilter f({50.0, 1.0}, 0.001);
  const Eigen::Vector3d r(0.3, -0.25, 0.061);
  AttitudeReference out;
  for (int k = 0; k < 3000; ++k) out = f.update(r);
  EXPECT_LT((out.angle - r).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT(out.rate.cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(out.acceleration.cwiseAbs().maxCoeff(), 1e-10);
}

TEST(ReferenceAngleFilter, RateIsTheDerivativeOfTheAngle) {
  const double dt = 0.0005;
  const double wn = 50.0, zeta = 1.0;
  ReferenceAngleFilter f({wn, zeta}, dt);
  const int n = 4000;
  std::vector<AttitudeReference> out(n + 1);
  std::vector<Eigen::Vector3d> input(n);
  out[0] = f.output();
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    input[k] = {0.2 * std::sin(7.0 * t), -0.3 * std::cos(3.0 * t), k > 100 ? 0.1 : 0.0};
    out[k + 1] = f.update(input[k]);
  }
  // Smooth inputs (phi, theta): central difference, error ~ dt^2 x''' / 6 plus the
  // small jumps of x'' where the held input moves.
  double worst = 0.0, scale = 0.0;
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector2d numeric = (out[k + 1].angle - out[k - 1].angle).head<2>() / (2 * dt);
    worst = std::max(worst, (numeric - out[k].rate.head<2>()).cwiseAbs().maxCoeff());
    scale = std::max(scale, out[k].rate.head<2>().cwiseAbs().maxCoeff());
  }
  RecordProperty("rate_vs_central_difference_relative", format_value(worst / scale));
  EXPECT_LT(worst / scale, 2e-3);
  // All axes, the step on psi included: within a step the input is held, so the
  // trajectory is smooth there and the trapezoid rule on the rate reproduces the
  // angle increment to dt^3 / 12 max |x'''|, with x''' = -wn^2 x' - 2 zeta wn x''
  // (bounded here by its values at both ends of the step).
  double worst_trap = 0.0;
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < 3; ++i) {
      auto jerk = [&](const AttitudeReference& x) {
        const double a = wn * wn * (input[k](i) - x.angle(i)) - 2 * zeta * wn * x.rate(i);
        return std::abs(-wn * wn * x.rate(i) - 2 * zeta * wn * a);
      };
      const double bound = dt * dt * dt / 12.0 * std::max(jerk(out[k]), jerk(out[k + 1]));
      const double increment = out[k + 1].angle(i) - out[k].angle(i);
      const double trapezoid = 0.5 * dt * (out[k].rate(i) + out[k + 1].rate(i));
      ASSERT_LE(std::abs(increment - trapezoid), 1.5 * bound + 1e-15) << k << " " << i;
      worst_trap = std::max(worst_trap, std::abs(increment - trapezoid));
    }
  }
  RecordProperty("trapezoid_residual_rad", format_value(worst_trap));
}

TEST(ReferenceAngleFilter, ResetStartsAtRestAtTheGivenAngles) {
  ReferenceAngleFilter f({50.0, 1.0}, 0.001);
  f.update({1.0, 1.0, 1.0});
  const Eigen::Vector3d start(0.1, -0.2, 0.3);
  f.reset(start);
  EXPECT_EQ(f.output().angle, start);
  EXPECT_EQ(f.output().rate, Eigen::Vector3d::Zero());
  const AttitudeReference held = f.update(start);
  EXPECT_EQ(held.angle, start);
  EXPECT_EQ(held.rate, Eigen::Vector3d::Zero());
  EXPECT_EQ(held.acceleration, Eigen::Vector3d::Zero());
  f.reset();
  EXPECT_EQ(f.output().angle, Eigen::Vector3d::Zero());
}

TEST(ReferenceAngleFilter, FrequencyResponses) {
  const double dt = 0.001;
  ReferenceAngleFilter f({50.0, 1.0}, dt);
  EXPECT_NEAR(std::abs(f.response(0.0) - 1.0), 0.0, 1e-15);
  EXPECT_NEAR(std::abs(f.discrete_response(0.0) - 1.0), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(f.response(50.0)), 0.5, 1e-15);  // 1 / (2 zeta) at wn
  EXPECT_NEAR(std::arg(f.response(50.0)), -kPi / 2, 1e-15);
  // ZOH + one-step advance: close to the continuous response well below Nyquist,
  // with the ZOH's half-sample delay (phase +omega dt / 2 from the advance).
  for (double w : {1.0, 10.0, 50.0}) {
    const std::complex<double> hc = f.response(w) * std::polar(1.0, 0.5 * w * dt);
    EXPECT_LT(std::abs(f.discrete_response(w) - hc), 2e-3 * std::abs(hc) + 1e-6) << w;
  }
  // Simulated sinusoidal steady state reproduces discrete_response exactly.
  const double w = 40.0;
  ReferenceAngleFilter g({50.0, 1.0}, dt);
  double max_dev = 0.0;
  const std::complex<double> h = g.discrete_response(w);
  for (int k = 0; k < 4000; ++k) {
    const double x = g.update(Eigen::Vector3d::Constant(std::sin(w * k * dt))).angle(0);
    if (k > 2000) max_dev = std::max(max_dev, std::abs(x - std::abs(h) * std::sin(w * k * dt + std::arg(h))));
  }
  EXPECT_LT(max_dev, 1e-9);
}

TEST(ReferenceAngleFilter, BadParamsAndDt) {
  EXPECT_INVALID(ReferenceAngleFilterParams({kNaN, 1.0}).validate(),
                 "ReferenceAngleFilterParams.natural_frequency (nan)");
  EXPECT_INVALID(ReferenceAngleFilterParams({50.0, kNaN}).validate(),
                 "ReferenceAngleFilterParams.damping (nan)");
  for (double bad : {0.0, -1.0}) {
    EXPECT_INVALID(ReferenceAngleFilterParams({bad, 1.0}).validate(),
                   "ReferenceAngleFilterParams.natural_frequency");
    EXPECT_INVALID(ReferenceAngleFilterParams({50.0, bad}).validate(), "ReferenceAngleFilterParams.damping");
  }
  for (double bad : {0.0, -0.001, kNaN}) {
    EXPECT_INVALID(ReferenceAngleFilter({}, bad), "ReferenceAngleFilter.dt");
  }
  EXPECT_INVALID(ReferenceAngleFilter({-5.0, 1.0}, 0.001), "ReferenceAngleFilterParams.natural_frequency (-5)");
}

TEST(ReferenceAngleFilter, FastestPoleMustStayBelowNyquist) {
  const double dt = 1e-3;
  EXPECT_DOUBLE_EQ((ReferenceAngleFilterParams{50.0, 1.0}.fastest_pole()), 50.0);
  EXPECT_DOUBLE_EQ((ReferenceAngleFilterParams{50.0, 0.3}.fastest_pole()), 50.0);
  EXPECT_NEAR((ReferenceAngleFilterParams{20.0, 5.0}.fastest_pole()), 20.0 * (5.0 + std::sqrt(24.0)), 1e-12);
  EXPECT_NO_THROW(ReferenceAngleFilter({3000.0, 1.0}, dt));  // 3000 < pi / dt = 3141.6
  EXPECT_INVALID(ReferenceAngleFilter({3200.0, 1.0}, dt),
                 "ReferenceAngleFilterParams.natural_frequency (3200) must keep the fastest pole");
  // wn = 1e300 used to give Phi = NaN (inf * 0) and fly NaN references.
  EXPECT_INVALID(ReferenceAngleFilter({1e300, 1.0}, dt), "ReferenceAngleFilterParams.natural_frequency (1e+300)");
  // A huge damping puts the fast pole near 2 zeta wn.
  EXPECT_INVALID(ReferenceAngleFilter({50.0, 1e6}, dt), "ReferenceAngleFilterParams.damping (1e+06)");
  EXPECT_NO_THROW((ReferenceAngleFilterParams{1e300, 1.0}.validate()));  // no dt, no rule
  EXPECT_INVALID((ReferenceAngleFilterParams{3200.0, 1.0}.validate_sampling(dt)), "Nyquist frequency pi/dt");
}

}  // namespace
}  // namespace quadrobust
