#pragma once
// Velocity-based disturbance observer for the attitude loop (thesis section 7.2).
//
// Nominal plant per axis (eq 7.20-7.22, eq 7.12): Theta'' = Gamma + U / I_n + D,
// with Gamma the gyroscopic-coupling term computed from the measured rates. An
// angular acceleration measurement is not available, so the observer uses the
// rate and lets the filter do the differentiation:
//
//   D_hat = (s Q)[Theta'_meas] - Q[U_applied / I_n + Gamma]
//
// s Q(s) is proper because every Q here is strictly proper, so both paths are
// realisable filters (QFilter with derivative = true). As for the acceleration
// DOB, U_applied is the torque the mixer actually realised over the last step.

#include <Eigen/Core>
#include <array>

#include "quadrobust/filters/q_filter.hpp"

namespace quadrobust {

class VelocityDob {
 public:
  /// nominal_inertia [kg m^2] per axis, all > 0; dt the control period [s].
  VelocityDob(const QFilterParams& q, const Eigen::Vector3d& nominal_inertia, double dt);

  /// New estimate [rad/s^2] from the measured Euler rates [rad/s], the torques applied
  /// over the last step [N m] and Gamma [rad/s^2]. Allocates nothing.
  Eigen::Vector3d update(const Eigen::Vector3d& measured_rates,
                         const Eigen::Vector3d& applied_torque, const Eigen::Vector3d& gamma);

  /// Restarts in steady state at constant rates and the given estimate.
  void reset(const Eigen::Vector3d& rates = Eigen::Vector3d::Zero(),
             const Eigen::Vector3d& estimate = Eigen::Vector3d::Zero());

  const Eigen::Vector3d& estimate() const { return estimate_; }

 private:
  std::array<QFilter, 3> rate_path_;   // s Q
  std::array<QFilter, 3> input_path_;  // Q
  Eigen::Vector3d inv_inertia_;
  Eigen::Vector3d estimate_ = Eigen::Vector3d::Zero();
};

}  // namespace quadrobust
