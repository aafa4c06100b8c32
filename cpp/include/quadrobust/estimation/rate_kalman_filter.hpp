#pragma once
// Body-rate / angular-acceleration Kalman filter, the second stage of the cascade of
// thesis section 6.2.1 (eq 6.19-6.20).
//
// Per body axis the state is [Omega, alpha] (rate [rad/s], angular acceleration
// [rad/s^2]) with the constant-jerk discrete model
//   [Omega; alpha]_{k+1} = F [Omega; alpha]_k + G Gamma_k,   F = [1 T; 0 1],  G = [T^2/2; T],
// (eq 6.19 writes the left-hand side as the derivatives [Omega'; alpha'], but its
// right-hand side is the discrete transition: the model meant is
// [Omega; alpha]_{k+1} = [[I, T I], [0, I]] [Omega; alpha]_k + [0.5 T^2 I; T I] Gamma_k,
// which is what is implemented). The jerk Gamma is white:
// a continuous white jerk of density S [rad/s^3/sqrt(Hz)] held over a step has
// variance S^2 / T, so Q = (S^2 / T) G G^T (this keeps the model consistent when T
// varies from sample to sample, as on real IMU logs).
// Measurement (eq 6.20): the bias-compensated gyro z = w_gyro - b_hat = Omega + v,
// v white with per-sample std sigma_z.
//
// The three axes share F, Q and R, so their covariances are identical and do not depend
// on the data: one 2x2 recursion serves all three (P update in Joseph form and
// symmetrised). Because the model is LTI for a fixed T, steady_state_gain = true
// precomputes the stationary gain at the construction T (the recursion iterated to
// convergence) and uses it with the stationary P; it then requires every step's T to
// equal the construction T. The default runs the full recursion.
//
// Bandwidth. In steady state the filter is a second-order tracking loop around the
// gyro with natural frequency w_n ~= sqrt(S / (sigma_z sqrt(T))) (continuous limit:
// Omega'' = jerk, measurement noise density sigma_z sqrt(T)), damping 1/sqrt(2).
// Defaults, for the simulator at 1 kHz with ImuParams defaults:
//  - measurement_noise_std = 1.8665e-4 / sqrt(1e-3) = 5.9e-3 rad/s, the gyro's
//    per-sample noise (the EKF's bias estimate error is far smaller);
//  - jerk_noise_density = 3.0 rad/s^3/sqrt(Hz), which gives w_n = sqrt(3 / 1.8665e-4)
//    = 127 rad/s (20 Hz): fast enough to pass the angular accelerations the attitude
//    loops (a few tens of rad/s) act on and the 15 Hz fundamental of the eq 8.2
//    disturbance, slow enough to keep the alpha noise near 0.3 rad/s^2.
//  - initial_rate_std 0.1 rad/s, initial_acceleration_std 10 rad/s^2 (reset at rest,
//    but a vehicle can be started spinning).

#include <Eigen/Core>

namespace quadrobust {

struct RateKalmanFilterParams {
  double jerk_noise_density = 3.0;        ///< S [rad/s^3/sqrt(Hz)], > 0
  double measurement_noise_std = 5.9e-3;  ///< sigma_z per sample [rad/s], > 0
  double initial_rate_std = 0.1;          ///< P0 of Omega [rad/s], > 0
  double initial_acceleration_std = 10.0; ///< P0 of alpha [rad/s^2], > 0
  bool steady_state_gain = false;         ///< precomputed stationary gain (fixed T only)

  /// Throws std::invalid_argument naming the first field that is non-finite or out of range
  /// (every std / density: > 0 with a representable square, 1.5e-154..1.3e154).
  void validate() const;
};

class RateKalmanFilter {
 public:
  /// Validates params; dt [s] > 0 is the nominal sample period.
  RateKalmanFilter(const RateKalmanFilterParams& params, double dt);

  /// State to [rate, acceleration], P to its initial value.
  void reset(const Eigen::Vector3d& rate = Eigen::Vector3d::Zero(),
             const Eigen::Vector3d& acceleration = Eigen::Vector3d::Zero());

  /// One predict + update with z = gyro - b_hat [rad/s] over the nominal dt.
  void update(const Eigen::Vector3d& measured_rate) { update(measured_rate, dt_); }
  /// As above over this step's dt [s] (> 0; equal to the nominal dt in steady-state mode).
  void update(const Eigen::Vector3d& measured_rate, double dt);

  const Eigen::Vector3d& rate() const { return rate_; }
  const Eigen::Vector3d& acceleration() const { return acceleration_; }
  /// The shared per-axis covariance [[P_OO, P_Oa], [P_Oa, P_aa]].
  const Eigen::Matrix2d& axis_covariance() const { return p_; }
  /// [P_OO x3, P_aa x3].
  Eigen::Matrix<double, 6, 1> covariance_diagonal() const;
  /// Gain [K_Omega, K_alpha] of the last update.
  const Eigen::Vector2d& gain() const { return gain_; }
  /// The stationary gain for the nominal dt (computed at construction in both modes).
  const Eigen::Vector2d& steady_state_gain() const { return steady_gain_; }
  /// Natural frequency sqrt(S / (sigma_z sqrt(dt))) of the continuous-limit loop [rad/s].
  double natural_frequency() const;
  const RateKalmanFilterParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  /// One covariance recursion step: returns the gain, updates p.
  Eigen::Vector2d covariance_step(Eigen::Matrix2d& p, double dt) const;

  RateKalmanFilterParams params_;
  double dt_;
  double meas_var_;
  Eigen::Vector3d rate_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_ = Eigen::Vector3d::Zero();
  Eigen::Matrix2d p_ = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d p_steady_ = Eigen::Matrix2d::Identity();
  Eigen::Vector2d gain_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d steady_gain_ = Eigen::Vector2d::Zero();
};

}  // namespace quadrobust
