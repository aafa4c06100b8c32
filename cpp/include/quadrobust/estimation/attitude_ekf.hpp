#pragma once
// Attitude + gyro-bias extended Kalman filter, the first stage of the cascade of
// thesis section 6.2.1 (eq 6.15-6.18).
//
// State x = [phi, theta, psi, b_wx, b_wy, b_wz] (ZYX Euler angles, world Z up,
// R = Rz(psi) Ry(theta) Rx(phi) body -> world; gyro bias in the body frame).
//
// Process model (eq 6.15-6.16), the gyroscope is the input:
//   Theta' = T(Theta) (w_gyro - b),   b' = 0,   plus white process noise:
//   gyro white noise of density N_g enters the angles through T, the bias walks
//   with density N_b.
// Discretisation: explicit midpoint (RK2) over the sample interval dt with the gyro
// held (it is the mean rate over the interval on real IMUs):
//   u = w - b,  f(Theta) = T(Theta) u,
//   Theta_m = Theta + dt/2 f(Theta),   Theta+ = Theta + dt f(Theta_m).
// Its exact Jacobian, with J(Theta) = d(T(Theta) u)/dTheta, is
//   dTheta+/dTheta = I + dt J(Theta_m) (I + dt/2 J(Theta))
//   dTheta+/db     = -dt (T(Theta_m) + dt/2 J(Theta_m) T(Theta)),
// and with a = s_phi u_y + c_phi u_z, c = c_phi u_y - s_phi u_z:
//   J(:, phi)   = [tan(theta) c, -a, c / c_theta]
//   J(:, theta) = [a / c_theta^2, 0, a s_theta / c_theta^2]
//   J(:, psi)   = 0.
// (Tested against central differences of the map.) Forward Euler would cost the same
// Jacobian work; the midpoint rule keeps the O(dt^2) integration error per step out of
// the gyro-only drift over long mag-less stretches. Process noise per step:
//   Q = diag(T T^T N_g^2 dt, N_b^2 dt I), T at the step's start (first order in dt).
//
// Accelerometer (eq 6.17-6.18, re-derived). The accelerometer measures specific force
// f = R^T (a_world + g e_z) (Z up: +g on body z at rest). Writing a_world through the
// body velocity v_B, R^T a_world = v_B' + w x v_B; like the thesis we drop v_B' and keep
//   h_acc(x) = g R^T e_z + (w - b) x v_B,   R^T e_z = [-s_theta, s_phi c_theta, c_phi c_theta].
// The thesis prints K = [s_theta, s_phi c_theta, c_phi c_theta] with the opposite sign of
// the first entry, writes the model as w x V_r - g K (its z axis points down), and calls
// the velocity V_r in the equation and V_B in the text. Without a body velocity (the
// default, and what a vehicle without airspeed/velocity aiding has) the term is zero.
// Jacobian: d h / d phi = g [0, c_phi c_theta, -s_phi c_theta],
//           d h / d theta = g [-c_theta, -s_phi s_theta, -c_phi s_theta],
//           d h / d psi = 0,  d h / d b = skew(v_B)   (since (w - b) x v = -v x (w - b)).
// While the vehicle accelerates, f is not the gravity direction (ARCHITECTURE.md); three
// defences, all optional:
//  - accel_noise_std is meant to cover the unmodelled acceleration, not only sensor noise,
//    which makes the filter lean on the gyro over seconds (the tilt correction's time
//    constant for small angles is about (accel_noise_std / g) sqrt(dt) / N_g);
//  - the norm gate: when | |f| - g | > accel_gate g the update is skipped, or (mode
//    inflate) its noise variance is scaled by (| |f| - g | / (accel_gate g))^2;
//  - a first-order low-pass on f before the update (cut-off accel_lowpass_cutoff,
//    alpha = 1 - exp(-2 pi f_c dt) with the interval of the last predict): rotor
//    vibration aliases into the whole band of a 200 Hz IMU and reaches several m/s^2 on
//    real airframes. The gate acts on the filtered value. The low-pass delays the tilt
//    information by about 1 / (2 pi f_c), harmless when the correction time constant is
//    seconds.
//
// Compass (eq 6.17, psi_mag): a scalar measurement of psi, innovation wrapped to
// (-pi, pi]; the yaw state is kept wrapped to (-pi, pi] after every step, so a trajectory
// across +-pi gives no 2 pi jump. Two entry points:
//  - update_compass(psi_mag, mag_body): the simulator's compass heading (ImuMeasurement::yaw),
//    gated on the field vector it came from;
//  - update_magnetometer(mag_body): the heading computed here from the field vector,
//    tilt-compensated with the current roll/pitch estimate (heading_from_magnetometer),
//    for logs that record the field only.
// Magnetometer gate (near motors, power wires and steel the field is distorted): a sample
// is rejected when | |B| - B_ref | > mag_norm_gate B_ref, or (mag_dip_gate > 0) when its
// inclination differs from the reference dip by more than mag_dip_gate. The references
// are given (mag_norm_reference > 0, with mag_dip_reference) or learnt as the mean norm
// and dip of the first mag_reference_samples samples (those are fused ungated).
//
// Covariance: the accelerometer update with a body velocity is in Joseph form,
//   P = (I - K H) P (I - K H)^T + K R K^T,   then P = (P + P^T) / 2.
// For the optimal gain that form equals the Schur complement P - P H' S^-1 H P, and two
// updates use an exactly equivalent cheaper form of it (P stays symmetric positive
// definite over long runs either way; tested over 1e5 steps):
//  - compass (H = e_3^T): the rank-1 downdate P - S k k^T;
//  - accelerometer without a body velocity (the simulator's and the flight-log
//    replay's case): H = [h_a 0] with the 3x2 block h_a of the two tilt angles and
//    R = r I. Then with C = P(:, 0:1), N = h_a' h_a, A = N C(0:1, :) + r I,
//      K y = C A^-1 h_a' y   and   P - K S K' = P - C (A^-1 N) C',
//    (push-through identity: P H' S^-1 = C h_a' (h_a P11 h_a' + r I)^-1
//    = C (N P11 + r I)^-1 h_a'), a rank-2 update with one 2x2 inverse instead of
//    the 3x3 one and the 6x3 products (A^-1 N is symmetric; it is symmetrised against
//    rounding). A test checks it against the Joseph form to 1e-12.
// The prediction exploits F = [A B; 0 I] blockwise (the hot loop's cost, README
// "Benchmarks").
//
// Defaults are chosen for the simulator (ImuParams defaults, cpp/src/sim/scenario.cpp
// hover preset, 1 kHz):
//  - gyro_noise_density 1.8665e-4 rad/s/sqrt(Hz) and gyro_bias_random_walk
//    3.8785e-5 rad/s^2/sqrt(Hz): the ImuParams values (PX4 SITL / ADIS16448);
//  - accel_noise_std 0.5 m/s^2: the sensor's own noise is only 1.86e-3/sqrt(1e-3)
//    = 0.06 m/s^2 per sample, but a vehicle hovering in light turbulence accelerates by a
//    few tenths of a m/s^2, which the gravity model does not know about; 0.5 m/s^2
//    (about 0.05 g) covers it, giving a tilt-correction time constant of about
//    (0.5 / 9.8) sqrt(1e-3) / 1.87e-4 = 8.6 s at 1 kHz;
//  - yaw_noise_std 0.01 rad: ImuParams::yaw_noise_std;
//  - initial_angle_std 0.35 rad (20 deg) and initial_bias_std 0.02 rad/s: an initial
//    attitude only roughly known, a MEMS turn-on bias up to ~1 deg/s (the preset's gyro
//    bias is 0.01 rad/s);
//  - accel_gate 0.1 (skip when |f| is more than 10 % off g), low-pass off (the simulator
//    has no vibration), magnetometer on with a 15 % norm gate learnt from 10 samples.
// The PX4 replay (flight_log_replay.hpp, python/quadrobust/flight_data.py) passes its own
// values, derived from the EKF2 parameters and the log's IMU noise, documented there.

#include <Eigen/Core>
#include <cstdint>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

/// What the accelerometer gate does with a sample whose norm is too far from g.
enum class AccelGateMode {
  skip,     ///< no update
  inflate,  ///< update with the noise variance scaled by (deviation / gate)^2 (skip if that overflows)
};

struct AttitudeEkfParams {
  double gyro_noise_density = 1.8665e-4;     ///< N_g [rad/s/sqrt(Hz)], > 0
  double gyro_bias_random_walk = 3.8785e-5;  ///< N_b [rad/s^2/sqrt(Hz)], > 0
  double accel_noise_std = 0.5;              ///< per sample, per axis [m/s^2], > 0
  double yaw_noise_std = 0.01;               ///< compass heading, per sample [rad], > 0
  double initial_angle_std = 0.35;           ///< P0 of phi, theta, psi [rad], > 0
  double initial_bias_std = 0.02;            ///< P0 of the bias [rad/s], > 0
  double gravity = 9.8;                      ///< g [m/s^2], > 0
  double accel_gate = 0.1;                   ///< [-] >= 0; 0 = no gate
  AccelGateMode accel_gate_mode = AccelGateMode::skip;
  double accel_lowpass_cutoff = 0.0;         ///< [Hz] >= 0; 0 = no low-pass
  bool use_magnetometer = true;              ///< fuse the compass / magnetometer heading
  double mag_norm_gate = 0.15;               ///< [-] >= 0; 0 = no norm gate
  double mag_dip_gate = 0.0;                 ///< [rad] >= 0; 0 = no inclination gate
  double mag_norm_reference = 0.0;           ///< [gauss] >= 0; 0 = learn (norm and dip)
  double mag_dip_reference = 0.0;            ///< [rad] in [-pi/2, pi/2], used when the norm is given
  int mag_reference_samples = 10;            ///< samples to learn the references from, >= 1
  double mag_declination = 0.0;              ///< magnetic north from world +X about +Z [rad] (update_magnetometer)

  /// Throws std::invalid_argument naming the first field that is non-finite or out of range
  /// (the noise and initial stds: > 0 with a representable square, 1.5e-154..1.3e154).
  void validate() const;
};

/// Roll and pitch [rad] of a vehicle at rest from its specific force f (Z up:
/// f = g [-s_theta, s_phi c_theta, c_phi c_theta]); the yaw entry is 0.
Eigen::Vector3d euler_from_gravity(const Eigen::Vector3d& specific_force);

/// Heading psi [rad] in (-pi, pi] from the body-frame field: the field is levelled with
/// roll/pitch (m_h = Ry(theta) Rx(phi) m_body = Rz(-psi) m_world) and
/// psi = atan2(-m_h.y, m_h.x) + declination.
double heading_from_magnetometer(const Eigen::Vector3d& mag_body, double roll, double pitch,
                                 double declination = 0.0);

/// Inclination (dip) [rad] of the body-frame field, positive when it points below the
/// horizon (Z up): atan2(-m_h.z, |m_h.xy|).
double magnetic_dip(const Eigen::Vector3d& mag_body, double roll, double pitch);

class AttitudeEkf {
 public:
  using Vector6 = Vector6d;
  using Matrix6 = Eigen::Matrix<double, 6, 6>;

  /// Validates params.
  explicit AttitudeEkf(const AttitudeEkfParams& params);

  /// Sets the state, P to its initial value, clears the low-pass, counters and learnt
  /// magnetometer references.
  void reset(const Eigen::Vector3d& euler, const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero());

  /// Time update over dt [s] (> 0) with the gyro reading [rad/s] as input. Allocates nothing.
  void predict(const Eigen::Vector3d& gyro, double dt);

  /// Accelerometer update with the specific force [m/s^2] (body). Returns true if the
  /// sample was fused (possibly down-weighted), false if the gate skipped it.
  bool update_accelerometer(const Eigen::Vector3d& specific_force);
  /// As above with the body velocity v_B [m/s] in the model (the w x v_B term).
  bool update_accelerometer(const Eigen::Vector3d& specific_force, const Eigen::Vector3d& body_velocity);

  /// Ungated heading update with psi_mag [rad] (any value; the innovation is wrapped).
  void update_yaw(double yaw_measured);
  /// Heading update with psi_mag [rad] gated on the field vector mag_body [gauss] it
  /// was computed from. Returns true if fused. No-op (false) if use_magnetometer is off.
  bool update_compass(double yaw_measured, const Eigen::Vector3d& mag_body);
  /// Heading from the field vector (tilt-compensated with the estimate), gated as above.
  bool update_magnetometer(const Eigen::Vector3d& mag_body);

  const AttitudeEkfParams& params() const { return params_; }
  const Vector6& state() const { return x_; }
  Eigen::Vector3d euler() const { return x_.head<3>(); }
  /// Sines and cosines of euler(), recomputed only when the angles have changed since
  /// the last call: the next predict() starts from them, so a user of the estimate (the
  /// cascade's rotation and Euler-rate maps) and the prediction share one evaluation.
  const EulerTrig& euler_trig() const;
  Eigen::Vector3d gyro_bias() const { return x_.tail<3>(); }
  const Matrix6& covariance() const { return p_; }
  Vector6 covariance_diagonal() const { return p_.diagonal(); }
  /// The low-passed specific force the last accelerometer update used [m/s^2].
  const Eigen::Vector3d& filtered_specific_force() const { return accel_filtered_; }

  std::uint64_t accel_updates_used() const { return accel_used_; }
  std::uint64_t accel_updates_skipped() const { return accel_skipped_; }
  std::uint64_t accel_updates_downweighted() const { return accel_downweighted_; }
  std::uint64_t mag_updates_used() const { return mag_used_; }
  std::uint64_t mag_updates_rejected() const { return mag_rejected_; }
  /// Reference field norm [gauss] and dip [rad] the gate uses (0 until learnt).
  double mag_norm_reference() const { return mag_norm_ref_; }
  double mag_dip_reference() const { return mag_dip_ref_; }

  // ---- the models, exposed for tests ----
  /// The discrete process map x+ = F(x, gyro, dt) (midpoint rule, yaw wrapped).
  static Vector6 propagate(const Vector6& x, const Eigen::Vector3d& gyro, double dt);
  /// d x+ / d x of propagate().
  static Matrix6 propagation_jacobian(const Vector6& x, const Eigen::Vector3d& gyro, double dt);
  /// h_acc(x) = g R^T e_z + (gyro - b) x v_B [m/s^2].
  static Eigen::Vector3d accelerometer_model(const Vector6& x, double gravity,
                                             const Eigen::Vector3d& gyro,
                                             const Eigen::Vector3d& body_velocity);
  /// d h_acc / d x.
  static Eigen::Matrix<double, 3, 6> accelerometer_jacobian(const Vector6& x, double gravity,
                                                            const Eigen::Vector3d& body_velocity);

 private:
  bool accelerometer_update(const Eigen::Vector3d& specific_force, const Eigen::Vector3d& body_velocity);
  /// true if the field passes the gates (learning the references first).
  bool magnetometer_accepted(const Eigen::Vector3d& mag_body);
  void wrap_yaw_state();

  AttitudeEkfParams params_;
  Vector6 x_ = Vector6::Zero();
  Matrix6 p_ = Matrix6::Identity();
  // Cache of euler_trig() (a pure function of x_; mutable so that the const accessor can
  // fill it). NaN angles never compare equal, so a NaN state is recomputed every time.
  mutable EulerTrig trig_{Eigen::Vector3d::Zero()};
  mutable Eigen::Vector3d trig_euler_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_gyro_ = Eigen::Vector3d::Zero();
  double last_dt_ = 0.0;
  Eigen::Vector3d accel_filtered_ = Eigen::Vector3d::Zero();
  bool accel_filter_started_ = false;
  double accel_var_, yaw_var_, gyro_var_density_, bias_var_density_;
  std::uint64_t accel_used_ = 0, accel_skipped_ = 0, accel_downweighted_ = 0;
  std::uint64_t mag_used_ = 0, mag_rejected_ = 0;
  double mag_norm_ref_ = 0.0, mag_dip_ref_ = 0.0;
  double mag_norm_sum_ = 0.0, mag_dip_sum_ = 0.0;
  int mag_learnt_ = 0;
};

}  // namespace quadrobust
