#include "quadrobust/estimation/bias_augmented_ekf.hpp"

#include <algorithm>
#include <cmath>

#include "quadrobust/common/angles.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/estimation/attitude_ekf.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

namespace {
constexpr double kPi = 3.141592653589793238462643383;
}  // namespace

void BiasAugmentedEkfParams::validate() const {
  constexpr const char* kOwner = "BiasAugmentedEkfParams";
  require_positive_std(kOwner, "gyro_noise_density", gyro_noise_density);
  require_positive_std(kOwner, "gyro_bias_random_walk", gyro_bias_random_walk);
  require_positive_std(kOwner, "accel_noise_density", accel_noise_density);
  require_positive_std(kOwner, "accel_bias_random_walk", accel_bias_random_walk);
  require_positive_std(kOwner, "velocity_noise_std", velocity_noise_std);
  require_positive_std(kOwner, "position_noise_std", position_noise_std);
  require_nonnegative(kOwner, "velocity_gate", velocity_gate);
  require_nonnegative(kOwner, "position_gate", position_gate);
  require_positive(kOwner, "aiding_timeout", aiding_timeout);
  require_positive_std(kOwner, "unaided_position_std", unaided_position_std);
  require_positive_std(kOwner, "gravity_noise_std", gravity_noise_std);
  require_nonnegative(kOwner, "accel_gate", accel_gate);
  require_nonnegative(kOwner, "accel_lowpass_cutoff", accel_lowpass_cutoff);
  require_positive_std(kOwner, "yaw_noise_std", yaw_noise_std);
  require_nonnegative(kOwner, "mag_norm_gate", mag_norm_gate);
  require_in_range(kOwner, "mag_dip_gate", mag_dip_gate, 0.0, kPi);
  if (mag_reference_samples < 1) {
    throw_invalid_field(kOwner, "mag_reference_samples", mag_reference_samples, "be >= 1");
  }
  require_finite(kOwner, "mag_declination", mag_declination);
  require_positive(kOwner, "bias_learning_accel_limit", bias_learning_accel_limit);
  require_positive(kOwner, "bias_learning_gyro_limit", bias_learning_gyro_limit);
  require_positive(kOwner, "accel_bias_limit", accel_bias_limit);
  require_positive_std(kOwner, "initial_tilt_std", initial_tilt_std);
  require_positive_std(kOwner, "initial_yaw_std", initial_yaw_std);
  require_positive_std(kOwner, "initial_velocity_std", initial_velocity_std);
  require_positive_std(kOwner, "initial_position_std", initial_position_std);
  require_positive_std(kOwner, "initial_gyro_bias_std", initial_gyro_bias_std);
  require_positive_std(kOwner, "initial_accel_bias_std", initial_accel_bias_std);
  require_positive(kOwner, "gravity", gravity);
}

BiasAugmentedEkf::BiasAugmentedEkf(const BiasAugmentedEkfParams& params) : params_(params) {
  params_.validate();
  mask_all_.setOnes();
  mask_no_accel_bias_.setOnes();
  mask_no_accel_bias_.segment<3>(kAccelBias).setZero();
  mask_position_only_.setZero();
  mask_position_only_.segment<6>(kVelocity).setOnes();
  reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
}

void BiasAugmentedEkf::reset(const Eigen::Vector3d& euler, const Eigen::Vector3d& velocity,
                             const Eigen::Vector3d& position, const Eigen::Vector3d& gyro_bias,
                             const Eigen::Vector3d& accel_bias) {
  constexpr const char* kWhere = "BiasAugmentedEkf.reset";
  if (!euler.allFinite()) require_finite(kWhere, "euler", euler);
  if (!velocity.allFinite()) require_finite(kWhere, "velocity", velocity);
  if (!position.allFinite()) require_finite(kWhere, "position", position);
  if (!gyro_bias.allFinite()) require_finite(kWhere, "gyro_bias", gyro_bias);
  if (!accel_bias.allFinite()) require_finite(kWhere, "accel_bias", accel_bias);
  q_ = Eigen::Quaterniond(rotation_matrix(euler));
  q_.normalize();
  v_ = velocity;
  p_ = position;
  bg_ = gyro_bias;
  ba_ = accel_bias;
  cov_.setZero();
  const auto& p = params_;
  const double tilt2 = p.initial_tilt_std * p.initial_tilt_std;
  cov_.diagonal() << tilt2, tilt2, p.initial_yaw_std * p.initial_yaw_std,
      Eigen::Vector3d::Constant(p.initial_velocity_std * p.initial_velocity_std),
      Eigen::Vector3d::Constant(p.initial_position_std * p.initial_position_std),
      Eigen::Vector3d::Constant(p.initial_gyro_bias_std * p.initial_gyro_bias_std),
      Eigen::Vector3d::Constant(p.initial_accel_bias_std * p.initial_accel_bias_std);
  dx_.setZero();
  accel_filtered_.setZero();
  accel_filter_started_ = false;
  held_position_ = position;
  time_ = last_aiding_time_ = 0.0;
  ever_aided_ = aided_ = learning_ = false;
  mag_norm_ref_ = mag_dip_ref_ = mag_norm_sum_ = mag_dip_sum_ = 0.0;
  mag_learnt_ = 0;
  vel_used_ = vel_rejected_ = pos_used_ = pos_rejected_ = 0;
  grav_used_ = grav_skipped_ = mag_used_ = mag_rejected_ = 0;
  unaided_steps_ = bias_limited_ = 0;
}

void BiasAugmentedEkf::couple_tilt_to_accel_bias() {
  // At rest f = R' g e_z + b_a; the start took R from f as if b_a were the estimate, so
  // R0' [g e_z]x dtheta = -db_a on the horizontal, i.e. (R0 db_a)_x = g dtheta_y and
  // (R0 db_a)_y = -g dtheta_x.
  const Eigen::Matrix3d r = q_.toRotationMatrix();
  Eigen::Matrix<double, 2, 3> g;
  g.row(0) = -r.row(1) / params_.gravity;
  g.row(1) = r.row(0) / params_.gravity;
  const Eigen::Matrix3d p_bb = cov_.block<3, 3>(kAccelBias, kAccelBias);
  const Eigen::Matrix<double, 2, 3> p_tb = g * p_bb;
  Eigen::Matrix2d p_tt = p_tb * g.transpose();
  p_tt.diagonal().array() += params_.initial_tilt_std * params_.initial_tilt_std;
  cov_.block<2, kStates>(kAttitude, 0).setZero();
  cov_.block<kStates, 2>(0, kAttitude).setZero();
  cov_.block<2, 2>(kAttitude, kAttitude) = p_tt;
  cov_.block<2, 3>(kAttitude, kAccelBias) = p_tb;
  cov_.block<3, 2>(kAccelBias, kAttitude) = p_tb.transpose();
}

Eigen::Vector3d BiasAugmentedEkf::euler() const {
  const Eigen::Matrix3d r = q_.toRotationMatrix();
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

BiasAugmentedEkf::Matrix15 BiasAugmentedEkf::transition_matrix(const Eigen::Matrix3d& rotation,
                                                               const Eigen::Vector3d& corrected_force,
                                                               double dt) {
  Matrix15 f = Matrix15::Identity();
  f.block<3, 3>(kAttitude, kGyroBias) = -dt * rotation;
  f.block<3, 3>(kVelocity, kAttitude) = -dt * skew(rotation * corrected_force);
  f.block<3, 3>(kVelocity, kAccelBias) = -dt * rotation;
  f.block<3, 3>(kPosition, kVelocity) = dt * Eigen::Matrix3d::Identity();
  return f;
}

void BiasAugmentedEkf::predict(const Eigen::Vector3d& gyro, const Eigen::Vector3d& specific_force, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw_invalid_field("BiasAugmentedEkf.predict", "dt", dt, "be finite and > 0");
  time_ += dt;
  const bool was_aided = aided_;
  aided_ = ever_aided_ && time_ - last_aiding_time_ <= params_.aiding_timeout;
  if (was_aided && !aided_) held_position_ = p_;  // aiding lost: the fake position holds here
  learning_ = aided_ && specific_force.norm() <= params_.bias_learning_accel_limit &&
              gyro.norm() <= params_.bias_learning_gyro_limit;

  // Nominal state. The attitude increment is about the body axes (gyro frame).
  const Eigen::Vector3d rate = gyro - bg_;
  const Eigen::Vector3d force = specific_force - ba_;
  const Eigen::Matrix3d r0 = q_.toRotationMatrix();
  const double angle = rate.norm() * dt;
  Eigen::Quaterniond increment = Eigen::Quaterniond::Identity();
  if (angle > 0.0) increment = Eigen::Quaterniond(Eigen::AngleAxisd(angle, rate / rate.norm()));
  q_ = (q_ * increment).normalized();
  const Eigen::Matrix3d r1 = q_.toRotationMatrix();
  const Eigen::Vector3d accel_world = 0.5 * (r0 + r1) * force - Eigen::Vector3d(0.0, 0.0, params_.gravity);
  p_ += v_ * dt + 0.5 * dt * dt * accel_world;
  v_ += dt * accel_world;

  // Covariance, with the rotation at the middle of the step.
  const Eigen::Quaterniond mid = q_.slerp(0.5, q_ * increment.conjugate());
  const Matrix15 f = transition_matrix(mid.toRotationMatrix(), force, dt);
  Matrix15 next = f * cov_ * f.transpose();
  const auto& p = params_;
  next.diagonal().segment<3>(kAttitude).array() += p.gyro_noise_density * p.gyro_noise_density * dt;
  next.diagonal().segment<3>(kVelocity).array() += p.accel_noise_density * p.accel_noise_density * dt;
  next.diagonal().segment<3>(kGyroBias).array() += p.gyro_bias_random_walk * p.gyro_bias_random_walk * dt;
  if (learning_) {  // a held bias keeps its variance
    next.diagonal().segment<3>(kAccelBias).array() += p.accel_bias_random_walk * p.accel_bias_random_walk * dt;
  }
  cov_ = 0.5 * (next + next.transpose());
  limit_bias_covariance(kGyroBias, p.initial_gyro_bias_std * p.initial_gyro_bias_std);

  // Low-pass of the specific force for the gravity reference, run always so that it
  // is warm when aiding is lost.
  if (p.accel_lowpass_cutoff > 0.0 && accel_filter_started_) {
    const double alpha = 1.0 - std::exp(-2.0 * kPi * p.accel_lowpass_cutoff * dt);
    accel_filtered_ += alpha * (specific_force - accel_filtered_);
  } else {
    accel_filtered_ = specific_force;
    accel_filter_started_ = true;
  }
  if (!aided_) {
    ++unaided_steps_;
    gravity_update();
    fake_position_update();
  }
}

bool BiasAugmentedEkf::fuse_scalar(const Vector15& h, double residual, double variance, double gate,
                                   const Vector15& mask) {
  const Vector15 ph = cov_ * h;
  const double s = h.dot(ph) + variance;
  const double y = residual - h.dot(dx_);
  if (gate > 0.0 && y * y > gate * gate * s) return false;
  const Vector15 k = (ph / s).cwiseProduct(mask);
  dx_ += k * y;
  // Joseph form for any gain k: (I - k h') P (I - h k') + r k k'.
  Matrix15 next = cov_;
  next.noalias() -= k * ph.transpose();
  next.noalias() -= ph * k.transpose();
  next.noalias() += s * (k * k.transpose());
  cov_ = 0.5 * (next + next.transpose());
  return true;
}

void BiasAugmentedEkf::inject() {
  const Eigen::Vector3d dtheta = dx_.segment<3>(kAttitude);
  const double angle = dtheta.norm();
  if (angle > 0.0) q_ = (Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle)) * q_).normalized();
  v_ += dx_.segment<3>(kVelocity);
  p_ += dx_.segment<3>(kPosition);
  bg_ += dx_.segment<3>(kGyroBias);
  ba_ += dx_.segment<3>(kAccelBias);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(ba_(i)) > params_.accel_bias_limit) {
      ba_(i) = std::copysign(params_.accel_bias_limit, ba_(i));
      ++bias_limited_;
    }
  }
  dx_.setZero();
  const auto& p = params_;
  limit_bias_covariance(kAccelBias, p.initial_accel_bias_std * p.initial_accel_bias_std);
  limit_bias_covariance(kGyroBias, p.initial_gyro_bias_std * p.initial_gyro_bias_std);
}

void BiasAugmentedEkf::limit_bias_covariance(int block, double cap) {
  // Scaling row and column i by s is the congruence D P D (D diagonal > 0): P stays
  // positive definite and the variance becomes exactly the cap.
  for (int i = block; i < block + 3; ++i) {
    if (cov_(i, i) > cap) {
      const double s = std::sqrt(cap / cov_(i, i));
      cov_.row(i) *= s;
      cov_.col(i) *= s;
    }
  }
}

int BiasAugmentedEkf::update_velocity(const Eigen::Vector3d& velocity_world) {
  const Vector15& mask = learning_ ? mask_all_ : mask_no_accel_bias_;
  const double r = params_.velocity_noise_std * params_.velocity_noise_std;
  int used = 0;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(velocity_world(i))) continue;  // not available on this axis
    Vector15 h = Vector15::Zero();
    h(kVelocity + i) = 1.0;
    if (fuse_scalar(h, velocity_world(i) - v_(i), r, params_.velocity_gate, mask)) {
      ++used;
    } else {
      ++vel_rejected_;
    }
  }
  inject();
  vel_used_ += static_cast<std::uint64_t>(used);
  if (used > 0) {
    last_aiding_time_ = time_;
    ever_aided_ = aided_ = true;
  }
  return used;
}

int BiasAugmentedEkf::update_position(const Eigen::Vector3d& position_world) {
  const Vector15& mask = learning_ ? mask_all_ : mask_no_accel_bias_;
  const double r = params_.position_noise_std * params_.position_noise_std;
  int used = 0;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(position_world(i))) continue;
    Vector15 h = Vector15::Zero();
    h(kPosition + i) = 1.0;
    if (fuse_scalar(h, position_world(i) - p_(i), r, params_.position_gate, mask)) {
      ++used;
    } else {
      ++pos_rejected_;
    }
  }
  inject();
  pos_used_ += static_cast<std::uint64_t>(used);
  if (used > 0) {
    last_aiding_time_ = time_;
    ever_aided_ = aided_ = true;
  }
  return used;
}

void BiasAugmentedEkf::gravity_update() {
  const Eigen::Vector3d& f = accel_filtered_;
  if (params_.accel_gate > 0.0 && std::abs(f.norm() - params_.gravity) > params_.accel_gate * params_.gravity) {
    ++grav_skipped_;
    return;
  }
  const Eigen::Matrix3d rt = q_.toRotationMatrix().transpose();
  const Eigen::Vector3d predicted = rt.col(2) * params_.gravity + ba_;
  const Eigen::Matrix3d h_theta = rt * skew(Eigen::Vector3d(0.0, 0.0, params_.gravity));
  const double r = params_.gravity_noise_std * params_.gravity_noise_std;
  for (int i = 0; i < 3; ++i) {
    Vector15 h = Vector15::Zero();
    h.segment<3>(kAttitude) = h_theta.row(i).transpose();
    h(kAccelBias + i) = 1.0;
    fuse_scalar(h, f(i) - predicted(i), r, 0.0, learning_ ? mask_all_ : mask_no_accel_bias_);
  }
  inject();
  ++grav_used_;
}

void BiasAugmentedEkf::fake_position_update() {
  const double r = params_.unaided_position_std * params_.unaided_position_std;
  for (int i = 0; i < 3; ++i) {
    Vector15 h = Vector15::Zero();
    h(kPosition + i) = 1.0;
    fuse_scalar(h, held_position_(i) - p_(i), r, 0.0, mask_position_only_);
  }
  inject();
}

void BiasAugmentedEkf::update_heading(double yaw_measured) {
  const Eigen::Matrix3d r = q_.toRotationMatrix();
  const double n = r(0, 0) * r(0, 0) + r(1, 0) * r(1, 0);
  if (!(n > 1e-12)) return;  // body x vertical: no heading
  Vector15 h = Vector15::Zero();
  h(kAttitude + 0) = -r(0, 0) * r(2, 0) / n;
  h(kAttitude + 1) = -r(1, 0) * r(2, 0) / n;
  h(kAttitude + 2) = 1.0;
  const double residual = wrap_angle(yaw_measured - std::atan2(r(1, 0), r(0, 0)));
  fuse_scalar(h, residual, params_.yaw_noise_std * params_.yaw_noise_std, 0.0,
              learning_ ? mask_all_ : mask_no_accel_bias_);
  inject();
}

bool BiasAugmentedEkf::update_magnetometer(const Eigen::Vector3d& mag_body) {
  if (!params_.use_magnetometer) return false;
  const Eigen::Vector3d e = euler();
  const double norm = mag_body.norm();
  bool accepted = std::isfinite(norm) && norm > 0.0;
  if (accepted && mag_learnt_ < params_.mag_reference_samples) {
    mag_norm_sum_ += norm;
    mag_dip_sum_ += magnetic_dip(mag_body, e.x(), e.y());
    ++mag_learnt_;
    mag_norm_ref_ = mag_norm_sum_ / mag_learnt_;
    mag_dip_ref_ = mag_dip_sum_ / mag_learnt_;
  } else if (accepted) {
    if (params_.mag_norm_gate > 0.0 && std::abs(norm - mag_norm_ref_) > params_.mag_norm_gate * mag_norm_ref_) {
      accepted = false;
    } else if (params_.mag_dip_gate > 0.0 &&
               std::abs(magnetic_dip(mag_body, e.x(), e.y()) - mag_dip_ref_) > params_.mag_dip_gate) {
      accepted = false;
    }
  }
  if (!accepted) {
    ++mag_rejected_;
    return false;
  }
  update_heading(heading_from_magnetometer(mag_body, e.x(), e.y(), params_.mag_declination));
  ++mag_used_;
  return true;
}

}  // namespace quadrobust
