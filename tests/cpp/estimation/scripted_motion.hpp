#pragma once
// A smooth, exactly known vehicle motion for the estimator tests: Euler angles
//   Theta(t) = offset + amplitude .* sin(frequency t + phase) + [0, 0, yaw_rate t]
// with their derivatives in closed form, the exact body rates omega = W(Theta) Theta'
// and body angular accelerations omega' = W' Theta' + W Theta'', and a horizontal circle
// of the position (radius, circle_rate) so the accelerometer also feels a non-gravity
// specific force. state()/derivative() feed sensors::Imu directly.

#include <Eigen/Core>
#include <cmath>

#include "quadrobust/model/quadrotor_state.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust::testing {

struct ScriptedMotion {
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();     ///< [rad]
  Eigen::Vector3d amplitude{0.17, 0.14, 0.3};            ///< [rad]
  Eigen::Vector3d frequency{0.9, 1.3, 0.4};              ///< [rad/s]
  Eigen::Vector3d phase{0.0, 0.7, 1.9};                  ///< [rad]
  double yaw_rate = 0.0;                                 ///< [rad/s]
  double radius = 0.0;                                   ///< [m]
  double circle_rate = 0.0;                              ///< [rad/s]

  Eigen::Vector3d euler(double t) const {
    Eigen::Vector3d e;
    for (int i = 0; i < 3; ++i) e(i) = offset(i) + amplitude(i) * std::sin(frequency(i) * t + phase(i));
    e.z() += yaw_rate * t;
    return e;
  }
  Eigen::Vector3d euler_rate(double t) const {
    Eigen::Vector3d e;
    for (int i = 0; i < 3; ++i) e(i) = amplitude(i) * frequency(i) * std::cos(frequency(i) * t + phase(i));
    e.z() += yaw_rate;
    return e;
  }
  Eigen::Vector3d euler_acceleration(double t) const {
    Eigen::Vector3d e;
    for (int i = 0; i < 3; ++i) {
      e(i) = -amplitude(i) * frequency(i) * frequency(i) * std::sin(frequency(i) * t + phase(i));
    }
    return e;
  }
  Eigen::Vector3d body_rates(double t) const { return body_rate_matrix(euler(t)) * euler_rate(t); }
  /// omega' = W' Theta' + W Theta'', W = [1 0 -s_theta; 0 c_phi s_phi c_theta; 0 -s_phi c_phi c_theta].
  Eigen::Vector3d body_acceleration(double t) const {
    const Eigen::Vector3d e = euler(t), ed = euler_rate(t);
    const double cf = std::cos(e.x()), sf = std::sin(e.x()), ct = std::cos(e.y()), st = std::sin(e.y());
    const double fd = ed.x(), td = ed.y();
    Eigen::Matrix3d w_dot;
    w_dot << 0.0, 0.0, -ct * td,
             0.0, -sf * fd, cf * fd * ct - sf * st * td,
             0.0, -cf * fd, -sf * fd * ct - cf * st * td;
    return w_dot * ed + body_rate_matrix(e) * euler_acceleration(t);
  }
  Eigen::Vector3d position(double t) const {
    return {radius * std::cos(circle_rate * t), radius * std::sin(circle_rate * t), 1.0};
  }
  Eigen::Vector3d velocity(double t) const {
    return {-radius * circle_rate * std::sin(circle_rate * t), radius * circle_rate * std::cos(circle_rate * t), 0.0};
  }
  Eigen::Vector3d acceleration(double t) const {
    const double w2 = circle_rate * circle_rate;
    return {-radius * w2 * std::cos(circle_rate * t), -radius * w2 * std::sin(circle_rate * t), 0.0};
  }
  QuadrotorState state(double t) const {
    QuadrotorState s;
    s.position() = position(t);
    s.velocity() = velocity(t);
    s.euler() = euler(t);
    s.body_rates() = body_rates(t);
    return s;
  }
  /// Only the world acceleration entries 3..5 matter to the Imu.
  StateVector derivative(double t) const {
    StateVector d = StateVector::Zero();
    d.segment<3>(0) = velocity(t);
    d.segment<3>(3) = acceleration(t);
    d.segment<3>(6) = euler_rate(t);
    d.segment<3>(9) = body_acceleration(t);
    return d;
  }
};

inline double wrap_pi(double a) {
  constexpr double kTwoPi = 6.283185307179586476925286767;
  double w = std::remainder(a, kTwoPi);
  if (w <= -kTwoPi / 2) w += kTwoPi;
  return w;
}

}  // namespace quadrobust::testing
