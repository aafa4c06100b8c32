#pragma once
// Replays a recorded IMU log through the CascadeEstimator in one call: the check of the
// chapter 6 estimator on real flight data (PX4 logs, python/quadrobust/flight_data.py).
//
// Input, all in OUR frames (body x forward, y left, z up; world Z up; the Python helper
// converts PX4's FRD body / NED world first):
//   t (N) [s] strictly increasing; gyro (N, 3) [rad/s], the mean rate over the interval
//   ending at t_k; accel (N, 3) [m/s^2] specific force; t_mag (M) [s] non-decreasing,
//   mag (M, 3) [gauss] body field.
// Sample k runs CascadeEstimator::update_attitude(gyro_k, accel_k, dt_k) with the log's
// own interval dt_k = t_k - t_{k-1} (4.5-9 ms on PX4 logs; the first sample uses
// t_1 - t_0), then fuses every magnetometer sample with t_mag <= t_k not fused yet
// (update_magnetometer: heading from the tilt-compensated field, norm/dip gated).
// Initial state: initial_euler if given, otherwise roll/pitch from the first accel sample
// (euler_from_gravity) and yaw from the first mag sample (heading_from_magnetometer) or 0;
// initial_gyro_bias if given, otherwise zero. The EKF starts with its params' initial
// covariance. The rate KF must run its full covariance recursion
// (rate.steady_state_gain = false), since dt varies.
// Per sample the result keeps the estimate after that sample's updates.

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/estimation/bias_augmented_ekf.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"

namespace quadrobust {

struct FlightLogReplayResult {
  Eigen::VectorXd time;                     ///< (N) [s], the input t
  RowMatrix<3> euler;                       ///< (N, 3) [rad] phi, theta, psi (psi wrapped)
  RowMatrix<3> gyro_bias;                   ///< (N, 3) [rad/s] body
  RowMatrix<3> body_rates;                  ///< (N, 3) [rad/s] KF Omega
  RowMatrix<3> body_angular_acceleration;   ///< (N, 3) [rad/s^2] KF alpha
  RowMatrix<3> euler_rates;                 ///< (N, 3) [rad/s] eq 6.21
  RowMatrix<3> euler_accelerations;         ///< (N, 3) [rad/s^2] eq 6.22
  RowMatrix<6> ekf_covariance_diagonal;     ///< (N, 6) [rad^2, (rad/s)^2]
  RowMatrix<6> rate_covariance_diagonal;    ///< (N, 6) [(rad/s)^2, (rad/s^2)^2]
  Eigen::VectorXi mag_used;                 ///< (M) 1 fused, 0 rejected, -1 after the last IMU sample
  Eigen::Vector3d initial_euler = Eigen::Vector3d::Zero();      ///< [rad] the start used
  Eigen::Vector3d initial_gyro_bias = Eigen::Vector3d::Zero();  ///< [rad/s] the start used
  std::uint64_t accel_updates_used = 0, accel_updates_skipped = 0, accel_updates_downweighted = 0;
  std::uint64_t mag_updates_used = 0, mag_updates_rejected = 0;
  double mag_norm_reference = 0.0;  ///< [gauss] the gate's reference (given or learnt)
  double mag_dip_reference = 0.0;   ///< [rad]
};

/// Runs the cascade over the log (see the header comment). Throws std::invalid_argument
/// for mismatched shapes, fewer than 2 samples, non-increasing or non-finite times,
/// non-finite readings, or rate.steady_state_gain set. Allocates only the result.
FlightLogReplayResult replay_flight_log(const CascadeEstimatorParams& params,
                                        const Eigen::Ref<const Eigen::VectorXd>& t,
                                        const Eigen::Ref<const RowMatrix<3>>& gyro,
                                        const Eigen::Ref<const RowMatrix<3>>& accel,
                                        const Eigen::Ref<const Eigen::VectorXd>& t_mag,
                                        const Eigen::Ref<const RowMatrix<3>>& mag,
                                        const std::optional<Eigen::Vector3d>& initial_euler = std::nullopt,
                                        const std::optional<Eigen::Vector3d>& initial_gyro_bias = std::nullopt);


// ---- the same log through the bias-augmented (aided inertial) EKF ----
//
// replay_flight_log_aided runs BiasAugmentedEkf (bias_augmented_ekf.hpp) over the log:
// sample k predicts with (gyro_k, accel_k) over dt_k (as above), then fuses every
// aiding sample with t_aid <= t_k not fused yet (velocity first, then position; a
// non-finite component means "not measured on this axis" and is skipped), then every
// magnetometer sample with t_mag <= t_k. Inputs in our frames (aid_position and
// aid_velocity world Z up). Initial state: initial_euler / initial_gyro_bias /
// initial_accel_bias if given (otherwise as replay_flight_log; accel bias zero);
// velocity and position from the first aiding sample at or before t_0 (the first one if
// none is; each non-finite component 0). With tilt_from_accelerometer (the start's
// roll/pitch were read from the accelerometer at rest, as the Python replay does), P0
// couples the tilt to the accelerometer bias (BiasAugmentedEkf::couple_tilt_to_accel_bias).

struct AidedReplayResult {
  Eigen::VectorXd time;                 ///< (N) [s]
  RowMatrix<3> euler;                   ///< (N, 3) [rad]
  RowMatrix<3> gyro_bias;               ///< (N, 3) [rad/s] body
  RowMatrix<3> accel_bias;              ///< (N, 3) [m/s^2] body
  RowMatrix<3> velocity;                ///< (N, 3) [m/s] world
  RowMatrix<3> position;                ///< (N, 3) [m] world
  Eigen::Matrix<double, Eigen::Dynamic, 15, Eigen::RowMajor> covariance_diagonal;  ///< (N, 15)
  Eigen::VectorXi aided;                ///< (N) 1 aided, 0 unaided (after the sample)
  Eigen::VectorXi bias_learning;        ///< (N) 1 when the accel bias could learn
  Eigen::Vector3d initial_euler = Eigen::Vector3d::Zero();
  Eigen::Vector3d initial_gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d initial_accel_bias = Eigen::Vector3d::Zero();
  std::uint64_t velocity_updates_used = 0, velocity_updates_rejected = 0;
  std::uint64_t position_updates_used = 0, position_updates_rejected = 0;
  std::uint64_t gravity_updates_used = 0, gravity_updates_skipped = 0;
  std::uint64_t mag_updates_used = 0, mag_updates_rejected = 0;
  std::uint64_t unaided_steps = 0, accel_bias_limited = 0;
};

/// Throws std::invalid_argument as replay_flight_log, and for aiding arrays whose rows
/// differ from t_aid's or a decreasing t_aid. Allocates only the result.
AidedReplayResult replay_flight_log_aided(const BiasAugmentedEkfParams& params,
                                          const Eigen::Ref<const Eigen::VectorXd>& t,
                                          const Eigen::Ref<const RowMatrix<3>>& gyro,
                                          const Eigen::Ref<const RowMatrix<3>>& accel,
                                          const Eigen::Ref<const Eigen::VectorXd>& t_mag,
                                          const Eigen::Ref<const RowMatrix<3>>& mag,
                                          const Eigen::Ref<const Eigen::VectorXd>& t_aid,
                                          const Eigen::Ref<const RowMatrix<3>>& aid_position,
                                          const Eigen::Ref<const RowMatrix<3>>& aid_velocity,
                                          const std::optional<Eigen::Vector3d>& initial_euler = std::nullopt,
                                          const std::optional<Eigen::Vector3d>& initial_gyro_bias = std::nullopt,
                                          const std::optional<Eigen::Vector3d>& initial_accel_bias = std::nullopt,
                                          bool tilt_from_accelerometer = true);

}  // namespace quadrobust
