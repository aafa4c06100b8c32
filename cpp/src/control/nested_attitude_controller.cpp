#include "quadrobust/control/nested_attitude_controller.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/control/sliding_mode_attitude.hpp"  // wrap_angle

namespace quadrobust {

namespace {

constexpr const char* kController = "NestedAttitudeController";
using Poly = Eigen::Matrix<double, 6, 1>;  // ascending coefficients, degree <= 5

void check_axis(int axis) {
  if (axis < 0 || axis > 2) {
    throw_invalid_field(kController, "axis", axis, "be 0, 1 or 2 (phi, theta, psi)");
  }
}

void check_axis_and_frequency(int axis, double omega, bool allow_zero) {
  check_axis(axis);
  if (allow_zero) {
    require_nonnegative(kController, "omega", omega);
  } else {
    require_positive(kController, "omega", omega);
  }
}

/// num(s) / den(s) after cancelling the common factor s^m, m = the number of leading zero
/// coefficients of den (the unused integrators of the header); exact at s = 0.
std::complex<double> polynomial_ratio(const Poly& num, const Poly& den, std::complex<double> s) {
  int m = 0;
  while (m < 5 && den(m) == 0.0) ++m;
  std::complex<double> n = 0.0, d = 0.0;
  for (int i = 5; i >= m; --i) {
    n = n * s + num(i);
    d = d * s + den(i);
  }
  // A numerator term below s^m would make the ratio infinite at s = 0; the loop
  // polynomials never have one (their s^3 coefficient is > 0), but stay exact for s != 0.
  for (int i = m - 1; i >= 0; --i) {
    if (num(i) != 0.0) n += num(i) * std::pow(s, i - m);
  }
  return n / d;
}

}  // namespace

void NestedAttitudeParams::validate() const {
  constexpr const char* kOwner = "NestedAttitudeParams";
  require_positive(kOwner, "angle_kp", angle_kp);
  require_nonnegative(kOwner, "angle_ki", angle_ki);
  require_nonnegative(kOwner, "angle_kd", angle_kd);
  require_positive(kOwner, "rate_kp", rate_kp);
  require_nonnegative(kOwner, "rate_ki", rate_ki);
  require_nonnegative(kOwner, "accel_kp", accel_kp);
  require_nonnegative(kOwner, "accel_ki", accel_ki);
  for (int i = 0; i < 3; ++i) {
    if (accel_kp(i) == 0.0 && accel_ki(i) == 0.0) {
      throw_invalid_field(kOwner, "accel_ki[" + std::to_string(i) + "]", accel_ki(i),
                          "be > 0 when accel_kp[" + std::to_string(i) + "] is 0 (no torque otherwise)");
    }
  }
  require_nonnegative(kOwner, "k_lambda", k_lambda);
  require_positive(kOwner, "max_rate_reference", max_rate_reference);
  require_positive(kOwner, "nominal_inertia", nominal_inertia);
  for (int i = 0; i < 3; ++i) {
    if (!(k_lambda * accel_kp(i) < nominal_inertia(i))) {
      const std::string idx = "[" + std::to_string(i) + "]";
      throw_invalid_field(kOwner, "k_lambda", k_lambda,
                          "be < nominal_inertia" + idx + " / accel_kp" + idx + " = " +
                              format_value(nominal_inertia(i) / accel_kp(i)) +
                              ": the sampled acceleration feedback U_k = -(k_lambda accel_kp / "
                              "I_n) U_{k-1} + ... diverges otherwise");
    }
  }
}

Eigen::Vector3d nyquist_loop_gain(const NestedAttitudeParams& p, double dt) {
  require_positive("nyquist_loop_gain", "dt", dt);
  const double k = p.k_lambda;
  const Eigen::Vector3d c = p.accel_kp + 0.5 * dt * p.accel_ki;  // C(-1)
  const Eigen::Vector3d r = p.rate_kp + 0.5 * dt * p.rate_ki;    // R(-1)
  const Eigen::Vector3d rate_path = (1.0 + k) * 0.5 * dt * (Eigen::Vector3d::Ones() + p.angle_kd).cwiseProduct(r);
  return c.cwiseProduct((rate_path.array() + k).matrix()).cwiseQuotient(p.nominal_inertia);
}

void NestedAttitudeParams::validate_sampling(double dt) const {
  validate();
  require_positive(kController, "dt", dt);
  for (int i = 0; i < 3; ++i) {
    if (!(angle_kp(i) * dt < 2.0 * (1.0 + angle_kd(i)))) {
      throw_invalid_field("NestedAttitudeParams", "angle_kp[" + std::to_string(i) + "]", angle_kp(i),
                          "be < 2 (1 + angle_kd) / dt = " + format_value(2.0 * (1.0 + angle_kd(i)) / dt) +
                              ": the sampled angle loop e_{k+1} = (1 - angle_kp dt / (1 + angle_kd)) e_k "
                              "diverges otherwise");
    }
  }
  const Eigen::Vector3d g = nyquist_loop_gain(*this, dt);
  for (int i = 0; i < 3; ++i) {
    if (!(g(i) < 1.0)) {
      throw_invalid_field(kController, "dt", dt,
                          "be small enough that the sampled loop gain at the Nyquist frequency g_N = "
                          "(accel_kp + accel_ki dt/2)(k_lambda + (1 + k_lambda)(1 + angle_kd)(rate_kp + "
                          "rate_ki dt/2) dt/2) / nominal_inertia stays < 1; axis " +
                              std::to_string(i) + " has " + format_value(g(i)));
    }
  }
}

NestedAttitudeController::NestedAttitudeController(const NestedAttitudeParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate_sampling(dt);
}

void NestedAttitudeController::reset() {
  angle_integral_.setZero();
  rate_integral_.setZero();
  acceleration_integral_.setZero();
  angle_increment_.setZero();
  rate_increment_.setZero();
  acceleration_increment_.setZero();
  last_torque_.setZero();
}

NestedAttitudeOutput NestedAttitudeController::update(const AttitudeReference& reference,
                                                      const Eigen::Vector3d& euler,
                                                      const Eigen::Vector3d& euler_rates,
                                                      const Eigen::Vector3d& euler_accelerations) {
  const NestedAttitudeParams& p = params_;
  const double k = p.k_lambda;
  const double ff = p.feedforward ? 1.0 : 0.0;
  NestedAttitudeOutput out;
  out.error = reference.angle - euler;
  out.error.z() = wrap_angle(out.error.z());

  for (int i = 0; i < 3; ++i) {
    const double e = out.error(i);
    const double e_dot = reference.rate(i) - euler_rates(i);  // eq 6.25

    // Angle PID -> Euler-rate reference (6.26-6.28), limited.
    angle_increment_(i) = p.angle_ki(i) > 0.0 ? dt_ * e : 0.0;
    angle_integral_(i) += angle_increment_(i);
    const double limit = p.max_rate_reference(i);
    auto rate_law = [&] {
      return ff * reference.rate(i) + p.angle_kp(i) * e + p.angle_kd(i) * e_dot +
             p.angle_ki(i) * angle_integral_(i);
    };
    double raw = rate_law();
    if (std::abs(raw) > limit && angle_increment_(i) * raw > 0.0) {
      angle_integral_(i) -= angle_increment_(i);  // conditional integration at the limit
      angle_increment_(i) = 0.0;
      raw = rate_law();
    }
    const double rate_ref = std::clamp(raw, -limit, limit);
    out.saturated = out.saturated || rate_ref != raw;
    out.rate_reference(i) = rate_ref;

    // Rate PI -> acceleration reference (6.29-6.30).
    const double e_omega = rate_ref - euler_rates(i);
    rate_increment_(i) = p.rate_ki(i) > 0.0 ? dt_ * e_omega : 0.0;
    rate_integral_(i) += rate_increment_(i);
    const double lambda_r = (1.0 + k) * (p.rate_kp(i) * e_omega + p.rate_ki(i) * rate_integral_(i));
    out.acceleration_reference(i) = lambda_r;

    // Acceleration PI with acceleration feedback -> torque (6.31).
    const double e_lambda = lambda_r - k * (euler_accelerations(i) - ff * reference.acceleration(i));
    acceleration_increment_(i) = p.accel_ki(i) > 0.0 ? dt_ * e_lambda : 0.0;
    acceleration_integral_(i) += acceleration_increment_(i);
    out.acceleration_error(i) = e_lambda;
    out.torque(i) = p.accel_kp(i) * e_lambda + p.accel_ki(i) * acceleration_integral_(i) +
                    ff * p.nominal_inertia(i) * reference.acceleration(i);
  }
  last_torque_ = out.torque;
  return out;
}

void NestedAttitudeController::apply_realised_torque(const Eigen::Vector3d& realised) {
  // Every gain is >= 0, so each integral moves U the way its increment points: an increment
  // of the same sign as the unrealised torque only deepens the saturation.
  auto undo = [](double shortfall_sign, double& integral, double& increment) {
    if (increment * shortfall_sign > 0.0) {
      integral -= increment;
      increment = 0.0;
    }
  };
  for (int i = 0; i < 3; ++i) {
    const double shortfall = last_torque_(i) - realised(i);
    const double tol = 1e-9 * (1.0 + std::abs(last_torque_(i)));
    if (std::abs(shortfall) <= tol) continue;
    const double sign = shortfall > 0.0 ? 1.0 : -1.0;
    undo(sign, angle_integral_(i), angle_increment_(i));
    undo(sign, rate_integral_(i), rate_increment_(i));
    undo(sign, acceleration_integral_(i), acceleration_increment_(i));
  }
}

// ---- continuous nominal-loop analysis (header) ----

Eigen::Matrix<double, 6, 1> NestedAttitudeController::characteristic_polynomial(int axis) const {
  check_axis(axis);
  const NestedAttitudeParams& p = params_;
  const double k = p.k_lambda;
  // s^3 D = s^4 ((I + k Kp_L) s + k Ki_L) + (1 + k) (Kp_L s + Ki_L)(Kp_W s + Ki_W)((1 + Kd) s^2 + Kp s + Ki)
  const double a0 = p.accel_ki(axis), a1 = p.accel_kp(axis);
  const double b0 = p.rate_ki(axis), b1 = p.rate_kp(axis);
  const double q0 = p.angle_ki(axis), q1 = p.angle_kp(axis), q2 = 1.0 + p.angle_kd(axis);
  const double ab0 = a0 * b0, ab1 = a0 * b1 + a1 * b0, ab2 = a1 * b1;
  Poly c;
  c(0) = ab0 * q0;
  c(1) = ab0 * q1 + ab1 * q0;
  c(2) = ab0 * q2 + ab1 * q1 + ab2 * q0;
  c(3) = ab1 * q2 + ab2 * q1;
  c(4) = ab2 * q2;
  c(5) = 0.0;
  c *= 1.0 + k;
  c(4) += k * a0;
  c(5) += p.nominal_inertia(axis) + k * a1;
  return c;
}

std::complex<double> NestedAttitudeController::dynamic_stiffness(int axis, double omega) const {
  check_axis_and_frequency(axis, omega, false);
  const std::complex<double> s(0.0, omega);
  const NestedAttitudeParams& p = params_;
  return p.nominal_inertia(axis) + p.k_lambda * (p.accel_kp(axis) + p.accel_ki(axis) / s);
}

std::complex<double> NestedAttitudeController::disturbance_response(int axis, double omega) const {
  check_axis_and_frequency(axis, omega, true);
  Poly s3 = Poly::Zero();
  s3(3) = 1.0;
  return polynomial_ratio(s3, characteristic_polynomial(axis), {0.0, omega});
}

std::complex<double> NestedAttitudeController::reference_response(int axis, double omega) const {
  check_axis_and_frequency(axis, omega, true);
  if (params_.feedforward) return 1.0;
  const NestedAttitudeParams& p = params_;
  // (1 + k) C R (P + Kd s) / D = (1 + k)(Kp_L s + Ki_L)(Kp_W s + Ki_W)(Kd s^2 + Kp s + Ki) / (s^3 D)
  const double a0 = p.accel_ki(axis), a1 = p.accel_kp(axis);
  const double b0 = p.rate_ki(axis), b1 = p.rate_kp(axis);
  const double q0 = p.angle_ki(axis), q1 = p.angle_kp(axis), q2 = p.angle_kd(axis);
  const double ab0 = a0 * b0, ab1 = a0 * b1 + a1 * b0, ab2 = a1 * b1;
  Poly num;
  num << ab0 * q0, ab0 * q1 + ab1 * q0, ab0 * q2 + ab1 * q1 + ab2 * q0, ab1 * q2 + ab2 * q1, ab2 * q2, 0.0;
  num *= 1.0 + p.k_lambda;
  return polynomial_ratio(num, characteristic_polynomial(axis), {0.0, omega});
}

}  // namespace quadrobust
