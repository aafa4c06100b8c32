// Sliding-mode attitude controller (eq 7.20-7.28): the control law term by term,
// |e|^eta sgn(e), sgn / boundary layer, Gamma, yaw wrap, convergence on the
// double-integrator model, reaching of the boundary layer / surface under a bounded
// disturbance against the bound of eq 7.37, and every params check.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "expect_invalid.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/control/sliding_mode_attitude.hpp"

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Euler-angle model of eq 7.20-7.22: Theta'' = Gamma(Theta') + U / I + d(t), integrated
/// with RK4 sub-steps while the controller's torque is held.
struct AttitudePlant {
  Eigen::Vector3d angle = Eigen::Vector3d::Zero(), rate = Eigen::Vector3d::Zero();
  Eigen::Vector3d inertia{0.11, 0.11, 0.15};
  bool coupling = false;
  std::function<Eigen::Vector3d(double)> disturbance = [](double) { return Eigen::Vector3d::Zero(); };

  Eigen::Vector3d accel(const Eigen::Vector3d& w, const Eigen::Vector3d& u, double t) const {
    Eigen::Vector3d a = u.cwiseQuotient(inertia) + disturbance(t);
    if (coupling) a += attitude_coupling(w, inertia);
    return a;
  }
  void step(const Eigen::Vector3d& u, double t, double dt, int substeps = 10) {
    const double h = dt / substeps;
    for (int i = 0; i < substeps; ++i) {
      const double ti = t + i * h;
      const Eigen::Vector3d k1x = rate, k1v = accel(rate, u, ti);
      const Eigen::Vector3d k2x = rate + 0.5 * h * k1v, k2v = accel(k2x, u, ti + 0.5 * h);
      const Eigen::Vector3d k3x = rate + 0.5 * h * k2v, k3v = accel(k3x, u, ti + 0.5 * h);
      const Eigen::Vector3d k4x = rate + h * k3v, k4v = accel(k4x, u, ti + h);
      angle += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
      rate += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
};

TEST(SlidingMode, SignedPowerIsOddAndC1AtZero) {
  for (double eta : {1.05, 1.2, 1.5, 1.95}) {
    for (double e : {1e-9, 1e-3, 0.1, 0.7, 2.0}) {
      EXPECT_DOUBLE_EQ(signed_power(-e, eta), -signed_power(e, eta));
      EXPECT_DOUBLE_EQ(signed_power(e, eta), std::pow(e, eta));
      EXPECT_DOUBLE_EQ(signed_power_derivative(-e, eta), signed_power_derivative(e, eta));
      const double h = 1e-6 * e;
      const double numeric = (signed_power(e + h, eta) - signed_power(e - h, eta)) / (2 * h);
      EXPECT_NEAR(numeric, signed_power_derivative(e, eta), 1e-6 * signed_power_derivative(e, eta));
    }
    EXPECT_EQ(signed_power(0.0, eta), 0.0);
    EXPECT_EQ(signed_power_derivative(0.0, eta), 0.0);  // C1: the slope at 0 is 0 ...
    // ... the difference quotient through 0 tends to it, and so does the slope nearby.
    for (double h : {1e-2, 1e-4, 1e-8}) {
      EXPECT_NEAR((signed_power(h, eta) - signed_power(-h, eta)) / (2 * h), 0.0, std::pow(h, eta - 1) * 1.0001);
      EXPECT_LE(signed_power_derivative(h, eta), eta * std::pow(h, eta - 1) * (1 + 1e-15));
    }
  }
}

TEST(SlidingMode, SwitchingFunctionIsSgnOrSaturation) {
  EXPECT_EQ(switching_function(0.0, 0.0), 1.0);  // eq 7.28: sgn(0) = +1
  EXPECT_EQ(switching_function(1e-300, 0.0), 1.0);
  EXPECT_EQ(switching_function(-1e-300, 0.0), -1.0);
  EXPECT_EQ(switching_function(-3.0, 0.0), -1.0);
  EXPECT_EQ(switching_function(0.0, 0.05), 0.0);
  EXPECT_DOUBLE_EQ(switching_function(0.02, 0.05), 0.4);
  EXPECT_DOUBLE_EQ(switching_function(-0.04, 0.05), -0.8);
  EXPECT_EQ(switching_function(0.2, 0.05), 1.0);
  EXPECT_EQ(switching_function(-0.2, 0.05), -1.0);
}

TEST(SlidingMode, GammaIsEquations720To722) {
  const Eigen::Vector3d w(0.3, -0.7, 1.1), inertia(0.11, 0.13, 0.2);
  const Eigen::Vector3d g = attitude_coupling(w, inertia);
  EXPECT_DOUBLE_EQ(g(0), (0.13 - 0.2) / 0.11 * (-0.7) * 1.1);
  EXPECT_DOUBLE_EQ(g(1), (0.2 - 0.11) / 0.13 * 0.3 * 1.1);
  EXPECT_DOUBLE_EQ(g(2), (0.11 - 0.13) / 0.2 * 0.3 * (-0.7));
}

TEST(SlidingMode, WrapAngleIsHalfOpen) {
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-15);
  EXPECT_NEAR(wrap_angle(2 * kPi + 0.1), 0.1, 1e-15);
  EXPECT_NEAR(wrap_angle(-2 * kPi - 0.1), -0.1, 1e-15);
  EXPECT_DOUBLE_EQ(wrap_angle(0.5), 0.5);
}

TEST(SlidingMode, LawIsEquation724TermByTerm) {
  SlidingModeParams p;
  p.alpha = {90.0, 80.0, 70.0};
  p.upsilon = {20.0, 15.0, 10.0};
  p.eta = {1.2, 1.5, 1.8};
  p.k_d = {25.0, 20.0, 15.0};
  p.k_switch = {4.0, 3.0, 2.0};
  p.boundary_layer = 0.0;
  p.nominal_inertia = {0.1, 0.12, 0.2};
  const double dt = 0.002;
  SlidingModeAttitudeController c(p, dt);
  AttitudeReference ref;
  ref.angle = {0.1, -0.05, 3.0};
  ref.rate = {0.2, 0.1, -0.3};
  ref.acceleration = {1.0, -2.0, 0.5};
  const Eigen::Vector3d euler(0.05, 0.02, -3.1), rates(0.1, -0.4, 0.6), d_hat(0.3, -0.2, 0.1);

  auto expected = [&](const Eigen::Vector3d& integral) {
    Eigen::Vector3d e = ref.angle - euler;
    e(2) = wrap_angle(e(2));  // 6.1 rad -> 6.1 - 2 pi
    const Eigen::Vector3d ed = ref.rate - rates;
    const Eigen::Vector3d gamma = attitude_coupling(rates, p.nominal_inertia);
    Eigen::Vector3d s, u;
    for (int i = 0; i < 3; ++i) {
      s(i) = ed(i) + p.alpha(i) * integral(i) + p.upsilon(i) * std::copysign(std::pow(std::abs(e(i)), p.eta(i)), e(i));
      const double sgn = s(i) >= 0 ? 1.0 : -1.0;
      u(i) = p.nominal_inertia(i) *
             (ref.acceleration(i) - gamma(i) + p.alpha(i) * e(i) +
              p.eta(i) * p.upsilon(i) * std::pow(std::abs(e(i)), p.eta(i) - 1) * ed(i) + p.k_d(i) * s(i) +
              p.k_switch(i) * sgn - d_hat(i));
    }
    return std::make_pair(s, u);
  };
  auto out = c.update(ref, euler, rates, d_hat);
  auto [s0, u0] = expected(Eigen::Vector3d::Zero());
  EXPECT_NEAR(out.error(2), 6.1 - 2 * kPi, 1e-12);
  EXPECT_LT((out.sliding_variable - s0).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.torque - u0).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.angular_acceleration_command - u0.cwiseQuotient(p.nominal_inertia)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.gamma - attitude_coupling(rates, p.nominal_inertia)).norm(), 1e-15);
  // Second sample: trapezoid of two equal errors.
  out = c.update(ref, euler, rates, d_hat);
  EXPECT_LT((c.integral() - dt * out.error).cwiseAbs().maxCoeff(), 1e-15);
  auto [s1, u1] = expected(dt * out.error);
  EXPECT_LT((out.sliding_variable - s1).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((out.torque - u1).cwiseAbs().maxCoeff(), 1e-12);
  c.reset();
  EXPECT_EQ(c.integral(), Eigen::Vector3d::Zero());
  out = c.update(ref, euler, rates, d_hat);
  EXPECT_LT((out.torque - u0).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SlidingMode, ZeroBoundaryLayerSwitchesByTheFullGain) {
  SlidingModeParams p;
  p.boundary_layer = 0.0;
  SlidingModeAttitudeController c(p, 0.001);
  AttitudeReference ref;
  const double tiny = 1e-13;
  const auto up = c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d(-tiny, -tiny, -tiny), Eigen::Vector3d::Zero());
  c.reset();
  const auto down = c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d(tiny, tiny, tiny), Eigen::Vector3d::Zero());
  ASSERT_GT(up.sliding_variable(0), 0.0);
  ASSERT_LT(down.sliding_variable(0), 0.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(up.torque(i) - down.torque(i), 2.0 * p.k_switch(i) * p.nominal_inertia(i), 1e-10);
  }
  // With the default layer the same tiny s gives an almost zero switching torque.
  SlidingModeAttitudeController smooth(SlidingModeParams{}, 0.001);
  const auto soft = smooth.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d(-tiny, -tiny, -tiny), Eigen::Vector3d::Zero());
  EXPECT_LT(soft.torque.cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SlidingMode, YawErrorIsWrapped) {
  SlidingModeAttitudeController c(SlidingModeParams{}, 0.001);
  AttitudeReference ref;
  ref.angle = {0.0, 0.0, 179.0 * kDeg};
  const auto out = c.update(ref, Eigen::Vector3d(0, 0, -179.0 * kDeg), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_NEAR(out.error(2), -2.0 * kDeg, 1e-12);
  EXPECT_LT(out.torque(2), 0.0);  // turn the short way
}

TEST(SlidingMode, TenDegreeRollStepConvergesOnTheDoubleIntegrator) {
  const SlidingModeParams p;
  const double dt = 0.001;
  SlidingModeAttitudeController c(p, dt);
  AttitudePlant plant;
  AttitudeReference ref;
  const double step = 10.0 * kDeg;
  ref.angle = {step, 0.0, 0.0};
  double overshoot = 0.0, settle = 0.0, late_max = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * dt;
    const auto out = c.update(ref, plant.angle, plant.rate, Eigen::Vector3d::Zero());
    plant.step(out.torque, t, dt);
    const double e = step - plant.angle(0);
    overshoot = std::max(overshoot, -e / step);
    if (std::abs(e) > 0.02 * step) settle = t + dt;
    if (t >= 2.0) late_max = std::max(late_max, std::abs(e));
  }
  RecordProperty("overshoot", format_value(overshoot));
  RecordProperty("settling_2pct_s", format_value(settle));
  RecordProperty("error_after_2s_rad", format_value(late_max));
  EXPECT_LT(settle, 1.5);
  EXPECT_LT(late_max, 1e-3 * step);
  EXPECT_LT(overshoot, 0.35);
  EXPECT_LT(plant.angle.tail<2>().cwiseAbs().maxCoeff(), 1e-15);  // other axes untouched

  // The same step through the reference angle filter (wn = 50 rad/s): the feedforward
  // of the filtered rate and acceleration removes almost all of the overshoot.
  SlidingModeAttitudeController c2(p, dt);
  ReferenceAngleFilter filter(ReferenceAngleFilterParams{}, dt);
  AttitudePlant plant2;
  double overshoot_filtered = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const AttitudeReference r = filter.update({step, 0.0, 0.0});
    plant2.step(c2.update(r, plant2.angle, plant2.rate, Eigen::Vector3d::Zero()).torque, k * dt, dt);
    overshoot_filtered = std::max(overshoot_filtered, (plant2.angle(0) - step) / step);
  }
  RecordProperty("overshoot_filtered", format_value(overshoot_filtered));
  EXPECT_LT(overshoot_filtered, 0.02);
  EXPECT_LT(std::abs(plant2.angle(0) - step), 1e-3 * step);
}

/// Runs a roll step with phi'(0) = -1 rad/s under d(t) = 2 sin(30 t) rad/s^2 and
/// D_hat = 0 (estimate error bound D_max = 2 < K), returning the first time |s| <= band
/// and the largest |s| after it.
struct ReachResult {
  double s0, t_reach, s_after, s_settled;  ///< s_settled: max |s| from t_reach + 0.1 s on
};
ReachResult reach(const SlidingModeParams& p, double band, double dt) {
  SlidingModeAttitudeController c(p, dt);
  AttitudePlant plant;
  plant.rate(0) = -1.0;
  plant.disturbance = [](double t) { return Eigen::Vector3d(2.0 * std::sin(30.0 * t), 0, 0); };
  AttitudeReference ref;
  ref.angle = {10.0 * kDeg, 0.0, 0.0};
  ReachResult r{0.0, -1.0, 0.0, 0.0};
  for (int k = 0; k < 3000; ++k) {
    const double t = k * dt;
    const auto out = c.update(ref, plant.angle, plant.rate, Eigen::Vector3d::Zero());
    const double s = out.sliding_variable(0);
    if (k == 0) r.s0 = s;
    if (r.t_reach < 0 && std::abs(s) <= band) r.t_reach = t;
    if (r.t_reach >= 0) r.s_after = std::max(r.s_after, std::abs(s));
    if (r.t_reach >= 0 && t >= r.t_reach + 0.1) r.s_settled = std::max(r.s_settled, std::abs(s));
    plant.step(out.torque, t, dt);
  }
  return r;
}

TEST(SlidingMode, BoundedDisturbanceSlidingVariableEntersAndStaysInTheBoundaryLayer) {
  const SlidingModeParams p;  // K = 5, K_D = 30, phi = 0.05
  const double dt = 0.001, d_max = 2.0, phi = p.boundary_layer;
  const ReachResult r = reach(p, phi, dt);
  const double k_bar = p.k_switch(0) - d_max, kd = p.k_d(0);
  const double bound = std::log((std::abs(r.s0) + k_bar / kd) / (phi + k_bar / kd)) / kd;
  RecordProperty("s0", format_value(r.s0));
  RecordProperty("reach_layer_s", format_value(r.t_reach));
  RecordProperty("reach_layer_bound_s", format_value(bound));
  RecordProperty("max_abs_s_after", format_value(r.s_after));
  ASSERT_GT(r.t_reach, 0.0);
  EXPECT_LE(r.t_reach, bound + dt);
  EXPECT_LE(r.s_after, phi);
  // Inside the layer s' = -(K_D + K / phi) s - D_tilde: once the entry transient has
  // decayed (time constant 1 / 130 s), |s| <= D_max / (K_D + K / phi) = 0.0154.
  RecordProperty("max_abs_s_settled", format_value(r.s_settled));
  EXPECT_LE(r.s_settled, 1.05 * d_max / (kd + p.k_switch(0) / phi));
}

TEST(SlidingMode, PureSgnReachesTheSurfaceWithinTheBoundOfEquation737) {
  SlidingModeParams p;
  p.boundary_layer = 0.0;
  const double dt = 0.001, d_max = 2.0;
  // A sampled sgn law chatters in a band of a few dt (K + D_max) around s = 0.
  const double band = 2.0 * dt * (p.k_switch(0) + d_max);
  const ReachResult r = reach(p, band, dt);
  const double k_bar = p.k_switch(0) - d_max, kd = p.k_d(0);
  const double t_c = std::log(1.0 + kd / k_bar * std::abs(r.s0)) / kd;  // eq 7.37, (2 V(0))^1/2 = |s0|
  RecordProperty("reach_surface_s", format_value(r.t_reach));
  RecordProperty("eq_7_37_bound_s", format_value(t_c));
  RecordProperty("chatter_abs_s", format_value(r.s_after));
  ASSERT_GT(r.t_reach, 0.0);
  EXPECT_LE(r.t_reach, t_c + dt);
  EXPECT_LE(r.s_after, band);
}

TEST(SlidingMode, ExactDisturbanceEstimateCancelsAConstantDisturbance) {
  const SlidingModeParams p;
  const double dt = 0.001;
  const Eigen::Vector3d d(3.0, -2.0, 1.0);
  SlidingModeAttitudeController free_c(p, dt), comp_c(p, dt);
  AttitudePlant free_plant, comp_plant;
  comp_plant.disturbance = [d](double) { return d; };
  AttitudeReference ref;
  ref.angle = {0.1, -0.05, 0.2};
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * dt;
    free_plant.step(free_c.update(ref, free_plant.angle, free_plant.rate, Eigen::Vector3d::Zero()).torque, t, dt);
    comp_plant.step(comp_c.update(ref, comp_plant.angle, comp_plant.rate, d).torque, t, dt);
    worst = std::max(worst, (comp_plant.angle - free_plant.angle).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(SlidingMode, CoupledThreeAxisModelConvergesFromTumbling) {
  const SlidingModeParams p;
  const double dt = 0.001;
  SlidingModeAttitudeController c(p, dt);
  AttitudePlant plant;
  plant.coupling = true;
  plant.rate = {1.0, -1.5, 2.0};
  plant.disturbance = [](double t) {
    return Eigen::Vector3d(2.0 * std::sin(30.0 * t), 1.5 * std::cos(20.0 * t), 1.0);
  };
  AttitudeReference ref;
  ref.angle = {5.0 * kDeg, -8.0 * kDeg, 30.0 * kDeg};
  double late_max = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * dt;
    plant.step(c.update(ref, plant.angle, plant.rate, Eigen::Vector3d::Zero()).torque, t, dt);
    if (t >= 3.0) late_max = std::max(late_max, (ref.angle - plant.angle).cwiseAbs().maxCoeff());
  }
  RecordProperty("error_after_3s_rad", format_value(late_max));
  EXPECT_LT(late_max, 0.2 * kDeg);
}

// ---- bad input ----

TEST(SlidingModeParams, EveryFieldRejectsNaN) {
  auto with = [](auto mutate) {
    SlidingModeParams p;
    mutate(p);
    return p;
  };
  for (int i = 0; i < 3; ++i) {
    const std::string idx = "[" + std::to_string(i) + "] (nan)";
    EXPECT_INVALID(with([&](auto& p) { p.alpha(i) = kNaN; }).validate(), "SlidingModeParams.alpha" + idx);
    EXPECT_INVALID(with([&](auto& p) { p.upsilon(i) = kNaN; }).validate(), "SlidingModeParams.upsilon" + idx);
    EXPECT_INVALID(with([&](auto& p) { p.eta(i) = kNaN; }).validate(), "SlidingModeParams.eta" + idx);
    EXPECT_INVALID(with([&](auto& p) { p.k_d(i) = kNaN; }).validate(), "SlidingModeParams.k_d" + idx);
    EXPECT_INVALID(with([&](auto& p) { p.k_switch(i) = kNaN; }).validate(), "SlidingModeParams.k_switch" + idx);
    EXPECT_INVALID(with([&](auto& p) { p.nominal_inertia(i) = kNaN; }).validate(),
                   "SlidingModeParams.nominal_inertia" + idx);
  }
  EXPECT_INVALID(with([](auto& p) { p.boundary_layer = kNaN; }).validate(), "SlidingModeParams.boundary_layer (nan)");
}

TEST(SlidingModeParams, GainsMustBePositive) {
  for (double bad : {0.0, -1.0}) {
    SlidingModeParams p;
    p.alpha(0) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.alpha[0]");
    p = {};
    p.upsilon(1) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.upsilon[1]");
    p = {};
    p.k_d(2) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.k_d[2]");
    p = {};
    p.k_switch(0) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.k_switch[0]");
    p = {};
    p.nominal_inertia(2) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.nominal_inertia[2]");
  }
  SlidingModeParams p;
  p.boundary_layer = -0.01;
  EXPECT_INVALID(p.validate(), "SlidingModeParams.boundary_layer (-0.01) must be finite and >= 0");
  p.boundary_layer = 0.0;
  EXPECT_NO_THROW(p.validate());
}

TEST(SlidingModeParams, EtaMustLieStrictlyBetweenOneAndTwo) {
  for (double bad : {1.0, 2.0, 0.5, 2.5, -1.5}) {
    SlidingModeParams p;
    p.eta(1) = bad;
    EXPECT_INVALID(p.validate(), "SlidingModeParams.eta[1] (" + format_value(bad) + ") must be finite and within (1, 2)");
  }
  SlidingModeParams p;
  p.eta = {1.001, 1.5, 1.999};
  EXPECT_NO_THROW(p.validate());
}

TEST(SlidingModeAttitudeController, ConstructorValidatesParamsAndDt) {
  for (double bad : {0.0, -0.001, kNaN}) {
    EXPECT_INVALID(SlidingModeAttitudeController(SlidingModeParams{}, bad), "SlidingModeAttitudeController.dt");
  }
  SlidingModeParams p;
  p.eta(0) = 2.0;
  EXPECT_INVALID(SlidingModeAttitudeController(p, 0.001), "SlidingModeParams.eta[0] (2)");
}

TEST(SlidingModeParams, SampledLoopRulesNameTheDominantGain) {
  const double dt = 1e-3;
  SlidingModeParams p;
  EXPECT_NO_THROW(p.validate_sampling(dt));  // c = 30 + 5/0.05 + 1.2 * 25 = 160: c dt = 0.16
  // The rate gain c = k_d + k_switch / boundary_layer + eta upsilon must stay below 2 / dt.
  p.k_d(1) = 1e12;
  EXPECT_NO_THROW(p.validate());
  EXPECT_INVALID(p.validate_sampling(dt), "SlidingModeParams.k_d[1] (1e+12) must keep the rate gain c");
  EXPECT_INVALID(SlidingModeAttitudeController(p, dt), "below 2 / dt = 2000");
  p = {};
  p.boundary_layer = 1e-300;  // positive, so K / phi = 5e300
  EXPECT_INVALID(SlidingModeAttitudeController(p, dt), "SlidingModeParams.boundary_layer (1e-300) must be 0 or large enough");
  p.boundary_layer = 0.0;  // pure sgn: the switching term has no linear gain
  EXPECT_NO_THROW(SlidingModeAttitudeController(p, dt));
  p = {};
  p.upsilon(2) = 2.5e5;  // a fuzzed value that diverged: eta upsilon = 3e5
  EXPECT_INVALID(SlidingModeAttitudeController(p, dt), "SlidingModeParams.upsilon[2] (250000)");
  p = {};
  p.alpha(0) = 1.1e6;  // sqrt(alpha) dt = 1.05
  EXPECT_INVALID(p.validate_sampling(dt), "SlidingModeParams.alpha[0] (1.1e+06) must be < 1 / dt^2 = 1e+06");
  EXPECT_NO_THROW(p.validate_sampling(dt / 2));
  EXPECT_INVALID(p.validate_sampling(0.0), "SlidingModeAttitudeController.dt (0)");
}

TEST(SlidingMode, LoopJustInsideTheRateGainBoundStillConverges) {
  // c dt = 1.8 (k_d = 1800 - 100 - 30): the held loop's fast mode sits at 1 - c dt = -0.8,
  // an alternating but decaying error; the bound is not stricter than it has to be.
  const double dt = 1e-3;
  SlidingModeParams p;
  p.k_d.setConstant(1800.0 - 100.0 - 30.0);
  SlidingModeAttitudeController c(p, dt);
  AttitudePlant plant;
  plant.angle(0) = 0.02;
  AttitudeReference ref;
  double late = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * dt;
    const auto out = c.update(ref, plant.angle, plant.rate, Eigen::Vector3d::Zero());
    plant.step(out.torque, t, dt);
    if (t >= 2.0) late = std::max(late, std::abs(plant.angle(0)));
  }
  EXPECT_LT(late, 1e-3);
}

}  // namespace
}  // namespace quadrobust
