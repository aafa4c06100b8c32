#pragma once
// Acceleration-based disturbance observer for the position loop (thesis ch. 6-7).
//
// Nominal plant per axis: X'' = mu (the virtual control, an acceleration; eq 7.7
// with G_n = 1/(m_n s^2) once the thrust is divided by the nominal mass). The
// lumped disturbance is what the nominal model misses, D = a - mu, so
//
//   D_hat = Q[a_meas - mu_applied]
//
// where a_meas is the world-frame acceleration rebuilt from the accelerometer and
// the attitude estimate, and mu_applied the virtual control that was actually
// applied over the last step AFTER saturation. Feeding the realised command, not
// the requested one, is what keeps the observer from winding up: while the thrust
// or tilt saturates, the unrealised part of the request is not mistaken for a
// disturbance. The acceleration measured at step k is produced by the command held
// over [k-1, k], so callers pass the previous step's mu_applied; that also keeps a
// Q with direct feedthrough free of an algebraic loop.

#include <Eigen/Core>
#include <array>

#include "quadrobust/filters/q_filter.hpp"

namespace quadrobust {

class AccelerationDob {
 public:
  /// One Q filter per world axis, discretised at the control period dt.
  AccelerationDob(const QFilterParams& q, double dt);

  /// New estimate [m/s^2] from the measured world acceleration and the virtual
  /// control applied over the last step. Allocates nothing.
  Eigen::Vector3d update(const Eigen::Vector3d& measured_acceleration,
                         const Eigen::Vector3d& applied_virtual_control);

  /// Moves the three axis filters to the fundamental w0 [rad/s] (QFilter::retune: thesis
  /// and notch kinds, output continuous, no allocation). Throws std::invalid_argument,
  /// leaving every filter unchanged, when w0 is not valid for the design (all three
  /// share one design, so the first axis's check speaks for all).
  void retune(double fundamental);

  /// Restarts the filters in steady state with the given estimate.
  void reset(const Eigen::Vector3d& estimate = Eigen::Vector3d::Zero());

  const Eigen::Vector3d& estimate() const { return estimate_; }
  const QFilter& filter(int axis) const { return filters_[static_cast<std::size_t>(axis)]; }

 private:
  std::array<QFilter, 3> filters_;
  Eigen::Vector3d estimate_ = Eigen::Vector3d::Zero();
};

}  // namespace quadrobust
