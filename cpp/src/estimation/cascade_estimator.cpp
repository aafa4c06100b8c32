#include "quadrobust/estimation/cascade_estimator.hpp"

#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

void CascadeEstimatorParams::validate() const {
  ekf.validate();
  rate.validate();
  constexpr const char* kOwner = "CascadeEstimatorParams";
  require_positive(kOwner, "observer_bandwidth", observer_bandwidth);
  require_positive(kOwner, "gravity", gravity);
  require_nonnegative(kOwner, "acceleration_aiding_bandwidth", acceleration_aiding_bandwidth);
  if (gravity != ekf.gravity) {
    throw_invalid_field(kOwner, "gravity", gravity,
                        "equal ekf.gravity (" + format_value(ekf.gravity) + ")");
  }
}

void CascadeEstimatorParams::validate_sampling(double dt) const {
  validate();
  require_positive("CascadeEstimator", "dt", dt);
  // Same stability demand as PassThroughEstimator's explicit observer update.
  if (!(observer_bandwidth * dt < 1.0)) {
    throw_invalid_field("CascadeEstimatorParams", "observer_bandwidth", observer_bandwidth,
                        "satisfy observer_bandwidth * dt < 1 (dt = " + format_value(dt) + " s)");
  }
  if (!(3.0 * acceleration_aiding_bandwidth * dt < 1.0)) {
    throw_invalid_field("CascadeEstimatorParams", "acceleration_aiding_bandwidth",
                        acceleration_aiding_bandwidth,
                        "satisfy 3 acceleration_aiding_bandwidth * dt < 1 (dt = " + format_value(dt) + " s)");
  }
}

namespace {
double checked_dt(const CascadeEstimatorParams& params, double dt) {
  params.validate_sampling(dt);
  return dt;
}
}  // namespace

CascadeEstimator::CascadeEstimator(const CascadeEstimatorParams& params, double dt)
    : params_(params), dt_(checked_dt(params, dt)), ekf_(params.ekf), rate_kf_(params.rate, dt) {
  reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
}

void CascadeEstimator::reset(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                             const Eigen::Vector3d& euler, const Eigen::Vector3d& gyro_bias) {
  ekf_.reset(euler, gyro_bias);
  rate_kf_.reset();
  estimate_ = StateEstimate{};
  estimate_.position = position;
  estimate_.velocity = velocity;
  aiding_position_ = position;
  aiding_velocity_ = velocity;
  aiding_acceleration_.setZero();
  estimate_.euler = ekf_.euler();
  const EulerTrig& trig = ekf_.euler_trig();
  estimate_.thrust_axis = trig.body_z();
  updates_ = 0;
}

void CascadeEstimator::fill_attitude(const Eigen::Vector3d& accel) {
  estimate_.euler = ekf_.euler();
  const EulerTrig& trig = ekf_.euler_trig();
  estimate_.body_rates = rate_kf_.rate();
  estimate_.euler_rates = trig.euler_rates(rate_kf_.rate());
  estimate_.euler_accelerations =
      trig.euler_accelerations(rate_kf_.rate(), rate_kf_.acceleration(), estimate_.euler_rates);
  const Eigen::Matrix3d rotation = trig.rotation();
  rotation_ = rotation;
  rotation_euler_ = estimate_.euler;
  estimate_.thrust_axis = rotation.col(2);
  estimate_.acceleration = rotation * accel;
  estimate_.acceleration.z() -= params_.gravity;
}

void CascadeEstimator::cascade_step(const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel,
                                    const Eigen::Vector3d& gravity_part, double dt, bool use_compass,
                                    double compass_yaw, const Eigen::Vector3d& mag) {
  ekf_.predict(gyro, dt);
  ekf_.update_accelerometer(gravity_part);
  if (use_compass) ekf_.update_compass(compass_yaw, mag);
  const Eigen::Vector3d compensated = gyro - ekf_.gyro_bias();
  if (updates_ == 0) {
    // Start the rate KF at the first compensated reading instead of at rest; its P then
    // still carries the initial uncertainty of alpha.
    rate_kf_.reset(compensated, Eigen::Vector3d::Zero());
  }
  rate_kf_.update(compensated, dt);
  fill_attitude(accel);
  ++updates_;
}

void CascadeEstimator::update_acceleration_aiding(const Eigen::Vector3d& measured_position) {
  const double w = params_.acceleration_aiding_bandwidth;
  const Eigen::Vector3d e = measured_position - aiding_position_;
  aiding_position_ += dt_ * (aiding_velocity_ + 3.0 * w * e);
  aiding_velocity_ += dt_ * (aiding_acceleration_ + 3.0 * w * w * e);
  aiding_acceleration_ += dt_ * (w * w * w * e);
}

const StateEstimate& CascadeEstimator::update(const ImuMeasurement& imu,
                                              const Eigen::Vector3d& measured_position) {
  if (params_.acceleration_aiding_bandwidth > 0.0) {
    update_acceleration_aiding(measured_position);
    // The gravity part of the specific force: f - R(Theta_hat)^T a_W_hat, with the
    // attitude before this step's update (the linearisation point of the EKF update).
    // (the rotation of the last estimate, unless the EKF moved since)
    if (ekf_.euler() != rotation_euler_) {
      rotation_euler_ = ekf_.euler();
      rotation_ = ekf_.euler_trig().rotation();
    }
    const Eigen::Vector3d gravity_part = imu.accel - rotation_.transpose() * aiding_acceleration_;
    cascade_step(imu.gyro, imu.accel, gravity_part, dt_, params_.ekf.use_magnetometer, imu.yaw, imu.mag);
  } else {
    cascade_step(imu.gyro, imu.accel, imu.accel, dt_, params_.ekf.use_magnetometer, imu.yaw, imu.mag);
  }
  const double w = params_.observer_bandwidth;
  const Eigen::Vector3d innovation = measured_position - estimate_.position;
  estimate_.position += dt_ * (estimate_.velocity + 2.0 * w * innovation) +
                        0.5 * dt_ * dt_ * estimate_.acceleration;
  estimate_.velocity += dt_ * (estimate_.acceleration + w * w * innovation);
  return estimate_;
}

const StateEstimate& CascadeEstimator::update_attitude(const Eigen::Vector3d& gyro,
                                                       const Eigen::Vector3d& accel, double dt) {
  cascade_step(gyro, accel, accel, dt, false, 0.0, Eigen::Vector3d::Zero());
  return estimate_;
}

bool CascadeEstimator::update_magnetometer(const Eigen::Vector3d& mag_body) {
  const bool used = ekf_.update_magnetometer(mag_body);
  if (used) {
    estimate_.euler = ekf_.euler();
    const EulerTrig trig(estimate_.euler);
    estimate_.thrust_axis = trig.body_z();
  }
  return used;
}

}  // namespace quadrobust
