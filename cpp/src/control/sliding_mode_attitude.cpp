#include "quadrobust/control/sliding_mode_attitude.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
}  // namespace

void SlidingModeParams::validate() const {
  constexpr const char* kOwner = "SlidingModeParams";
  require_positive(kOwner, "alpha", alpha);
  require_positive(kOwner, "upsilon", upsilon);
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(eta(i)) || !(eta(i) > 1.0) || !(eta(i) < 2.0)) {
      throw_invalid_field(kOwner, "eta[" + std::to_string(i) + "]", eta(i),
                          "be finite and within (1, 2)");
    }
  }
  require_positive(kOwner, "k_d", k_d);
  require_positive(kOwner, "k_switch", k_switch);
  require_nonnegative(kOwner, "boundary_layer", boundary_layer);
  require_positive(kOwner, "nominal_inertia", nominal_inertia);
}

void SlidingModeParams::validate_sampling(double dt) const {
  validate();
  require_positive("SlidingModeAttitudeController", "dt", dt);
  constexpr const char* kOwner = "SlidingModeParams";
  for (int i = 0; i < 3; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    const double layer_gain = boundary_layer > 0.0 ? k_switch(i) / boundary_layer : 0.0;
    const double rate_gain = k_d(i) + layer_gain + eta(i) * upsilon(i);
    if (!(rate_gain * dt < 2.0)) {
      // Name the term that contributes most.
      const double terms[3] = {k_d(i), layer_gain, eta(i) * upsilon(i)};
      const int worst = terms[1] > terms[0] && terms[1] >= terms[2] ? 1 : (terms[2] > terms[0] ? 2 : 0);
      const std::string rule =
          "keep the rate gain c = k_d + k_switch / boundary_layer + eta upsilon = " +
          format_value(rate_gain) + " below 2 / dt = " + format_value(2.0 / dt) +
          ": the held loop's fast mode e'_{k+1} = (1 - c dt) e'_k diverges otherwise";
      if (worst == 1) {
        throw_invalid_field(kOwner, "boundary_layer", boundary_layer,
                            "be 0 or large enough (k_switch" + idx + " = " + format_value(k_switch(i)) +
                                ") to " + rule);
      }
      throw_invalid_field(kOwner, (worst == 0 ? "k_d" : "upsilon") + idx,
                          worst == 0 ? k_d(i) : upsilon(i), rule);
    }
    if (!(std::sqrt(alpha(i)) * dt < 1.0)) {
      throw_invalid_field(kOwner, "alpha" + idx, alpha(i),
                          "be < 1 / dt^2 = " + format_value(1.0 / (dt * dt)) +
                              " (sqrt(alpha) dt < 1): the sampled sliding dynamics, an undamped "
                              "pair at sqrt(alpha) rad/s, grow by more than 20 % per sample beyond");
    }
  }
}

void signed_power_and_derivative(double e, double eta, double& value, double& derivative) {
  const double power = std::pow(std::abs(e), eta - 1.0);  // |e|^eta sgn e = e |e|^(eta-1)
  value = e * power;
  derivative = eta * power;
}

double signed_power(double e, double eta) {
  double value, derivative;
  signed_power_and_derivative(e, eta, value, derivative);
  return value;
}

double signed_power_derivative(double e, double eta) {
  double value, derivative;
  signed_power_and_derivative(e, eta, value, derivative);
  return derivative;
}

double switching_function(double s, double boundary_layer) {
  if (boundary_layer > 0.0) return std::clamp(s / boundary_layer, -1.0, 1.0);
  return s >= 0.0 ? 1.0 : -1.0;  // eq 7.28
}

Eigen::Vector3d attitude_coupling(const Eigen::Vector3d& euler_rates, const Eigen::Vector3d& inertia) {
  const double ixx = inertia.x(), iyy = inertia.y(), izz = inertia.z();
  const double p = euler_rates.x(), q = euler_rates.y(), r = euler_rates.z();
  return {(iyy - izz) / ixx * q * r, (izz - ixx) / iyy * p * r, (ixx - iyy) / izz * p * q};
}


SlidingModeAttitudeController::SlidingModeAttitudeController(const SlidingModeParams& params,
                                                             double dt)
    : params_(params), dt_(dt) {
  params_.validate_sampling(dt);
}

SlidingModeOutput SlidingModeAttitudeController::update(const AttitudeReference& reference,
                                                        const Eigen::Vector3d& euler,
                                                        const Eigen::Vector3d& euler_rates,
                                                        const Eigen::Vector3d& disturbance_estimate) {
  const SlidingModeParams& p = params_;
  SlidingModeOutput out;
  out.error = reference.angle - euler;
  out.error.z() = wrap_angle(out.error.z());
  const Eigen::Vector3d e_dot = reference.rate - euler_rates;

  last_increment_.setZero();
  if (has_previous_) last_increment_ = 0.5 * dt_ * (previous_error_ + out.error);
  integral_ += last_increment_;
  previous_error_ = out.error;
  has_previous_ = true;

  out.gamma = attitude_coupling(euler_rates, p.nominal_inertia);
  for (int i = 0; i < 3; ++i) {
    const double e = out.error(i);
    double power_term, power_slope;
    signed_power_and_derivative(e, p.eta(i), power_term, power_slope);
    const double s = e_dot(i) + p.alpha(i) * integral_(i) + p.upsilon(i) * power_term;
    const double command = reference.acceleration(i) - out.gamma(i) + p.alpha(i) * e +
                           p.upsilon(i) * power_slope * e_dot(i) +
                           p.k_d(i) * s + p.k_switch(i) * switching_function(s, p.boundary_layer) -
                           disturbance_estimate(i);
    out.sliding_variable(i) = s;
    out.angular_acceleration_command(i) = command;
    out.torque(i) = p.nominal_inertia(i) * command;
  }
  last_torque_ = out.torque;
  return out;
}

void SlidingModeAttitudeController::apply_realised_torque(const Eigen::Vector3d& realised_torque) {
  // The torque grows with the integral (d torque / d int e = I_n alpha (K_D + dsw/ds) > 0),
  // so an increment of the same sign as the unrealised part only deepens the saturation.
  for (int i = 0; i < 3; ++i) {
    const double shortfall = last_torque_(i) - realised_torque(i);
    const double tol = 1e-9 * (1.0 + std::abs(last_torque_(i)));
    if ((shortfall > tol && last_increment_(i) > 0.0) ||
        (shortfall < -tol && last_increment_(i) < 0.0)) {
      integral_(i) -= last_increment_(i);
      last_increment_(i) = 0.0;
    }
  }
}

void SlidingModeAttitudeController::reset() {
  integral_.setZero();
  previous_error_.setZero();
  last_increment_.setZero();
  last_torque_.setZero();
  has_previous_ = false;
}

}  // namespace quadrobust
