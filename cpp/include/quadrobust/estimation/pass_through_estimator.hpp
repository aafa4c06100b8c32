#pragma once
// The estimate the chapter 7 controllers fly on, built from the sensors with as
// little processing as a real vehicle allows (the EKF + KF cascade of chapter 6
// replaces it in a later issue):
//
//  - attitude: the true Euler angles plus white noise and a constant bias, standing
//    in for an attitude reference system (the thesis gives no attitude sensor model);
//  - body rates: the gyroscope as measured (bias and noise included);
//  - Euler rates: T(Theta_meas) * gyro (eq 3.8);
//  - world acceleration: R(Theta_meas) * accelerometer - g e_z, the specific force
//    rotated into the world and gravity removed (what the acceleration DOB needs);
//  - position and velocity: a fixed-gain observer per world axis fusing the position
//    sensor with that acceleration, p' = v + l1 (p_meas - p), v' = a + l2 (p_meas - p),
//    with l1 = 2 w_o, l2 = w_o^2 (a critically damped error with bandwidth w_o).

#include <Eigen/Core>
#include <cstdint>

#include "quadrobust/common/gaussian_source.hpp"
#include "quadrobust/model/quadrotor_state.hpp"
#include "quadrobust/sensors/imu.hpp"

namespace quadrobust {

struct PassThroughEstimatorParams {
  double attitude_noise_std = 0.002;                          ///< [rad] per sample, in [0, pi] (0.11 deg)
  Eigen::Vector3d attitude_bias = Eigen::Vector3d::Zero();    ///< [rad] constant, each in [-pi, pi]
  double observer_bandwidth = 30.0;                           ///< w_o [rad/s], > 0, w_o dt < 1
  double gravity = 9.8;                                       ///< [m/s^2], > 0 (the nominal model's)

  /// Throws std::invalid_argument naming the first bad field. An angle error beyond pi is
  /// the same error wrapped (and a noise std beyond pi leaves no attitude information).
  void validate() const;
  /// validate() plus the rule for the sample period dt [s] > 0: w_o dt < 1, where the
  /// explicit observer update keeps both poles inside the unit circle with margin.
  void validate_sampling(double dt) const;
};

struct StateEstimate {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();        ///< [m] world
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();        ///< [m/s] world
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();    ///< [m/s^2] world, gravity removed
  Eigen::Vector3d euler = Eigen::Vector3d::Zero();           ///< [rad]
  Eigen::Vector3d euler_rates = Eigen::Vector3d::Zero();     ///< [rad/s]
  Eigen::Vector3d euler_accelerations = Eigen::Vector3d::Zero(); ///< [rad/s^2]
  Eigen::Vector3d body_rates = Eigen::Vector3d::Zero();      ///< [rad/s]
  Eigen::Vector3d thrust_axis = Eigen::Vector3d::UnitZ();    ///< body z axis in the world, R(euler) e_z
};

class PassThroughEstimator {
 public:
  PassThroughEstimator(const PassThroughEstimatorParams& params, double dt, std::uint64_t seed);

  /// Starts the position/velocity observer at the given values.
  void reset(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity, std::uint64_t seed);

  /// One estimate from this step's sensor readings and the true attitude (used only
  /// through the attitude-sensor model above). Allocates nothing.
  const StateEstimate& update(const QuadrotorState& truth, const ImuMeasurement& imu,
                              const Eigen::Vector3d& measured_position);

  const StateEstimate& estimate() const { return estimate_; }

 private:
  PassThroughEstimatorParams params_;
  double dt_;
  GaussianSource noise_;
  StateEstimate estimate_;
};

}  // namespace quadrobust
