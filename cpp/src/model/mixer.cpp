#include "quadrobust/model/mixer.hpp"

#include <algorithm>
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

namespace {

/// Largest f in [0, 1] with lo <= base_i + f * delta_i <= hi for every rotor
/// (base already within [lo, hi]).
double largest_fitting_fraction(const Eigen::Vector4d& base, const Eigen::Vector4d& delta, double lo,
                                double hi) {
  double f = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (delta(i) > 0.0) {
      f = std::min(f, (hi - base(i)) / delta(i));
    } else if (delta(i) < 0.0) {
      f = std::min(f, (lo - base(i)) / delta(i));
    }
  }
  return std::max(0.0, f);
}

}  // namespace

MixerOutput Mixer::allocate_prioritized(const Eigen::Vector4d& controls) const {
  MixerOutput out;
  const double thrust_share = std::clamp(controls(0) * inv_4b_, w2_min_, w2_max_);
  const Eigen::Vector4d base = Eigen::Vector4d::Constant(thrust_share);
  const double roll = controls(1) * inv_2lb_, pitch = controls(2) * inv_2lb_,
               yaw = controls(3) * inv_4d_;
  const Eigen::Vector4d roll_pitch(-pitch, -roll, pitch, roll);
  const Eigen::Vector4d yaw_part(-yaw, yaw, -yaw, yaw);
  const double f_rp = largest_fitting_fraction(base, roll_pitch, w2_min_, w2_max_);
  const Eigen::Vector4d with_rp = base + f_rp * roll_pitch;
  const double f_yaw = largest_fitting_fraction(with_rp, yaw_part, w2_min_, w2_max_);
  Eigen::Vector4d w2 = with_rp + f_yaw * yaw_part;
  const bool scaled = f_rp < 1.0 || f_yaw < 1.0 || thrust_share != controls(0) * inv_4b_;
  constexpr double kAtLimit = 1e-9;
  for (int i = 0; i < 4; ++i) {
    w2(i) = std::clamp(w2(i), w2_min_, w2_max_);  // rounding only
    if (scaled && w2(i) <= w2_min_ + kAtLimit * w2_max_) out.clipped(i) = -1;
    if (scaled && w2(i) >= w2_max_ * (1.0 - kAtLimit)) out.clipped(i) = 1;
    out.rotor_speeds(i) = std::sqrt(w2(i));
  }
  out.realised_controls = a_ * w2;
  return out;
}

}  // namespace quadrobust
