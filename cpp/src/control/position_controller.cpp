#include "quadrobust/control/position_controller.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kHalfPi = 1.5707963267948966;
constexpr double kPi = 3.14159265358979323846;
}  // namespace

void PositionControllerParams::validate() const {
  constexpr const char* kOwner = "PositionControllerParams";
  require_positive(kOwner, "kp", kp);
  require_positive(kOwner, "kd", kd);
  require_nonnegative(kOwner, "ki", ki);
  for (int i = 0; i < 3; ++i) {
    // Routh-Hurwitz for s^3 + kd s^2 + kp s + ki.
    if (!(ki(i) < kp(i) * kd(i))) {
      throw_invalid_field(kOwner, "ki[" + std::to_string(i) + "]", ki(i),
                          "be < kp kd (" + format_value(kp(i) * kd(i)) +
                              ") for a stable loop (Routh)");
    }
  }
  require_in_range(kOwner, "yaw_reference", yaw_reference, -kPi, kPi);
  if (!std::isfinite(max_tilt) || !(max_tilt > 0.0) || !(max_tilt < kHalfPi)) {
    throw_invalid_field(kOwner, "max_tilt", max_tilt, "be finite and within (0, pi/2)");
  }
  require_positive(kOwner, "nominal_mass", nominal_mass);
  require_positive(kOwner, "gravity", gravity);
  require_positive(kOwner, "min_vertical_acceleration", min_vertical_acceleration);
  if (!(min_vertical_acceleration < gravity)) {
    throw_invalid_field(kOwner, "min_vertical_acceleration", min_vertical_acceleration,
                        "be < gravity (" + format_value(gravity) + ") so that hover is feasible");
  }
  require_nonnegative(kOwner, "min_thrust", min_thrust);
  require_greater(kOwner, "max_thrust", max_thrust, min_thrust, "min_thrust");
  const double weight = nominal_mass * gravity;
  if (!(min_thrust < weight)) {
    throw_invalid_field(kOwner, "min_thrust", min_thrust,
                        "be < nominal_mass gravity (" + format_value(weight) + ")");
  }
  require_greater(kOwner, "max_thrust", max_thrust, weight, "nominal_mass gravity");
}

double position_loop_spectral_radius(double kp, double kd, double ki, double dt) {
  require_positive("position_loop_spectral_radius", "dt", dt);
  const double h = 0.5 * dt * dt;
  if (ki == 0.0) {
    // Without integral action the integral is an unused state (eigenvalue exactly 1 that
    // never feeds back): the loop is the [p, v] block.
    Eigen::Matrix2d a;
    a << 1.0 - kp * h, dt - kd * h, -kp * dt, 1.0 - kd * dt;
    return a.eigenvalues().cwiseAbs().maxCoeff();
  }
  Eigen::Matrix3d a;
  a << 1.0 - kp * h, dt - kd * h, ki * h,
       -kp * dt, 1.0 - kd * dt, ki * dt,
       -dt, 0.0, 1.0;
  const Eigen::Vector3cd z = a.eigenvalues();
  return z.cwiseAbs().maxCoeff();
}

void PositionControllerParams::validate_sampling(double dt) const {
  validate();
  require_positive("PositionController", "dt", dt);
  for (int i = 0; i < 3; ++i) {
    const double radius = position_loop_spectral_radius(kp(i), kd(i), ki(i), dt);
    if (radius < 1.0) continue;
    // Name the gain that dominates at this dt (each normalised to a number of steps); if
    // none is large, the loop is too slow for its pole to leave z = 1 in rounding: kp.
    const double normalised[3] = {kp(i) * dt * dt, kd(i) * dt, ki(i) * dt * dt * dt};
    const char* names[3] = {"kp", "kd", "ki"};
    const double values[3] = {kp(i), kd(i), ki(i)};
    int worst = 0;
    for (int j = 1; j < 3; ++j) {
      if (normalised[j] > normalised[worst]) worst = j;
    }
    if (normalised[worst] < 0.1) worst = 0;
    throw_invalid_field(
        "PositionControllerParams", std::string(names[worst]) + "[" + std::to_string(i) + "]",
        values[worst],
        "give a stable sampled loop at dt = " + format_value(dt) + " s: with kp = " +
            format_value(kp(i)) + ", kd = " + format_value(kd(i)) + ", ki = " + format_value(ki(i)) +
            " the ideal loop (double integrator, zero-order hold) has a pole at |z| = " +
            format_value(radius) + " >= 1");
  }
}

PositionController::PositionController(const PositionControllerParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate_sampling(dt);
  sin_yaw_ = std::sin(params_.yaw_reference);
  cos_yaw_ = std::cos(params_.yaw_reference);
}

PositionControlOutput PositionController::allocate(const Eigen::Vector3d& mu) const {
  const PositionControllerParams& p = params_;
  PositionControlOutput out;
  out.mu_requested = mu;

  const double sp = sin_yaw_, cp = cos_yaw_;
  const double mu_z_g = mu.z() + p.gravity;
  // NaN is not floored: a non-finite request propagates to the output, where the
  // simulator's divergence check reports it, instead of being masked as a finite command.
  const bool floored = mu_z_g < p.min_vertical_acceleration;
  const double c = floored ? p.min_vertical_acceleration : mu_z_g;
  const double n = std::sqrt(mu.x() * mu.x() + mu.y() * mu.y() + c * c);  // >= c > 0

  // eq 6.13-6.14; the clamps only catch rounding once c > 0 (see header).
  double phi = std::asin(std::clamp((sp * mu.x() - cp * mu.y()) / n, -1.0, 1.0));
  double theta = std::asin(std::clamp((cp * mu.x() + sp * mu.y()) / (n * std::cos(phi)), -1.0, 1.0));
  double thrust = p.nominal_mass * n;  // eq 6.12

  bool tilted = false;
  if (std::abs(phi) > p.max_tilt) {
    phi = std::copysign(p.max_tilt, phi);
    tilted = true;
  }
  if (std::abs(theta) > p.max_tilt) {
    theta = std::copysign(p.max_tilt, theta);
    tilted = true;
  }
  if (tilted) {
    // Vertical priority: keep c, give up horizontal acceleration.
    thrust = p.nominal_mass * c / (std::cos(theta) * std::cos(phi));
  }
  bool thrust_limited = false;
  if (thrust > p.max_thrust) {
    thrust = p.max_thrust;
    thrust_limited = true;
  } else if (thrust < p.min_thrust) {
    thrust = p.min_thrust;
    thrust_limited = true;
  }

  out.thrust = thrust;
  out.attitude_reference = Eigen::Vector3d(phi, theta, p.yaw_reference);
  // B(z) = R e_z U1 / m_n (EulerTrig::body_z() with the yaw trigonometry from above).
  double sf, cf, st, ct;
  fast_sincos(phi, sf, cf);
  fast_sincos(theta, st, ct);
  out.mu_applied = Eigen::Vector3d(cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf) *
                   (thrust / p.nominal_mass);
  out.mu_applied.z() -= p.gravity;
  out.saturated = floored || tilted || thrust_limited;
  return out;
}

Eigen::Vector3d PositionController::virtual_control(const PositionReference& reference,
                                                    const Eigen::Vector3d& position,
                                                    const Eigen::Vector3d& velocity,
                                                    const Eigen::Vector3d& disturbance_estimate) const {
  const PositionControllerParams& p = params_;
  const Eigen::Vector3d e = reference.position - position;
  const Eigen::Vector3d e_dot = reference.velocity - velocity;
  return reference.acceleration + p.kp.cwiseProduct(e) + p.kd.cwiseProduct(e_dot) +
         p.ki.cwiseProduct(integral_) - disturbance_estimate;
}

void PositionController::integrate(const PositionReference& reference, const Eigen::Vector3d& position,
                                   const Eigen::Vector3d& mu_requested, const Eigen::Vector3d& mu_applied) {
  // Conditional integration (rule in the header).
  const Eigen::Vector3d e = reference.position - position;
  for (int i = 0; i < 3; ++i) {
    const double push = params_.ki(i) * e(i);  // sign of the change this step makes to mu_i
    const double tol = 1e-9 * (1.0 + std::abs(mu_requested(i)));
    const double gap = mu_applied(i) - mu_requested(i);
    const bool limited_above = gap < -tol;
    const bool limited_below = gap > tol;
    if ((limited_above && push > 0.0) || (limited_below && push < 0.0)) continue;
    integral_(i) += dt_ * e(i);
  }
}

PositionControlOutput PositionController::update(const PositionReference& reference,
                                                 const Eigen::Vector3d& position,
                                                 const Eigen::Vector3d& velocity,
                                                 const Eigen::Vector3d& disturbance_estimate) {
  const Eigen::Vector3d mu = virtual_control(reference, position, velocity, disturbance_estimate);
  PositionControlOutput out = allocate(mu);
  integrate(reference, position, mu, out.mu_applied);
  return out;
}

void PositionController::reset() { integral_.setZero(); }

}  // namespace quadrobust
