#pragma once
// Rotor mixing of eq 3.25: virtual controls U = [U1, U2, U3, U4]
// (thrust [N], roll, pitch, yaw torques [N m]) <-> squared rotor speeds.
//
//   U1 = b (w1^2 + w2^2 + w3^2 + w4^2)
//   U2 = l b (-w2^2 + w4^2)
//   U3 = l b (-w1^2 + w3^2)
//   U4 = d (-w1^2 + w2^2 - w3^2 + w4^2)
//
// allocate() inverts this, clips every squared speed into
// [rotor_speed_min^2, rotor_speed_max^2] and reports which rotors were clipped
// and the controls actually realised, so callers can feed the realised command
// back to their integrators and observers (anti-windup).

#include <Eigen/Core>

#include "quadrobust/model/quadrotor_params.hpp"

namespace quadrobust {

struct MixerOutput {
  Eigen::Vector4d rotor_speeds = Eigen::Vector4d::Zero();       ///< [rad/s], within limits
  Eigen::Vector4d realised_controls = Eigen::Vector4d::Zero();  ///< U from the clipped speeds
  /// Per rotor: -1 clipped at the lower limit, +1 at the upper limit, 0 not clipped.
  Eigen::Vector4i clipped = Eigen::Vector4i::Zero();
  bool saturated() const { return clipped.cwiseAbs().sum() > 0; }
};

class Mixer {
 public:
  explicit Mixer(const QuadrotorParams& params);

  /// The 4x4 matrix A of U = A w^2.
  const Eigen::Matrix4d& allocation_matrix() const { return a_; }

  /// U = A w^2 (eq 3.25).
  Eigen::Vector4d controls_from_squared_speeds(const Eigen::Vector4d& squared_speeds) const {
    return a_ * squared_speeds;
  }
  /// w^2 = A^-1 U, unclipped (entries may be negative for infeasible U).
  Eigen::Vector4d squared_speeds_from_controls(const Eigen::Vector4d& controls) const;

  /// Rotor speeds for U with saturation; never throws for finite U. Each squared speed
  /// is clipped on its own, so a torque beyond the rotors' reach also changes the thrust.
  MixerOutput allocate(const Eigen::Vector4d& controls) const;

  /// Rotor speeds for U with prioritised desaturation, as flight controllers do it:
  /// the thrust is kept (clipped only if four equal rotors cannot give it), then the
  /// roll/pitch torques are scaled down together until every rotor fits, then the yaw
  /// torque in what room is left. A torque demand beyond the rotors' reach therefore
  /// never hijacks the thrust. `clipped` flags the rotors at a limit when scaling acted.
  MixerOutput allocate_prioritized(const Eigen::Vector4d& controls) const;

 private:
  Eigen::Matrix4d a_;
  double inv_4b_, inv_2lb_, inv_4d_;
  double w2_min_, w2_max_;
};

}  // namespace quadrobust
