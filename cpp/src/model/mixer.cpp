#include "quadrobust/model/mixer.hpp"

#include <cmath>

namespace quadrobust {

Mixer::Mixer(const QuadrotorParams& params) {
  params.validate();
  const double b = params.thrust_factor, d = params.drag_factor, lb = params.arm_length * b;
  a_ << b, b, b, b,
        0.0, -lb, 0.0, lb,
        -lb, 0.0, lb, 0.0,
        -d, d, -d, d;
  inv_4b_ = 1.0 / (4.0 * b);
  inv_2lb_ = 1.0 / (2.0 * lb);
  inv_4d_ = 1.0 / (4.0 * d);
  w2_min_ = params.rotor_speed_min * params.rotor_speed_min;
  w2_max_ = params.rotor_speed_max * params.rotor_speed_max;
}

Eigen::Vector4d Mixer::squared_speeds_from_controls(const Eigen::Vector4d& u) const {
  // Closed-form inverse of A (exact, cheaper and better conditioned than a solve).
  const double thrust = u(0) * inv_4b_, roll = u(1) * inv_2lb_, pitch = u(2) * inv_2lb_,
               yaw = u(3) * inv_4d_;
  return {thrust - pitch - yaw, thrust - roll + yaw, thrust + pitch - yaw, thrust + roll + yaw};
}

MixerOutput Mixer::allocate(const Eigen::Vector4d& controls) const {
  MixerOutput out;
  Eigen::Vector4d w2 = squared_speeds_from_controls(controls);
  for (int i = 0; i < 4; ++i) {
    if (w2(i) < w2_min_) {
      w2(i) = w2_min_;
      out.clipped(i) = -1;
    } else if (w2(i) > w2_max_) {
      w2(i) = w2_max_;
      out.clipped(i) = 1;
    }
    out.rotor_speeds(i) = std::sqrt(w2(i));
  }
  out.realised_controls = a_ * w2;
  return out;
}

}  // namespace quadrobust
