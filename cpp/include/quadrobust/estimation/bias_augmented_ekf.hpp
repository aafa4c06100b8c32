#pragma once
// Aided inertial EKF with gyro- AND accelerometer-bias states: the optional extension of
// the thesis's attitude EKF (attitude_ekf.hpp, eq 6.15, which stays the estimator of the
// chapter 6 experiments). Meant for recorded flights with position/velocity aiding
// (vision or GNSS; the PX4 replay feeds EKF2's vehicle_local_position), where a constant
// accelerometer bias otherwise shows up as a constant tilt error (the thesis EKF reads
// f - b as gravity: a 0.054 m/s^2 y bias is a 0.32 deg roll offset).
//
// Structure: error-state (indirect) EKF, quaternion nominal attitude.
//   Nominal x = (q, v, p, b_g, b_a): q body -> world (world Z up, body z up: the frames
//   of the rest of the library), v, p world [m/s, m], b_g [rad/s], b_a [m/s^2] body.
//   Error dx (15) = [dtheta (world-frame rotation error, R_true = Exp(dtheta) R),
//                    dv, dp, db_g, db_a].
//   Why: the accelerometer-bias states need velocity/position states (below), so the
//   filter is an INS, and an INS flies through any attitude; Euler angles (the thesis
//   EKF) are singular at 90 deg pitch and their Jacobians couple the three angles, the
//   error state is small and local (first-order exact), the quaternion stays normalised
//   and the covariance stays 15x15 instead of 16x16 with a norm constraint. The error is
//   expressed in the world frame so that its first two components are the tilt error
//   and the third the heading error (what the gates and the Euler output talk about).
//
// Process model, gyro and accelerometer as inputs (u_w = w - b_g, u_f = f - b_a):
//   q+ = q (x) Exp(u_w dt)     (body-frame increment, exact for a constant rate)
//   a  = (R u_f + R+ u_f) / 2 - g e_z    (trapezoid over the step)
//   p+ = p + v dt + a dt^2 / 2,  v+ = v + a dt,  biases: random walks.
// Error dynamics (first order, F = I + A dt with R the rotation at the step's middle):
//   dtheta' = -R db_g - R n_g,   dv' = -[R u_f]x dtheta - R db_a - R n_a,   dp' = dv,
//   db_g' = n_bg,   db_a' = n_ba.
// Noises are isotropic, so R n R' has the same covariance as n and Q is diagonal:
//   Q = dt diag(N_g^2 I, N_a^2 I, 0, N_bg^2 I, N_ba^2 I).
//
// Measurements (each axis a scalar update; R diagonal, so sequential scalar updates
// on one linearisation point equal the batch update; the corrections dx of one call
// are accumulated and injected at the end, then dx = 0):
//   - update_velocity(v_w): H = [0 I 0 0 0];  update_position(p_w): H = [0 0 I 0 0];
//     each axis gated on its normalised innovation y^2 / S > gate^2 (rejected, counted);
//   - update_magnetometer(m_b) / update_heading(psi): yaw psi = atan2(R10, R00),
//     dpsi/ddtheta = [-R00 R20, -R10 R20, R00^2 + R10^2] / (R00^2 + R10^2);
//     the field vector is gated on its norm and inclination (as AttitudeEkf);
//   - the accelerometer as a gravity reference, unaided only (below; fusing it also while
//     aided, as EKF2_IMU_CTRL bit 2 lets EKF2 do, made the PX4 replay worse: roll 1.5 deg
//     RMS instead of 0.3, since a multirotor's horizontal specific force is rotor drag,
//     not gravity): the low-passed
//     specific force against h = R' g e_z + b_a, H = [R' [g e_z]x, 0, 0, 0, I], norm gate
//     | |f| - g | <= accel_gate g as the thesis EKF.
// Gains are those of the Kalman filter, except that rows of states that must not move
// (a held bias, below) are zeroed; the covariance update is then the Joseph form, which
// is right for any gain: P+ = P - k (Ph)' - (Ph) k' + S k k'  (rank-2, O(n^2)).
//
// Observability (what makes the accelerometer bias visible, and what happens when not).
//   The accelerometer bias enters the velocity through R b_a, a tilt error through
//   [g e_z]x dtheta: at constant attitude a horizontal body bias and a tilt error of
//   b / g give exactly the same velocity error, so from the accelerometer alone (the
//   thesis EKF's gravity reference) and even with velocity aiding at a constant attitude
//   only their sum is known (at rest the estimate keeps the prior's split). They separate
//   when the attitude changes (tilt changes, and above all yaw changes, which rotate a
//   body bias in the world while the tilt error stays put) AND velocity or position is
//   measured independently of the attitude. The vertical bias is observable from the
//   vertical velocity at any attitude.
//   Without aiding (no accepted velocity/position sample for aiding_timeout seconds,
//   and before the first one) the filter is "unaided": it falls back to the thesis
//   EKF's model, the low-passed accelerometer as gravity reference, corrected by the
//   held accelerometer bias; the accelerometer-bias states are HELD (zero gain, no
//   process noise: they keep the last aided estimate and its variance), velocity and
//   position are kept bounded by a fake position measurement (the position at the loss
//   of aiding, std unaided_position_std, as EKF2's EKF2_NOAID_NOISE) that may correct
//   only velocity and position. Bias learning is also held while |f| >
//   bias_learning_accel_limit or |w| > bias_learning_gyro_limit (EKF2_ABL_ACCLIM /
//   EKF2_ABL_GYRLIM: strong manoeuvres, where scale factors and misalignments alias
//   into the bias). Bounds: the bias variances never exceed their initial values (a row
//   and column rescaling, which keeps P positive definite) and each accelerometer-bias
//   component is limited to +-accel_bias_limit (EKF2_ABL_LIM; counted in
//   accel_bias_limited()).
//   The split at the start: a tilt read from the accelerometer at rest already holds the
//   bias (couple_tilt_to_accel_bias() writes that correlation into P0); with independent
//   priors, the velocity aiding at rest would split the sum by the ratio of the priors.
//   Not modelled (first order): the covariance reset of the error injection
//   (I - [dtheta/2]x, dtheta is a few mrad), lever arms, scale factors, delays.
//
// Meant for: flights with position or velocity aiding (vision, GNSS, motion capture) and
// gentle manoeuvres (the IMU model has no scale factors or lever arms); the horizontal
// accelerometer bias converges only as fast as the attitude, above all the heading,
// changes (on the PX4 test flight, 13 deg of yaw in all, its std falls from 0.2 to
// 0.11 m/s^2 only). Without aiding it behaves as the thesis EKF with a held bias.
//
// Defaults: the simulator's IMU (ImuParams white-noise densities and gyro-bias walk),
// an accelerometer-bias walk of 3e-4 m/s^3/sqrt(Hz) (EKF2's default EKF2_ACC_B_NOISE,
// 3e-3 per 10 ms step), aiding of 0.1 m / 0.1 m/s with 5-sigma gates, and EKF2's
// defaults for the timeout (5 s), the fake position (10 m), the bias limits (0.4 m/s^2,
// 25 m/s^2, 3 rad/s) and the initial accelerometer-bias std (0.2 m/s^2). The PX4 replay
// derives its own from the log's EKF2 parameters (python/quadrobust/flight_data.py,
// px4_extended_params). Allocates nothing after construction.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace quadrobust {

struct BiasAugmentedEkfParams {
  double gyro_noise_density = 1.8665e-4;     ///< N_g [rad/s/sqrt(Hz)], > 0
  double gyro_bias_random_walk = 3.8785e-5;  ///< N_bg [rad/s^2/sqrt(Hz)], > 0
  double accel_noise_density = 1.86e-3;      ///< N_a [m/s^2/sqrt(Hz)], > 0
  double accel_bias_random_walk = 3e-4;      ///< N_ba [m/s^3/sqrt(Hz)], > 0
  double velocity_noise_std = 0.1;           ///< aiding velocity, per sample and axis [m/s], > 0
  double position_noise_std = 0.1;           ///< aiding position, per sample and axis [m], > 0
  double velocity_gate = 5.0;                ///< innovation gate [sigma], >= 0; 0 = none
  double position_gate = 5.0;                ///< innovation gate [sigma], >= 0; 0 = none
  double aiding_timeout = 5.0;               ///< [s] > 0: unaided after this long without aiding
  double unaided_position_std = 10.0;        ///< fake position when unaided, per sample [m], > 0
  double gravity_noise_std = 1.0;            ///< accelerometer as gravity reference, per sample [m/s^2], > 0
  double accel_gate = 0.1;                   ///< gravity reference norm gate [-], >= 0; 0 = none
  double accel_lowpass_cutoff = 5.0;         ///< gravity reference low-pass [Hz], >= 0; 0 = none
  double yaw_noise_std = 0.2;                ///< heading measurement [rad], > 0
  bool use_magnetometer = true;              ///< fuse update_magnetometer() samples
  double mag_norm_gate = 0.15;               ///< [-] >= 0; 0 = no norm gate
  double mag_dip_gate = 0.0;                 ///< [rad] in [0, pi]; 0 = no inclination gate
  int mag_reference_samples = 1;             ///< first samples that set the gate's references, >= 1
  double mag_declination = 0.0;              ///< magnetic north from world +X about +Z [rad]
  double bias_learning_accel_limit = 25.0;   ///< hold the accel bias above this |f| [m/s^2], > 0
  double bias_learning_gyro_limit = 3.0;     ///< hold the accel bias above this |w| [rad/s], > 0
  double accel_bias_limit = 0.4;             ///< |b_a| per axis [m/s^2], > 0
  double initial_tilt_std = 0.02;            ///< P0 roll/pitch error [rad], > 0
  double initial_yaw_std = 0.2;              ///< P0 heading error [rad], > 0
  double initial_velocity_std = 0.5;         ///< [m/s], > 0
  double initial_position_std = 0.5;         ///< [m], > 0
  double initial_gyro_bias_std = 2e-3;       ///< [rad/s], > 0 (also the variance cap)
  double initial_accel_bias_std = 0.2;       ///< [m/s^2], > 0 (also the variance cap)
  double gravity = 9.80665;                  ///< g [m/s^2], > 0

  /// Throws std::invalid_argument naming the first field that is non-finite or out of
  /// range (stds squared into variances must stay representable, 1.5e-154..1.3e154).
  void validate() const;
};

class BiasAugmentedEkf {
 public:
  static constexpr int kStates = 15;
  using Vector15 = Eigen::Matrix<double, kStates, 1>;
  using Matrix15 = Eigen::Matrix<double, kStates, kStates>;
  /// Offsets of the error-state blocks.
  enum Block : int { kAttitude = 0, kVelocity = 3, kPosition = 6, kGyroBias = 9, kAccelBias = 12 };

  /// Validates params.
  explicit BiasAugmentedEkf(const BiasAugmentedEkfParams& params);

  /// Sets the nominal state (ZYX Euler angles [rad], our frames), P to its initial
  /// diagonal, the filter unaided (until the first accepted aiding sample), counters and
  /// learnt magnetometer references cleared.
  void reset(const Eigen::Vector3d& euler, const Eigen::Vector3d& velocity,
             const Eigen::Vector3d& position, const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero(),
             const Eigen::Vector3d& accel_bias = Eigen::Vector3d::Zero());

  /// For a start whose roll/pitch came from the accelerometer at rest (f = R' g e_z + b_a,
  /// so the tilt read from it is off by exactly the bias's image): replaces the tilt
  /// rows of P by those of dtheta_xy = G db_a + e, G = [-R(1, :); R(0, :)] / g (e the
  /// independent part, std initial_tilt_std; so the velocity aiding at rest cannot
  /// "learn" a split of tilt and bias that only attitude changes can tell). Call right
  /// after reset().
  void couple_tilt_to_accel_bias();

  /// Time update over dt [s] (> 0) with the gyro [rad/s] and the specific force [m/s^2]
  /// (body) as inputs; when unaided, also the gravity-reference and fake-position
  /// updates. Allocates nothing.
  void predict(const Eigen::Vector3d& gyro, const Eigen::Vector3d& specific_force, double dt);

  /// Aiding velocity (world) [m/s]; returns how many axes were fused (0-3).
  int update_velocity(const Eigen::Vector3d& velocity_world);
  /// Aiding position (world) [m]; returns how many axes were fused (0-3).
  int update_position(const Eigen::Vector3d& position_world);
  /// Ungated heading measurement psi [rad] (innovation wrapped) with std yaw_noise_std.
  void update_heading(double yaw_measured);
  /// Heading from the body field [gauss] (tilt-compensated with the estimate), gated as
  /// AttitudeEkf's; true if fused; false (nothing done) if use_magnetometer is off.
  bool update_magnetometer(const Eigen::Vector3d& mag_body);

  const BiasAugmentedEkfParams& params() const { return params_; }
  const Eigen::Quaterniond& attitude() const { return q_; }
  /// ZYX Euler angles [rad] of the attitude (yaw in (-pi, pi]).
  Eigen::Vector3d euler() const;
  const Eigen::Vector3d& velocity() const { return v_; }
  const Eigen::Vector3d& position() const { return p_; }
  const Eigen::Vector3d& gyro_bias() const { return bg_; }
  const Eigen::Vector3d& accel_bias() const { return ba_; }
  const Matrix15& covariance() const { return cov_; }
  Vector15 covariance_diagonal() const { return cov_.diagonal(); }
  /// true while a velocity or position sample was accepted within aiding_timeout.
  bool aided() const { return aided_; }
  /// true when the last predict() let the accelerometer-bias states learn.
  bool accel_bias_learning() const { return learning_; }

  std::uint64_t velocity_updates_used() const { return vel_used_; }
  std::uint64_t velocity_updates_rejected() const { return vel_rejected_; }
  std::uint64_t position_updates_used() const { return pos_used_; }
  std::uint64_t position_updates_rejected() const { return pos_rejected_; }
  std::uint64_t gravity_updates_used() const { return grav_used_; }
  std::uint64_t gravity_updates_skipped() const { return grav_skipped_; }
  std::uint64_t mag_updates_used() const { return mag_used_; }
  std::uint64_t mag_updates_rejected() const { return mag_rejected_; }
  std::uint64_t unaided_steps() const { return unaided_steps_; }
  std::uint64_t accel_bias_limited() const { return bias_limited_; }

  /// The error-state transition F = I + A dt of one step (exposed for tests).
  static Matrix15 transition_matrix(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& corrected_force,
                                    double dt);

 private:
  /// One scalar measurement with row h, residual (z - h(x_nominal)), variance r, gate
  /// [sigma] (0 = none), gain mask; corrections accumulate into dx_. true if fused.
  bool fuse_scalar(const Vector15& h, double residual, double variance, double gate, const Vector15& mask);
  /// Adds dx_ to the nominal state and clears it.
  void inject();
  void gravity_update();
  void fake_position_update();
  void limit_bias_covariance(int block, double cap);

  BiasAugmentedEkfParams params_;
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero(), p_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bg_ = Eigen::Vector3d::Zero(), ba_ = Eigen::Vector3d::Zero();
  Matrix15 cov_ = Matrix15::Identity();
  Vector15 dx_ = Vector15::Zero();
  Vector15 mask_all_, mask_no_accel_bias_, mask_position_only_;
  Eigen::Vector3d accel_filtered_ = Eigen::Vector3d::Zero();
  bool accel_filter_started_ = false;
  Eigen::Vector3d held_position_ = Eigen::Vector3d::Zero();
  double time_ = 0.0, last_aiding_time_ = 0.0;
  bool ever_aided_ = false, aided_ = false, learning_ = false;
  double mag_norm_ref_ = 0.0, mag_dip_ref_ = 0.0, mag_norm_sum_ = 0.0, mag_dip_sum_ = 0.0;
  int mag_learnt_ = 0;
  std::uint64_t vel_used_ = 0, vel_rejected_ = 0, pos_used_ = 0, pos_rejected_ = 0;
  std::uint64_t grav_used_ = 0, grav_skipped_ = 0, mag_used_ = 0, mag_rejected_ = 0;
  std::uint64_t unaided_steps_ = 0, bias_limited_ = 0;
};

}  // namespace quadrobust
