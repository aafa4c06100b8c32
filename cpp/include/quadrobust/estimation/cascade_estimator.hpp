#pragma once
// The cascaded estimator of thesis section 6.2.1 (Fig 6.2): the attitude + gyro-bias
// EKF (attitude_ekf.hpp, eq 6.15-6.18) feeding a rate / angular-acceleration KF
// (rate_kalman_filter.hpp, eq 6.19-6.20) with the bias-compensated gyro, then the
// Euler rates and accelerations of eq 6.21-6.23, plus the position/velocity observer of
// the PassThroughEstimator. It is the drop-in alternative to PassThroughEstimator: it
// fills the same StateEstimate, from the sensors only (no truth).
//
// One update, in this order:
//   1. EKF predict with the gyro over dt;
//   2. EKF accelerometer update (gated / low-passed as configured), without the
//      w x v_B term: the thesis keeps it but drops v_B', which is of the same size or
//      larger in manoeuvres, and the only velocity here is the observer's, itself built on
//      this attitude; AttitudeEkf::update_accelerometer(f, v_B) offers it to callers with
//      an independent velocity;
//   3. EKF compass update with ImuMeasurement::yaw, gated on ImuMeasurement::mag
//      (skipped when ekf.use_magnetometer is off);
//   4. rate KF with z = gyro - b_hat (the bias after this step's EKF update);
//   5. estimate: euler = EKF angles; body_rates = KF Omega;
//      euler_rates = T(Theta_hat) Omega_hat                              (eq 6.21)
//      euler_accelerations = T(Theta_hat) alpha_hat + T_dot Omega_hat    (eq 6.22)
//      (EulerTrig::euler_accelerations, T_dot = dT/dphi phi_dot + dT/dtheta theta_dot).
//      The printed E_dot of eq 6.23 has sign and factor typos; differentiating
//      T = [1, s_phi t_theta, c_phi t_theta; 0, c_phi, -s_phi; 0, s_phi/c_theta, c_phi/c_theta]:
//        (1,3) = -phi_dot s_phi t_theta + theta_dot c_phi / c_theta^2   (printed +phi_dot ...)
//        (2,2) = -phi_dot s_phi,  (2,3) = -phi_dot c_phi                  (printed without -)
//        (3,2) = (phi_dot c_phi c_theta + theta_dot s_phi s_theta) / c_theta^2  (printed t_theta)
//        (3,3) = (-phi_dot s_phi c_theta + theta_dot c_phi s_theta) / c_theta^2 (printed +)
//      (tested against central differences of T(Theta(t)) omega(t), error O(h^2));
//      thrust_axis = R(Theta_hat) e_z; acceleration = R(Theta_hat) f - g e_z (raw f,
//      as the acceleration DOB needs);
//   6. position/velocity observer per world axis (as PassThroughEstimator):
//      p' = v + l1 (p_meas - p), v' = a + l2 (p_meas - p), l1 = 2 w_o, l2 = w_o^2.
//
// Deviation: position-aided tilt (acceleration_aiding_bandwidth > 0, the simulator's
// chapter 6 preset). Eq 6.17 models the accelerometer as gravity seen in the body
// frame, f = -g K(Theta) (+ w x v_B), i.e. it assumes the vehicle does not accelerate.
// A multirotor's accelerometer, however, reads thrust and drag only,
// f = R^T (a_W + g e_z) ~ (U1/m) e_z + drag: held at a tilt theta while accelerating
// at g tan(theta) it reads (0, 0, g / cos(theta)), "level". In closed loop that is
// fatal: the EKF slowly pulls its tilt towards level whenever the vehicle accelerates,
// the position loop answers the drift with more tilt, and the pair oscillates with a
// growing amplitude (measured on the helix_af preset: without aiding and with the EKF's
// default accel noise it diverges within 2 s; with 2 m/s^2 accel noise and no aiding,
// the analytical-allocation run flies with a 13 deg pitch-estimate error and 5 m RMS
// position error; README "Chapter 6 estimator in closed loop"). The standard cure (aided INS) is to subtract the
// kinematic acceleration, known independently of the attitude, before the update:
//     f_gravity = f - R(Theta_hat)^T a_W_hat,
// with a_W_hat from a position-only tracking filter per world axis (states p, v, a;
// triple pole at -w_a: gains 3 w_a, 3 w_a^2, w_a^3), driven by the position sensor
// alone so that it does not feed the attitude estimate back into itself. With the
// preset's 0.01 m position noise at 1 kHz and w_a = 20 rad/s its acceleration noise is
// of order 0.1-0.3 m/s^2 (white-noise estimate), below the preset's accel_noise_std of 2. 0 switches the aiding off
// (the thesis's model; the PX4 replay has no position at all and uses it that way).
//
// update_attitude() runs steps 1, 2, 4, 5 (not 3, 6) over a given dt, and
// update_magnetometer() fuses a field vector: that is how a recorded log with its own
// clock and a slower magnetometer is replayed (flight_log_replay.hpp).
//
// Defaults: the AttitudeEkfParams / RateKalmanFilterParams defaults (chosen for the
// simulator's IMU, documented in those headers); observer bandwidth 30 rad/s as the
// PassThroughEstimator's default (the hover preset uses 10).

#include <Eigen/Core>
#include <cstdint>

#include "quadrobust/estimation/attitude_ekf.hpp"
#include "quadrobust/estimation/pass_through_estimator.hpp"
#include "quadrobust/estimation/rate_kalman_filter.hpp"
#include "quadrobust/sensors/imu.hpp"

namespace quadrobust {

struct CascadeEstimatorParams {
  AttitudeEkfParams ekf;
  RateKalmanFilterParams rate;
  double observer_bandwidth = 30.0;  ///< w_o [rad/s], > 0, w_o dt < 1
  /// w_a [rad/s] of the position-only acceleration filter that aids the tilt (see the
  /// header): >= 0, 3 w_a dt < 1; 0 = no aiding (eq 6.17 as printed).
  double acceleration_aiding_bandwidth = 0.0;
  double gravity = 9.8;              ///< [m/s^2], > 0, equal to ekf.gravity

  /// Throws std::invalid_argument naming the first bad field (the nested ones with
  /// their own owner, e.g. "AttitudeEkfParams.accel_noise_std (0) must ...").
  void validate() const;
  /// validate() plus the rules for the sample period dt [s] > 0: w_o dt < 1 and
  /// 3 w_a dt < 1 (the explicit observer updates stay inside the unit circle).
  void validate_sampling(double dt) const;
};

class CascadeEstimator {
 public:
  /// Validates params; dt [s] > 0 is the sample period of update(imu, position).
  CascadeEstimator(const CascadeEstimatorParams& params, double dt);

  /// Starts both filters and the observer (EKF P and rate KF P to their initial values,
  /// rate KF at rest, counters cleared).
  void reset(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
             const Eigen::Vector3d& euler,
             const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero());

  /// One estimate from this sample's IMU reading and position measurement (steps 1-6
  /// above, over the construction dt). Allocates nothing.
  const StateEstimate& update(const ImuMeasurement& imu, const Eigen::Vector3d& measured_position);

  /// Steps 1, 2, 4, 5 over dt [s] (> 0): an attitude-only update for recorded data.
  /// Position and velocity are left as they are. Allocates nothing.
  const StateEstimate& update_attitude(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel,
                                       double dt);
  /// Heading from the body field vector [gauss], gated; true if fused. The estimate's
  /// angles are refreshed (rates keep this step's values).
  bool update_magnetometer(const Eigen::Vector3d& mag_body);

  const StateEstimate& estimate() const { return estimate_; }
  const CascadeEstimatorParams& params() const { return params_; }
  double dt() const { return dt_; }

  /// EKF P diagonal [phi, theta, psi (rad^2), b x3 ((rad/s)^2)].
  Eigen::Matrix<double, 6, 1> ekf_covariance_diagonal() const { return ekf_.covariance_diagonal(); }
  /// Rate KF P diagonal [Omega x3 ((rad/s)^2), alpha x3 ((rad/s^2)^2)].
  Eigen::Matrix<double, 6, 1> rate_covariance_diagonal() const { return rate_kf_.covariance_diagonal(); }
  Eigen::Vector3d gyro_bias() const { return ekf_.gyro_bias(); }
  /// alpha_hat, the KF's body angular acceleration [rad/s^2].
  Eigen::Vector3d body_angular_acceleration() const { return rate_kf_.acceleration(); }

  const AttitudeEkf& ekf() const { return ekf_; }
  const RateKalmanFilter& rate_filter() const { return rate_kf_; }
  std::uint64_t accel_updates_used() const { return ekf_.accel_updates_used(); }
  std::uint64_t accel_updates_skipped() const { return ekf_.accel_updates_skipped(); }
  std::uint64_t accel_updates_downweighted() const { return ekf_.accel_updates_downweighted(); }
  std::uint64_t mag_updates_used() const { return ekf_.mag_updates_used(); }
  std::uint64_t mag_updates_rejected() const { return ekf_.mag_updates_rejected(); }
  std::uint64_t update_count() const { return updates_; }

 private:
  /// accel: the raw specific force (for the world acceleration); gravity_part: what the
  /// EKF's accelerometer update sees (accel itself, or with the kinematic part removed).
  void cascade_step(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel,
                    const Eigen::Vector3d& gravity_part, double dt, bool use_compass,
                    double compass_yaw, const Eigen::Vector3d& mag);
  void fill_attitude(const Eigen::Vector3d& accel);
  /// Advances the position-only (p, v, a) tracking filter with a position measurement.
  void update_acceleration_aiding(const Eigen::Vector3d& measured_position);

  CascadeEstimatorParams params_;
  double dt_;
  AttitudeEkf ekf_;
  RateKalmanFilter rate_kf_;
  StateEstimate estimate_;
  std::uint64_t updates_ = 0;
  // R(Theta_hat) of the last estimate and the angles it belongs to (reused by the aiding)
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rotation_euler_ = Eigen::Vector3d::Zero();
  // position-only tracking filter of the tilt aiding (world frame)
  Eigen::Vector3d aiding_position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d aiding_velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d aiding_acceleration_ = Eigen::Vector3d::Zero();

 public:
  /// a_W_hat of the tilt aiding [m/s^2] (zero when acceleration_aiding_bandwidth is 0).
  const Eigen::Vector3d& aiding_acceleration() const { return aiding_acceleration_; }
};

}  // namespace quadrobust
