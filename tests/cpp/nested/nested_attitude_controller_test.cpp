// Nested angle / rate / acceleration attitude loops with acceleration feedback (eq 6.24-6.31):
// the law term by term, step responses with and without AF on the nominal model I Lambda =
// U + d (near-continuous 10 kHz and the 1 kHz loop) and on the 6-DOF plant through the mixer,
// the disturbance stiffness AF buys, the header's closed-loop model against simulated
// frequency responses, the sampled-loop bound, anti-windup, and every params check.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/control/nested_attitude_controller.hpp"
#include "quadrobust/control/reference_angle_filter.hpp"
#include "quadrobust/control/sliding_mode_attitude.hpp"
#include "quadrobust/model/quadrotor.hpp"

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

NestedAttitudeParams without_af(NestedAttitudeParams p = {}) {
  p.k_lambda = 0.0;
  return p;
}

/// Nominal per-axis model I Lambda = U + d(t) (d a torque [N m]), RK4 sub-steps with the
/// torque held over the control period. `acceleration` is the exact derivative at the
/// sample: (U held over the last period + d(t)) / I, i.e. what a perfect estimator gives.
struct NominalPlant {
  Eigen::Vector3d inertia{0.11, 0.11, 0.15};
  Eigen::Vector3d angle = Eigen::Vector3d::Zero(), rate = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();
  std::function<Eigen::Vector3d(double)> disturbance = [](double) { return Eigen::Vector3d::Zero(); };

  void start(double t0 = 0.0) { acceleration = disturbance(t0).cwiseQuotient(inertia); }
  void step(const Eigen::Vector3d& torque, double t, double dt, int substeps = 4) {
    const double h = dt / substeps;
    auto acc = [&](double ti) { return Eigen::Vector3d((torque + disturbance(ti)).cwiseQuotient(inertia)); };
    for (int i = 0; i < substeps; ++i) {
      const double ti = t + i * h;
      const Eigen::Vector3d a1 = acc(ti), a2 = acc(ti + 0.5 * h), a4 = acc(ti + h);
      // theta'' = a(t): RK4 on [theta, theta'] with a depending on t only.
      angle += h * rate + h * h / 6.0 * (a1 + 2.0 * a2);
      rate += h / 6.0 * (a1 + 4.0 * a2 + a4);
    }
    acceleration = acc(t + dt);
  }
};

/// Runs the controller on the nominal plant for `duration` s; calls `observe(t, plant, out)`
/// after each step (t = end of the step).
template <typename Reference, typename Observe>
void run_nominal(NestedAttitudeController& c, NominalPlant& plant, double duration, Reference&& reference,
                 Observe&& observe) {
  const double dt = c.dt();
  plant.start();
  const int n = static_cast<int>(std::lround(duration / dt));
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const AttitudeReference ref = reference(t);
    const NestedAttitudeOutput out = c.update(ref, plant.angle, plant.rate, plant.acceleration);
    plant.step(out.torque, t, dt);
    observe(t + dt, plant, out);
  }
}

struct StepMetrics {
  double rise = -1, settle = 0, overshoot = 0, final_error = 0, peak_torque = 0;
};

/// Step of `step` rad on axis `axis` from rest; rise 10-90 %, 2 % settling, overshoot.
StepMetrics step_response(const NestedAttitudeParams& p, double dt, int axis, double step, double duration = 3.0) {
  NestedAttitudeController c(p, dt);
  NominalPlant plant;
  AttitudeReference ref;
  ref.angle(axis) = step;
  StepMetrics m;
  double t10 = -1, t90 = -1;
  Eigen::Vector3d others_max = Eigen::Vector3d::Zero();
  run_nominal(c, plant, duration, [&](double) { return ref; }, [&](double t, const NominalPlant& pl, const NestedAttitudeOutput& out) {
    const double y = pl.angle(axis) / step;
    if (t10 < 0 && y >= 0.1) t10 = t;
    if (t90 < 0 && y >= 0.9) t90 = t;
    m.overshoot = std::max(m.overshoot, y - 1.0);
    if (std::abs(y - 1.0) > 0.02) m.settle = t;
    m.peak_torque = std::max(m.peak_torque, std::abs(out.torque(axis)));
    for (int j = 0; j < 3; ++j) {
      if (j != axis) others_max(j) = std::max(others_max(j), std::abs(pl.angle(j)));
    }
  });
  m.rise = t90 - t10;
  m.final_error = std::abs(plant.angle(axis) - step);
  EXPECT_EQ(others_max.maxCoeff(), 0.0);  // channels are independent on the nominal model
  return m;
}

void record(const std::string& prefix, const StepMetrics& m) {
  std::cout << "  " << prefix << ": rise " << m.rise << " s, settle(2%) " << m.settle << " s, overshoot "
            << 100 * m.overshoot << " %, peak torque " << m.peak_torque << " N m\n";
  ::testing::Test::RecordProperty(prefix + "_rise_s", format_value(m.rise));
  ::testing::Test::RecordProperty(prefix + "_settle_s", format_value(m.settle));
  ::testing::Test::RecordProperty(prefix + "_overshoot", format_value(m.overshoot));
}

/// Closed-loop poles of the continuous nominal loop: roots of s^3 D(s) without the
/// cancelled roots at 0.
std::vector<std::complex<double>> poles(const NestedAttitudeController& c, int axis) {
  Eigen::Matrix<double, 6, 1> poly = c.characteristic_polynomial(axis);
  int m = 0;
  while (poly(m) == 0.0) ++m;
  const int n = 5 - m;
  Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) companion(0, i) = -poly(4 - i) / poly(5);
  for (int i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
  Eigen::EigenSolver<Eigen::MatrixXd> es(companion);
  std::vector<std::complex<double>> r;
  for (int i = 0; i < n; ++i) r.push_back(es.eigenvalues()(i));
  std::sort(r.begin(), r.end(), [](auto a, auto b) { return a.real() != b.real() ? a.real() > b.real() : a.imag() < b.imag(); });
  return r;
}

// ---- the law ----

TEST(NestedAttitude, LawIsEquations624To631TermByTerm) {
  for (bool feedforward : {false, true}) {
    NestedAttitudeParams p;
    p.angle_kp = {8.0, 7.0, 6.0};
    p.angle_ki = {2.0, 1.5, 1.0};
    p.angle_kd = {0.3, 0.2, 0.1};
    p.rate_kp = {100.0, 90.0, 50.0};
    p.rate_ki = {300.0, 200.0, 100.0};
    p.accel_kp = {0.05, 0.04, 0.06};
    p.accel_ki = {1.0, 0.9, 0.7};
    p.k_lambda = 1.5;
    p.feedforward = feedforward;
    p.max_rate_reference = {10.0, 10.0, 10.0};
    p.nominal_inertia = {0.1, 0.12, 0.2};
    const double dt = 0.002, k = p.k_lambda, ff = feedforward ? 1.0 : 0.0;
    NestedAttitudeController c(p, dt);
    AttitudeReference ref;
    ref.angle = {0.1, -0.05, 3.0};
    ref.rate = {0.2, 0.1, -0.3};
    ref.acceleration = {1.0, -2.0, 0.5};
    const Eigen::Vector3d euler(0.05, 0.02, -3.1), rates(0.1, -0.4, 0.6), acc(3.0, -1.0, 2.0);

    Eigen::Vector3d ie = Eigen::Vector3d::Zero(), iw = Eigen::Vector3d::Zero(), il = Eigen::Vector3d::Zero();
    for (int sample = 0; sample < 3; ++sample) {
      const NestedAttitudeOutput out = c.update(ref, euler, rates, acc);
      Eigen::Vector3d e = ref.angle - euler;
      e(2) = wrap_angle(e(2));  // 6.1 rad -> 6.1 - 2 pi
      ie += dt * e;
      const Eigen::Vector3d rate_ref = ff * ref.rate + p.angle_kp.cwiseProduct(e) +
                                       p.angle_kd.cwiseProduct(ref.rate - rates) + p.angle_ki.cwiseProduct(ie);
      const Eigen::Vector3d e_w = rate_ref - rates;
      iw += dt * e_w;
      const Eigen::Vector3d lambda_r = (1 + k) * (p.rate_kp.cwiseProduct(e_w) + p.rate_ki.cwiseProduct(iw));
      const Eigen::Vector3d e_l = lambda_r - k * (acc - ff * ref.acceleration);
      il += dt * e_l;
      const Eigen::Vector3d u = p.accel_kp.cwiseProduct(e_l) + p.accel_ki.cwiseProduct(il) +
                                ff * p.nominal_inertia.cwiseProduct(ref.acceleration);
      EXPECT_NEAR(out.error(2), 6.1 - 2 * kPi, 1e-12);
      EXPECT_LT((out.rate_reference - rate_ref).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((out.acceleration_reference - lambda_r).cwiseAbs().maxCoeff(), 1e-10);
      EXPECT_LT((out.acceleration_error - e_l).cwiseAbs().maxCoeff(), 1e-10);
      EXPECT_LT((out.torque - u).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((c.angle_integral() - ie).cwiseAbs().maxCoeff(), 1e-15);
      EXPECT_LT((c.rate_integral() - iw).cwiseAbs().maxCoeff(), 1e-14);
      EXPECT_LT((c.acceleration_integral() - il).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_FALSE(out.saturated);
    }
    const NestedAttitudeOutput third = c.update(ref, euler, rates, acc);
    c.reset();
    EXPECT_EQ(c.angle_integral(), Eigen::Vector3d::Zero());
    EXPECT_EQ(c.rate_integral(), Eigen::Vector3d::Zero());
    EXPECT_EQ(c.acceleration_integral(), Eigen::Vector3d::Zero());
    NestedAttitudeController fresh(p, dt);
    EXPECT_EQ(c.update(ref, euler, rates, acc).torque, fresh.update(ref, euler, rates, acc).torque);
    EXPECT_NE(third.torque, fresh.update(ref, euler, rates, acc).torque);
  }
}

TEST(NestedAttitude, ZeroIntegralGainsHoldTheirIntegratorsAtZero) {
  NestedAttitudeController c(NestedAttitudeParams{}, 0.001);  // angle_ki = rate_ki = 0
  AttitudeReference ref;
  ref.angle = {0.1, 0.1, 0.1};
  for (int i = 0; i < 10; ++i) c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(c.angle_integral(), Eigen::Vector3d::Zero());
  EXPECT_EQ(c.rate_integral(), Eigen::Vector3d::Zero());
  EXPECT_GT(c.acceleration_integral().minCoeff(), 0.0);
}

TEST(NestedAttitude, KLambdaZeroIsThePlainCascade) {
  // Without AF the acceleration estimate must not matter, and Lambda_r carries no (1 + k).
  NestedAttitudeController c(without_af(), 0.001);
  AttitudeReference ref;
  ref.angle = {0.1, -0.2, 0.05};
  const auto a = c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d(5, -7, 9));
  c.reset();
  const auto b = c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(a.torque, b.torque);
  const NestedAttitudeParams p;
  EXPECT_NEAR(b.acceleration_reference(0), p.rate_kp(0) * p.angle_kp(0) * 0.1, 1e-12);
}

TEST(NestedAttitude, YawErrorIsWrappedAndTurnsTheShortWay) {
  NestedAttitudeController c(NestedAttitudeParams{}, 0.001);
  AttitudeReference ref;
  ref.angle = {0.0, 0.0, 179.0 * kDeg};
  const auto out = c.update(ref, Eigen::Vector3d(0, 0, -179.0 * kDeg), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_NEAR(out.error(2), -2.0 * kDeg, 1e-12);
  EXPECT_LT(out.torque(2), 0.0);
}

TEST(NestedAttitude, RateReferenceIsLimitedAndReported) {
  const NestedAttitudeParams p;
  NestedAttitudeController c(p, 0.001);
  AttitudeReference ref;
  ref.angle = {1.0, -1.0, 0.01};  // Kp e = 10 rad/s on roll/pitch, 0.05 on yaw
  const auto out = c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_TRUE(out.saturated);
  EXPECT_DOUBLE_EQ(out.rate_reference(0), p.max_rate_reference(0));
  EXPECT_DOUBLE_EQ(out.rate_reference(1), -p.max_rate_reference(1));
  EXPECT_DOUBLE_EQ(out.rate_reference(2), p.angle_kp(2) * 0.01);
  ref.angle = {0.01, 0.0, 0.0};
  EXPECT_FALSE(c.update(ref, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).saturated);
}

// ---- step responses ----

TEST(NestedAttitude, TenDegreeStepSettlesWithAndWithoutAccelerationFeedback) {
  const double step = 10.0 * kDeg;
  std::cout << "  10 deg step on I Lambda = U (linear, no torque limit):\n";
  for (double dt : {1e-4, 1e-3}) {
    for (bool af : {true, false}) {
      const NestedAttitudeParams p = af ? NestedAttitudeParams{} : without_af();
      for (int axis : {0, 2}) {
        const StepMetrics m = step_response(p, dt, axis, step);
        record(std::string(axis == 0 ? "roll" : "yaw") + (af ? "_af" : "_no_af") + (dt < 5e-4 ? "_10kHz" : "_1kHz"), m);
        // Dominant pole near -10 rad/s (yaw -5): 10-90 % rise about 2.2 / 10 s.
        const double scale = axis == 0 ? 1.0 : 2.0;
        EXPECT_GT(m.rise, 0.15 * scale);
        EXPECT_LT(m.rise, 0.30 * scale);
        EXPECT_LT(m.settle, 0.6 * scale);
        EXPECT_LT(m.overshoot, 0.02);
        EXPECT_LT(m.final_error, 1e-5 * step);
      }
    }
  }
}

/// Max |theta - theta_ref| [rad] of a 5 deg roll step through the reference angle filter
/// (wn = 50 rad/s) on the nominal model.
double filtered_step_tracking_error(bool feedforward, double dt) {
  const double step = 5.0 * kDeg;  // peak reference rate 1.6 rad/s, inside the 3 rad/s limit
  NestedAttitudeParams p;
  p.feedforward = feedforward;
  NestedAttitudeController c(p, dt);
  ReferenceAngleFilter filter(ReferenceAngleFilterParams{}, dt);
  NominalPlant plant;
  const Eigen::Vector3d input(step, 0.0, 0.0);
  const double wn = filter.params().natural_frequency, zeta = filter.params().damping;
  double worst = 0.0;
  // The reference at the sample instant t_k (the filter's state before its update) with the
  // acceleration under this sample's input: loop and reference share one clock.
  run_nominal(
      c, plant, 2.0,
      [&](double) {
        AttitudeReference ref = filter.output();
        ref.acceleration = wn * wn * (input - ref.angle) - 2 * zeta * wn * ref.rate;
        filter.update(input);
        return ref;
      },
      [&](double, const NominalPlant& pl, const NestedAttitudeOutput&) {
        worst = std::max(worst, std::abs(pl.angle(0) - filter.output().angle(0)));
      });
  return worst;
}

TEST(NestedAttitude, FeedforwardFollowsTheFilteredReference) {
  // With feedforward the continuous nominal loop has e = -d / D = 0 for any reference; what
  // is left is the sampling: the held torque realises the reference acceleration half a
  // sample late, an angle error of about theta_ref' dt / 2 (peak rate 1.6 rad/s here), which
  // scales with dt. Without feedforward the loop lags the filter by its own dynamics.
  const double step = 5.0 * kDeg;
  const double ff_1k = filtered_step_tracking_error(true, 1e-3), ff_10k = filtered_step_tracking_error(true, 1e-4);
  const double no_ff = filtered_step_tracking_error(false, 1e-3);
  std::cout << "  filtered 5 deg step, max |theta - theta_ref|: feedforward " << ff_1k / kDeg << " deg (1 kHz), "
            << ff_10k / kDeg << " deg (10 kHz); without " << no_ff / kDeg << " deg\n";
  RecordProperty("tracking_error_ff_1kHz_deg", format_value(ff_1k / kDeg));
  RecordProperty("tracking_error_ff_10kHz_deg", format_value(ff_10k / kDeg));
  RecordProperty("tracking_error_no_ff_deg", format_value(no_ff / kDeg));
  EXPECT_LT(ff_1k, 2.0 * 1.6 * 1e-3 / 2);
  EXPECT_NEAR(ff_1k / ff_10k, 10.0, 2.0);
  EXPECT_GT(no_ff, 0.3 * step);
  EXPECT_GT(no_ff, 30.0 * ff_1k);
}

// ---- disturbance stiffness ----

/// Peak |theta| [rad] and the error after `duration` under a torque step `torque` [N m] on
/// roll at t = 0.1 s, vehicle at rest.
std::pair<double, double> disturbance_peak(const NestedAttitudeParams& p, double dt, double torque,
                                           double duration = 3.0) {
  NestedAttitudeController c(p, dt);
  NominalPlant plant;
  plant.disturbance = [torque](double t) { return Eigen::Vector3d(t >= 0.1 ? torque : 0.0, 0.0, 0.0); };
  double peak = 0.0;
  run_nominal(c, plant, duration, [](double) { return AttitudeReference{}; },
              [&](double, const NominalPlant& pl, const NestedAttitudeOutput&) {
                peak = std::max(peak, std::abs(pl.angle(0)));
              });
  return {peak, std::abs(plant.angle(0))};
}

TEST(NestedAttitude, AccelerationFeedbackReducesThePeakOfAStepDisturbance) {
  const double torque = 0.5;  // N m, a quarter of the roll authority
  for (double dt : {1e-4, 1e-3}) {
    const auto [with, with_final] = disturbance_peak(NestedAttitudeParams{}, dt, torque);
    const auto [without, without_final] = disturbance_peak(without_af(), dt, torque);
    const std::string tag = dt < 5e-4 ? "10kHz" : "1kHz";
    std::cout << "  0.5 N m roll step (" << tag << "): peak " << with / kDeg << " deg with AF, " << without / kDeg
              << " deg without, ratio " << without / with << "\n";
    RecordProperty("peak_af_deg_" + tag, format_value(with / kDeg));
    RecordProperty("peak_no_af_deg_" + tag, format_value(without / kDeg));
    RecordProperty("peak_ratio_" + tag, format_value(without / with));
    EXPECT_LT(with, 0.6 * without);
    // The acceleration integral removes a constant torque: back to level in both cases.
    EXPECT_LT(with_final, 1e-6);
    EXPECT_LT(without_final, 1e-6);
  }
}

TEST(NestedAttitude, DynamicStiffnessIsInertiaPlusKTimesC) {
  const NestedAttitudeParams p;
  const NestedAttitudeController c(p, 0.001), off(without_af(), 0.001);
  for (double w : {0.5, 5.0, 50.0, 5000.0}) {
    const std::complex<double> expected =
        p.nominal_inertia(0) + p.k_lambda * (p.accel_kp(0) + p.accel_ki(0) / std::complex<double>(0, w));
    EXPECT_LT(std::abs(c.dynamic_stiffness(0, w) - expected), 1e-15);
    EXPECT_EQ(off.dynamic_stiffness(0, w), std::complex<double>(p.nominal_inertia(0), 0.0));
  }
  // High frequency: (I + k Kp_Lambda) / I = 1.5; low frequency ~ k Ki_Lambda / (I omega).
  EXPECT_NEAR(std::abs(c.dynamic_stiffness(1, 1e6)) / p.nominal_inertia(1), 1.5, 1e-6);
  EXPECT_NEAR(std::abs(c.dynamic_stiffness(2, 0.01)) * 0.01 / (p.k_lambda * p.accel_ki(2)), 1.0, 1e-3);
}

// ---- the header's closed-loop model against simulation ----

TEST(NestedAttitude, ClosedLoopPolesAreTheHeaderFigures) {
  const NestedAttitudeController af(NestedAttitudeParams{}, 0.001), no_af(without_af(), 0.001);
  const auto pa = poles(af, 0), pn = poles(no_af, 0), py = poles(af, 2);
  ASSERT_EQ(pa.size(), 3u);
  ASSERT_EQ(pn.size(), 3u);
  std::cout << "  poles with AF:";
  for (auto z : pa) std::cout << " " << z;
  std::cout << "\n  poles without AF:";
  for (auto z : pn) std::cout << " " << z;
  std::cout << "\n";
  EXPECT_NEAR(pa[0].real(), -9.66, 0.01);
  EXPECT_NEAR(pa[1].real(), -38.5, 0.05);
  EXPECT_NEAR(std::abs(pa[1].imag()), 13.2, 0.05);
  EXPECT_NEAR(pn[0].real(), -8.93, 0.01);
  EXPECT_NEAR(pn[1].real(), -25.5, 0.05);
  EXPECT_NEAR(std::abs(pn[1].imag()), 26.3, 0.05);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(py[i] - 0.5 * pa[i]), 1e-9);  // yaw: every pole halved
}

/// Simulated theta / d at omega for d = amp sin(omega t) on `axis`: projection over whole
/// periods after the transient.
std::complex<double> measured_disturbance_response(const NestedAttitudeParams& p, double dt, int axis,
                                                   double omega, double amp) {
  NestedAttitudeController c(p, dt);
  NominalPlant plant;
  plant.disturbance = [=](double t) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d(axis) = amp * std::sin(omega * t);
    return d;
  };
  const double period = 2 * kPi / omega;
  const double t_start = 3.0;  // slowest pole -8.9 rad/s (yaw -4.5): e^-13 at least
  const int periods = std::max(1, static_cast<int>(std::ceil(1.0 / period)));
  const double t_end = t_start + periods * period;
  std::complex<double> acc = 0.0;
  int n = 0;
  run_nominal(c, plant, t_end + dt, [](double) { return AttitudeReference{}; },
              [&](double t, const NominalPlant& pl, const NestedAttitudeOutput&) {
                if (t > t_start && t <= t_end) {
                  acc += pl.angle(axis) * std::complex<double>(std::sin(omega * t), std::cos(omega * t));
                  ++n;
                }
              });
  return 2.0 * acc / static_cast<double>(n) / amp;
}

TEST(NestedAttitude, HeaderClosedLoopModelMatchesSimulatedDisturbanceResponse) {
  const NestedAttitudeParams af;
  const NestedAttitudeParams no_af = without_af();
  const double amp = 0.2;
  std::cout << "  |theta/d| [rad/(N m)]: omega, model AF, sim AF (10 kHz, 1 kHz), model no AF, sim no AF (10 kHz, 1 kHz)\n";
  for (double omega : {0.5, 3.0, 10.0, 40.0, 150.0}) {
    std::complex<double> model[2], sim_fine[2], sim[2];
    for (int i = 0; i < 2; ++i) {
      const NestedAttitudeParams& p = i == 0 ? af : no_af;
      model[i] = NestedAttitudeController(p, 1e-3).disturbance_response(0, omega);
      sim_fine[i] = measured_disturbance_response(p, 1e-4, 0, omega, amp);
      sim[i] = measured_disturbance_response(p, 1e-3, 0, omega, amp);
      // Near-continuous loop: the model within 1 %; the 1 kHz loop's sampling (ZOH and the
      // one-sample acceleration loop) shows up at the higher frequencies.
      EXPECT_LT(std::abs(sim_fine[i] - model[i]), 0.01 * std::abs(model[i])) << "omega " << omega << " i " << i;
      EXPECT_LT(std::abs(sim[i] - model[i]), (omega <= 40.0 ? 0.03 : 0.1) * std::abs(model[i]))
          << "omega " << omega << " i " << i;
    }
    std::cout << "   " << omega << ": " << std::abs(model[0]) << " (" << std::abs(sim_fine[0]) << ", "
              << std::abs(sim[0]) << ")  " << std::abs(model[1]) << " (" << std::abs(sim_fine[1]) << ", "
              << std::abs(sim[1]) << ")\n";
    RecordProperty("attenuation_ratio_at_" + format_value(omega), format_value(std::abs(model[1] / model[0])));
  }
  // Low-frequency asymptote of the header: theta/d -> s / ((1 + k) Ki_Lambda Kp_Omega Kp).
  const double w = 0.05;
  for (const NestedAttitudeParams& p : {af, no_af}) {
    const auto g = NestedAttitudeController(p, 1e-3).disturbance_response(0, w);
    const double asymptote = w / ((1 + p.k_lambda) * p.accel_ki(0) * p.rate_kp(0) * p.angle_kp(0));
    EXPECT_NEAR(std::abs(g) / asymptote, 1.0, 0.01);
  }
  EXPECT_EQ(NestedAttitudeController(af, 1e-3).disturbance_response(0, 0.0), std::complex<double>(0.0, 0.0));
}

TEST(NestedAttitude, ReferenceResponseWithoutFeedforwardMatchesTheStepResponse) {
  // The DC gain of theta / theta_ref is 1 (integral action), and with feedforward the
  // model says 1 at every frequency.
  NestedAttitudeParams p;
  p.feedforward = false;
  const NestedAttitudeController c(p, 1e-3);
  EXPECT_NEAR(std::abs(c.reference_response(0, 0.0) - 1.0), 0.0, 1e-12);
  EXPECT_LT(std::abs(c.reference_response(0, 10.0)), 1.0);  // bandwidth near 10 rad/s
  EXPECT_GT(std::abs(c.reference_response(0, 5.0)), 0.8);
  EXPECT_EQ(NestedAttitudeController(NestedAttitudeParams{}, 1e-3).reference_response(0, 10.0), 1.0);
  // Bandwidth (-3 dB) of the model against the simulated rise time, t_r ~ 2.2 / omega_b.
  double lo = 1.0, hi = 100.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = std::sqrt(lo * hi);
    (std::abs(c.reference_response(0, mid)) > std::sqrt(0.5) ? lo : hi) = mid;
  }
  const StepMetrics m = step_response(p, 1e-4, 0, 1.0 * kDeg);
  std::cout << "  -3 dB bandwidth " << lo << " rad/s, 2.2 / bandwidth " << 2.2 / lo << " s, simulated rise " << m.rise
            << " s\n";
  EXPECT_NEAR(m.rise, 2.2 / lo, 0.2 * m.rise);
}

TEST(NestedAttitude, NyquistLoopGainPredictsTheFastSampledMode) {
  const NestedAttitudeParams defaults;
  const Eigen::Vector3d g0 = nyquist_loop_gain(defaults, 1e-3);
  std::cout << "  default g_N at 1 kHz: " << g0.transpose() << "\n";
  RecordProperty("default_nyquist_gain", format_value(g0(0)));
  EXPECT_NEAR(g0(0), (0.055 + 0.0005 * 1.1) * (1 + 2 * 120 * 0.0005) / 0.11, 1e-12);
  EXPECT_LT(g0.maxCoeff(), 0.6);
  // Pick accel_kp for g_N = 0.95 and 0.99: the torque after a disturbance step alternates in
  // sign, its increments shrinking by |z_fast| ~ g_N per sample, and the loop still settles.
  for (double target : {0.95, 0.99}) {
    NestedAttitudeParams p;
    const double dt = 1e-3, k = p.k_lambda, bracket = k + (1 + k) * p.rate_kp(0) * dt / 2;
    p.accel_kp(0) = target * p.nominal_inertia(0) / bracket - p.accel_ki(0) * dt / 2;
    ASSERT_NEAR(nyquist_loop_gain(p, dt)(0), target, 1e-12);
    NestedAttitudeController c(p, dt);
    NominalPlant plant;
    plant.disturbance = [](double) { return Eigen::Vector3d(0.5, 0.0, 0.0); };
    std::vector<double> u;
    run_nominal(c, plant, 6.0, [](double) { return AttitudeReference{}; },
                [&](double, const NominalPlant&, const NestedAttitudeOutput& out) { u.push_back(out.torque(0)); });
    // Geometric mean of the increment ratios over samples 10..30 (the sign alternates).
    double log_sum = 0.0;
    for (int i = 10; i < 30; ++i) {
      const double r = (u[i + 1] - u[i]) / (u[i] - u[i - 1]);
      EXPECT_LT(r, 0.0) << "sample " << i;
      log_sum += std::log(std::abs(r));
    }
    const double decay = std::exp(log_sum / 20.0);
    std::cout << "  g_N = " << target << ": alternating torque decays by " << decay << " per sample, final |theta| "
              << std::abs(plant.angle(0)) << " rad\n";
    RecordProperty("fast_mode_decay_g" + format_value(target), format_value(decay));
    EXPECT_NEAR(decay, target, 0.01);
    EXPECT_LT(std::abs(plant.angle(0)), 1e-6);
  }
  // At and beyond g_N = 1 the constructor refuses (validate() alone does not see dt).
  NestedAttitudeParams p;
  p.accel_kp(1) = 0.94 * p.nominal_inertia(1) / p.k_lambda;  // k Kp_Lambda / I = 0.94 < 1
  EXPECT_NO_THROW(p.validate());
  EXPECT_GT(nyquist_loop_gain(p, 1e-3)(1), 1.0);
  EXPECT_INVALID(NestedAttitudeController(p, 1e-3), "NestedAttitudeController.dt (0.001) must be small enough");
  EXPECT_NO_THROW(NestedAttitudeController(p, 1e-4));
  p.accel_kp(1) = 1.01 * p.nominal_inertia(1) / p.k_lambda;
  EXPECT_INVALID(p.validate(), "NestedAttitudeParams.k_lambda (1) must be < nominal_inertia[1] / accel_kp[1]");
  EXPECT_INVALID(nyquist_loop_gain(NestedAttitudeParams{}, 0.0), "nyquist_loop_gain.dt (0)");
}

// ---- anti-windup ----

struct Recovery {
  double overshoot = 0, settle = 0;
  Eigen::Vector3d integrals = Eigen::Vector3d::Zero();  ///< angle, rate, acceleration (roll) at release
};

/// Roll step of 10 deg while the rotors deliver no torque for `blocked` s, then released.
Recovery blocked_step(const NestedAttitudeParams& p, bool anti_windup, double blocked = 1.0) {
  const double dt = 1e-3, step = 10.0 * kDeg;
  NestedAttitudeController c(p, dt);
  NominalPlant plant;
  AttitudeReference ref;
  ref.angle(0) = step;
  Recovery r;
  plant.start();
  for (int k = 0; k < 5000; ++k) {
    const double t = k * dt;
    if (std::abs(t - blocked) < 0.5 * dt) {
      r.integrals = {c.angle_integral()(0), c.rate_integral()(0), c.acceleration_integral()(0)};
    }
    const NestedAttitudeOutput out = c.update(ref, plant.angle, plant.rate, plant.acceleration);
    const Eigen::Vector3d realised = t < blocked ? Eigen::Vector3d::Zero() : out.torque;
    if (anti_windup) c.apply_realised_torque(realised);
    plant.step(realised, t, dt);
    if (t >= blocked) {
      const double y = plant.angle(0) / step;
      r.overshoot = std::max(r.overshoot, y - 1.0);
      if (std::abs(y - 1.0) > 0.02) r.settle = t + dt - blocked;
    }
  }
  return r;
}

TEST(NestedAttitude, BlockedActuatorsDoNotWindTheIntegratorsUp) {
  NestedAttitudeParams all;  // every integrator active: angle 1 rad/s, rate 5 rad/s zeros
  all.angle_ki = 1.0 * all.angle_kp;
  all.rate_ki = 5.0 * all.rate_kp;
  const std::vector<std::pair<std::string, NestedAttitudeParams>> cases = {
      {"default", NestedAttitudeParams{}}, {"all_integrators", all}, {"all_integrators_no_af", without_af(all)}};
  for (const auto& [name, p] : cases) {
    const Recovery with = blocked_step(p, true), without = blocked_step(p, false);
    const StepMetrics free = step_response(p, 1e-3, 0, 10.0 * kDeg, 5.0);
    std::cout << "  " << name << ": after 1 s blocked, recovery settle(2%) " << with.settle << " s, overshoot "
              << 100 * with.overshoot << " % with anti-windup; " << without.settle << " s, " << 100 * without.overshoot
              << " % without (free step settles in " << free.settle << " s)\n";
    RecordProperty(name + "_recovery_settle_s", format_value(with.settle));
    RecordProperty(name + "_recovery_settle_no_aw_s", format_value(without.settle));
    // Every increment pushed into the shortfall, so all were undone: the release is a fresh step.
    EXPECT_EQ(with.integrals, Eigen::Vector3d::Zero());
    EXPECT_GT(without.integrals.cwiseAbs().maxCoeff(), 0.0);
    EXPECT_NEAR(with.settle, free.settle, 0.01);
    EXPECT_NEAR(with.overshoot, free.overshoot, 1e-3);
    EXPECT_GT(without.overshoot, with.overshoot + 0.1);
  }
}

/// Roll step on the 6-DOF plant (thrust = weight) through the prioritised mixer, with exact
/// state feedback and the exact Euler accelerations; returns step metrics after t = 0.
StepMetrics plant_step(const NestedAttitudeParams& p, double step, bool anti_windup, double* peak_torque_shortfall) {
  const double dt = 1e-3;
  const QuadrotorParams qp;
  const Quadrotor quad(qp);
  NestedAttitudeController c(p, dt);
  QuadrotorState s = quad.hover_state(Eigen::Vector3d::Zero());
  PlantInput in;
  in.rotor_speed_command = s.rotor_speeds();
  AttitudeReference ref;
  ref.angle(0) = step;
  StepMetrics m;
  double t10 = -1, t90 = -1;
  *peak_torque_shortfall = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * dt;
    const EulerTrig trig(s.euler());
    const StateVector dx = quad.derivative(s.x, in);  // torque of the last period, held
    const Eigen::Vector3d euler_rates = trig.euler_rates(s.body_rates());
    const Eigen::Vector3d euler_acc = trig.euler_accelerations(s.body_rates(), dx.segment<3>(9));
    const NestedAttitudeOutput out = c.update(ref, s.euler(), euler_rates, euler_acc);
    Eigen::Vector4d u;
    u << qp.hover_thrust(), out.torque;
    const MixerOutput mix = quad.mixer().allocate_prioritized(u);
    if (anti_windup) c.apply_realised_torque(mix.realised_controls.tail<3>());
    *peak_torque_shortfall = std::max(*peak_torque_shortfall, std::abs(out.torque(0) - mix.realised_controls(1)));
    in.rotor_speed_command = mix.rotor_speeds;
    s = quad.step(s, in, dt, 4);
    const double y = s.euler()(0) / step;
    if (t10 < 0 && y >= 0.1) t10 = t + dt;
    if (t90 < 0 && y >= 0.9) t90 = t + dt;
    m.overshoot = std::max(m.overshoot, y - 1.0);
    if (std::abs(y - 1.0) > 0.02) m.settle = t + dt;
    m.peak_torque = std::max(m.peak_torque, std::abs(mix.realised_controls(1)));
  }
  m.rise = t90 - t10;
  m.final_error = std::abs(s.euler()(0) - step);
  return m;
}

TEST(NestedAttitude, SaturatingStepOnTheSixDofPlantRecoversWithAntiWindup) {
  for (double step_deg : {10.0, 30.0}) {
    for (bool af : {true, false}) {
      const NestedAttitudeParams p = af ? NestedAttitudeParams{} : without_af();
      double shortfall = 0, shortfall_no_aw = 0;
      const StepMetrics with = plant_step(p, step_deg * kDeg, true, &shortfall);
      const StepMetrics without = plant_step(p, step_deg * kDeg, false, &shortfall_no_aw);
      const std::string tag = format_value(step_deg) + "deg" + (af ? "_af" : "_no_af");
      record("plant_" + tag, with);
      record("plant_" + tag + "_no_anti_windup", without);
      EXPECT_GT(shortfall, 1.0);  // the mixer did clip: up to 1.4 N m of roll torque at hover thrust
      EXPECT_LT(with.settle, 1.0);
      EXPECT_LT(with.overshoot, 0.1);
      EXPECT_LT(with.final_error, 1e-4 * step_deg * kDeg);
      EXPECT_GE(without.overshoot, with.overshoot);
    }
  }
}

// ---- bad input ----

TEST(NestedAttitudeParams, DefaultsValidate) { EXPECT_NO_THROW(NestedAttitudeParams{}.validate()); }

TEST(NestedAttitudeParams, EveryFieldRejectsNaNAndInfinity) {
  auto with = [](auto mutate) {
    NestedAttitudeParams p;
    mutate(p);
    return p;
  };
  for (double bad : {kNaN, kInf}) {
    const std::string v = " (" + format_value(bad) + ")";
    for (int i = 0; i < 3; ++i) {
      const std::string idx = "[" + std::to_string(i) + "]" + v;
      EXPECT_INVALID(with([&](auto& p) { p.angle_kp(i) = bad; }).validate(), "NestedAttitudeParams.angle_kp" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.angle_ki(i) = bad; }).validate(), "NestedAttitudeParams.angle_ki" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.angle_kd(i) = bad; }).validate(), "NestedAttitudeParams.angle_kd" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.rate_kp(i) = bad; }).validate(), "NestedAttitudeParams.rate_kp" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.rate_ki(i) = bad; }).validate(), "NestedAttitudeParams.rate_ki" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.accel_kp(i) = bad; }).validate(), "NestedAttitudeParams.accel_kp" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.accel_ki(i) = bad; }).validate(), "NestedAttitudeParams.accel_ki" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.max_rate_reference(i) = bad; }).validate(),
                     "NestedAttitudeParams.max_rate_reference" + idx);
      EXPECT_INVALID(with([&](auto& p) { p.nominal_inertia(i) = bad; }).validate(),
                     "NestedAttitudeParams.nominal_inertia" + idx);
    }
    EXPECT_INVALID(with([&](auto& p) { p.k_lambda = bad; }).validate(), "NestedAttitudeParams.k_lambda" + v);
  }
}

TEST(NestedAttitudeParams, GainsMustNotBeNegative) {
  auto with = [](auto mutate) {
    NestedAttitudeParams p;
    mutate(p);
    return p;
  };
  EXPECT_INVALID(with([](auto& p) { p.angle_kp(0) = -1; }).validate(), "NestedAttitudeParams.angle_kp[0] (-1) must be finite and > 0");
  EXPECT_INVALID(with([](auto& p) { p.angle_kp(1) = 0; }).validate(), "NestedAttitudeParams.angle_kp[1] (0)");
  EXPECT_INVALID(with([](auto& p) { p.angle_ki(2) = -0.1; }).validate(), "NestedAttitudeParams.angle_ki[2] (-0.1) must be finite and >= 0");
  EXPECT_INVALID(with([](auto& p) { p.angle_kd(0) = -1; }).validate(), "NestedAttitudeParams.angle_kd[0] (-1)");
  EXPECT_INVALID(with([](auto& p) { p.rate_kp(2) = 0; }).validate(), "NestedAttitudeParams.rate_kp[2] (0)");
  EXPECT_INVALID(with([](auto& p) { p.rate_ki(1) = -2; }).validate(), "NestedAttitudeParams.rate_ki[1] (-2)");
  EXPECT_INVALID(with([](auto& p) { p.accel_kp(0) = -0.01; }).validate(), "NestedAttitudeParams.accel_kp[0] (-0.01)");
  EXPECT_INVALID(with([](auto& p) { p.accel_ki(1) = -1; }).validate(), "NestedAttitudeParams.accel_ki[1] (-1)");
  EXPECT_INVALID(with([](auto& p) { p.k_lambda = -0.5; }).validate(), "NestedAttitudeParams.k_lambda (-0.5) must be finite and >= 0");
  EXPECT_INVALID(with([](auto& p) { p.max_rate_reference(2) = 0; }).validate(), "NestedAttitudeParams.max_rate_reference[2] (0)");
  EXPECT_INVALID(with([](auto& p) { p.nominal_inertia(0) = -0.11; }).validate(), "NestedAttitudeParams.nominal_inertia[0] (-0.11)");
  EXPECT_INVALID(with([](auto& p) { p.accel_kp(2) = 0; p.accel_ki(2) = 0; }).validate(),
                 "NestedAttitudeParams.accel_ki[2] (0) must be > 0 when accel_kp[2] is 0");
  // Zero gains that leave a working loop are fine: a pure-integral acceleration loop, AF off.
  EXPECT_NO_THROW(with([](auto& p) { p.accel_kp(0) = 0; }).validate());
  EXPECT_NO_THROW(with([](auto& p) { p.k_lambda = 0; }).validate());
  // k_lambda = 1.99 passes with accel_kp = I_n / 2; 2 does not.
  EXPECT_NO_THROW(with([](auto& p) { p.k_lambda = 1.99; }).validate());
  EXPECT_INVALID(with([](auto& p) { p.k_lambda = 2.0; }).validate(), "NestedAttitudeParams.k_lambda (2) must be < nominal_inertia[0]");
}

TEST(NestedAttitudeController, ConstructorValidatesParamsAndDt) {
  for (double bad : {0.0, -0.001, kNaN, kInf}) {
    EXPECT_INVALID(NestedAttitudeController(NestedAttitudeParams{}, bad), "NestedAttitudeController.dt");
  }
  NestedAttitudeParams p;
  p.rate_kp(1) = -3.0;
  EXPECT_INVALID(NestedAttitudeController(p, 0.001), "NestedAttitudeParams.rate_kp[1] (-3)");
}

TEST(NestedAttitudeController, AnalysisRejectsBadAxisAndFrequency) {
  const NestedAttitudeController c(NestedAttitudeParams{}, 0.001);
  EXPECT_INVALID(c.disturbance_response(3, 1.0), "NestedAttitudeController.axis (3) must be 0, 1 or 2");
  EXPECT_INVALID(c.characteristic_polynomial(-1), "NestedAttitudeController.axis (-1)");
  EXPECT_INVALID(c.reference_response(0, -1.0), "NestedAttitudeController.omega (-1)");
  EXPECT_INVALID(c.disturbance_response(0, kNaN), "NestedAttitudeController.omega (nan)");
  EXPECT_INVALID(c.dynamic_stiffness(0, 0.0), "NestedAttitudeController.omega (0) must be finite and > 0");
}

TEST(NestedAttitudeParams, AngleGainMustKeepTheSampledAngleLoopStable) {
  NestedAttitudeParams p;
  EXPECT_NO_THROW(p.validate_sampling(1e-3));
  // The rate limit bounds the command, but not the sampled angle loop
  // e_{k+1} = (1 - angle_kp dt / (1 + angle_kd)) e_k: angle_kp = 1e12 chattered from the start.
  p.angle_kp(1) = 1e12;
  EXPECT_NO_THROW(p.validate());
  EXPECT_INVALID(p.validate_sampling(1e-3), "NestedAttitudeParams.angle_kp[1] (1e+12) must be < 2 (1 + angle_kd) / dt = 2000");
  EXPECT_INVALID(NestedAttitudeController(p, 1e-3), "NestedAttitudeParams.angle_kp[1] (1e+12)");
  p.angle_kp(1) = 2500.0;  // 2500 dt = 2.5 >= 2: diverges without Kd ...
  EXPECT_INVALID(p.validate_sampling(1e-3), "NestedAttitudeParams.angle_kp[1] (2500)");
  p.angle_kd(1) = 0.5;  // ... and is within 2 (1 + Kd) / dt = 3000 with it
  EXPECT_NO_THROW(p.validate_sampling(1e-3));
  EXPECT_NO_THROW(p.validate_sampling(1e-4));
  // The constructor's rules are validate_sampling's.
  NestedAttitudeParams q;
  q.rate_kp.setConstant(1200.0);
  EXPECT_INVALID(q.validate_sampling(1e-3), "NestedAttitudeController.dt (0.001) must be small enough");
  EXPECT_INVALID(NestedAttitudeController(q, 1e-3), "NestedAttitudeController.dt (0.001) must be small enough");
}

}  // namespace
}  // namespace quadrobust
