#include "quadrobust/estimation/attitude_ekf.hpp"

#include "quadrobust/common/angles.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

namespace {

constexpr double kPi = 3.141592653589793238462643383;
constexpr double kTwoPi = 6.283185307179586476925286767;


/// J(Theta) = d (T(Theta) u) / d Theta.
Eigen::Matrix3d kinematics_jacobian(const EulerTrig& e, const Eigen::Vector3d& u) {
  const double a = e.sf * u.y() + e.cf * u.z();
  const double c = e.cf * u.y() - e.sf * u.z();
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  j(0, 0) = e.st / e.ct * c;
  j(1, 0) = -a;
  j(2, 0) = c / e.ct;
  j(0, 1) = a / (e.ct * e.ct);
  j(2, 1) = a * e.st / (e.ct * e.ct);
  return j;
}

/// T(Theta) of eq 3.8 from the angles' sines and cosines.
Eigen::Matrix3d rate_matrix(const EulerTrig& e) {
  Eigen::Matrix3d t;
  const double tt = e.st / e.ct;
  t << 1.0, e.sf * tt, e.cf * tt,
       0.0, e.cf,      -e.sf,
       0.0, e.sf / e.ct, e.cf / e.ct;
  return t;
}

/// The midpoint step of eq 6.15 and its Jacobian, with the trigonometry of the two
/// points computed once each (the EKF prediction's cost is mostly trigonometry).
struct Propagation {
  Eigen::Matrix<double, 6, 1> x;
  Eigen::Matrix<double, 6, 6> f;
  Eigen::Matrix3d t0;  ///< T at the start point (maps the gyro noise into the angles)
};

/// e0 = EulerTrig(x.head<3>()) (passed in: the EKF keeps it from its last update).
Propagation propagate_linearised(const Eigen::Matrix<double, 6, 1>& x, const EulerTrig& e0,
                                 const Eigen::Vector3d& gyro, double dt) {
  const Eigen::Vector3d u = gyro - x.tail<3>();
  const Eigen::Vector3d euler = x.head<3>();
  const Eigen::Vector3d half_step = 0.5 * dt * e0.euler_rates(u);
  const EulerTrig em = e0.shifted(euler, half_step);  // |half_step| ~ omega dt / 2: milliradians
  Propagation out;
  out.x = x;
  out.x.head<3>() = euler + dt * em.euler_rates(u);
  out.x(2) = wrap_angle(out.x(2));
  const Eigen::Matrix3d j0 = kinematics_jacobian(e0, u);
  const Eigen::Matrix3d jm = kinematics_jacobian(em, u);
  out.t0 = rate_matrix(e0);
  const Eigen::Matrix3d tm = rate_matrix(em);
  out.f.setIdentity();
  out.f.topLeftCorner<3, 3>() += dt * jm * (Eigen::Matrix3d::Identity() + 0.5 * dt * j0);
  out.f.topRightCorner<3, 3>() = -dt * (tm + 0.5 * dt * jm * out.t0);
  return out;
}

/// m_h = Ry(theta) Rx(phi) m_body: the field with roll and pitch removed.
Eigen::Vector3d level_field(const Eigen::Vector3d& m, double roll, double pitch) {
  double sf, cf, st, ct;
  fast_sincos(roll, sf, cf);
  fast_sincos(pitch, st, ct);
  const double wz = sf * m.y() + cf * m.z();
  return {ct * m.x() + st * wz, cf * m.y() - sf * m.z(), -st * m.x() + ct * wz};
}

}  // namespace

void AttitudeEkfParams::validate() const {
  constexpr const char* kOwner = "AttitudeEkfParams";
  // The filter squares these into variances: each square must be a positive, finite
  // double (a 1e-300 std squares to exactly 0 and silently removes that noise or state).
  require_positive_std(kOwner, "gyro_noise_density", gyro_noise_density);
  require_positive_std(kOwner, "gyro_bias_random_walk", gyro_bias_random_walk);
  require_positive_std(kOwner, "accel_noise_std", accel_noise_std);
  require_positive_std(kOwner, "yaw_noise_std", yaw_noise_std);
  require_positive_std(kOwner, "initial_angle_std", initial_angle_std);
  require_positive_std(kOwner, "initial_bias_std", initial_bias_std);
  require_positive(kOwner, "gravity", gravity);
  require_nonnegative(kOwner, "accel_gate", accel_gate);
  if (accel_gate_mode != AccelGateMode::skip && accel_gate_mode != AccelGateMode::inflate) {
    throw_invalid_field(kOwner, "accel_gate_mode", static_cast<double>(accel_gate_mode),
                        "be skip or inflate");
  }
  require_nonnegative(kOwner, "accel_lowpass_cutoff", accel_lowpass_cutoff);
  require_nonnegative(kOwner, "mag_norm_gate", mag_norm_gate);
  require_in_range(kOwner, "mag_dip_gate", mag_dip_gate, 0.0, kPi);
  require_nonnegative(kOwner, "mag_norm_reference", mag_norm_reference);
  require_in_range(kOwner, "mag_dip_reference", mag_dip_reference, -0.5 * kPi, 0.5 * kPi);
  if (mag_reference_samples < 1) {
    throw_invalid_field(kOwner, "mag_reference_samples", mag_reference_samples, "be >= 1");
  }
  require_finite(kOwner, "mag_declination", mag_declination);
}

Eigen::Vector3d euler_from_gravity(const Eigen::Vector3d& f) {
  return {std::atan2(f.y(), f.z()), std::atan2(-f.x(), std::hypot(f.y(), f.z())), 0.0};
}

double heading_from_magnetometer(const Eigen::Vector3d& mag_body, double roll, double pitch,
                                 double declination) {
  const Eigen::Vector3d h = level_field(mag_body, roll, pitch);
  return wrap_angle(std::atan2(-h.y(), h.x()) + declination);
}

double magnetic_dip(const Eigen::Vector3d& mag_body, double roll, double pitch) {
  const Eigen::Vector3d h = level_field(mag_body, roll, pitch);
  // sqrt instead of std::hypot: field components in gauss cannot overflow the squares.
  return std::atan2(-h.z(), std::sqrt(h.x() * h.x() + h.y() * h.y()));
}

AttitudeEkf::AttitudeEkf(const AttitudeEkfParams& params) : params_(params) {
  params_.validate();
  accel_var_ = params_.accel_noise_std * params_.accel_noise_std;
  yaw_var_ = params_.yaw_noise_std * params_.yaw_noise_std;
  gyro_var_density_ = params_.gyro_noise_density * params_.gyro_noise_density;
  bias_var_density_ = params_.gyro_bias_random_walk * params_.gyro_bias_random_walk;
  reset(Eigen::Vector3d::Zero());
}

void AttitudeEkf::reset(const Eigen::Vector3d& euler, const Eigen::Vector3d& gyro_bias) {
  // Checked element-wise (with its message) only when something is wrong: the
  // message strings would allocate.
  if (!euler.allFinite()) require_finite("AttitudeEkf.reset", "euler", euler);
  if (!gyro_bias.allFinite()) require_finite("AttitudeEkf.reset", "gyro_bias", gyro_bias);
  x_.head<3>() = euler;
  x_.tail<3>() = gyro_bias;
  wrap_yaw_state();
  p_.setZero();
  const double a2 = params_.initial_angle_std * params_.initial_angle_std;
  const double b2 = params_.initial_bias_std * params_.initial_bias_std;
  p_.diagonal() << a2, a2, a2, b2, b2, b2;
  last_gyro_.setZero();
  last_dt_ = 0.0;
  accel_filtered_.setZero();
  accel_filter_started_ = false;
  accel_used_ = accel_skipped_ = accel_downweighted_ = 0;
  mag_used_ = mag_rejected_ = 0;
  mag_learnt_ = 0;
  mag_norm_sum_ = mag_dip_sum_ = 0.0;
  if (params_.mag_norm_reference > 0.0) {
    mag_norm_ref_ = params_.mag_norm_reference;
    mag_dip_ref_ = params_.mag_dip_reference;
  } else {
    mag_norm_ref_ = mag_dip_ref_ = 0.0;
  }
}

const EulerTrig& AttitudeEkf::euler_trig() const {
  if (x_.head<3>() != trig_euler_) {
    trig_euler_ = x_.head<3>();
    trig_ = EulerTrig(trig_euler_);
  }
  return trig_;
}

void AttitudeEkf::wrap_yaw_state() { x_(2) = wrap_angle(x_(2)); }

AttitudeEkf::Vector6 AttitudeEkf::propagate(const Vector6& x, const Eigen::Vector3d& gyro, double dt) {
  return propagate_linearised(x, EulerTrig(x.head<3>()), gyro, dt).x;
}

AttitudeEkf::Matrix6 AttitudeEkf::propagation_jacobian(const Vector6& x, const Eigen::Vector3d& gyro,
                                                       double dt) {
  return propagate_linearised(x, EulerTrig(x.head<3>()), gyro, dt).f;
}

namespace {

/// sin and cos of roll and pitch: what the accelerometer's model and its Jacobian share
/// (the update computes them once for both).
struct TiltTrig {
  double sf, cf, st, ct;
  explicit TiltTrig(const Eigen::Matrix<double, 6, 1>& x) {
    fast_sincos(x(0), sf, cf);
    fast_sincos(x(1), st, ct);
  }
};

Eigen::Vector3d accel_model(const TiltTrig& t, const Eigen::Matrix<double, 6, 1>& x, double gravity,
                            const Eigen::Vector3d& gyro, const Eigen::Vector3d& body_velocity) {
  const Eigen::Vector3d u = gyro - x.tail<3>();
  return gravity * Eigen::Vector3d(-t.st, t.sf * t.ct, t.cf * t.ct) + u.cross(body_velocity);
}

Eigen::Matrix<double, 3, 6> accel_jacobian(const TiltTrig& t, double gravity,
                                           const Eigen::Vector3d& body_velocity) {
  Eigen::Matrix<double, 3, 6> h = Eigen::Matrix<double, 3, 6>::Zero();
  h.col(0) << 0.0, gravity * t.cf * t.ct, -gravity * t.sf * t.ct;
  h.col(1) << -gravity * t.ct, -gravity * t.sf * t.st, -gravity * t.cf * t.st;
  h.rightCols<3>() = skew(body_velocity);
  return h;
}

}  // namespace

Eigen::Vector3d AttitudeEkf::accelerometer_model(const Vector6& x, double gravity,
                                                 const Eigen::Vector3d& gyro,
                                                 const Eigen::Vector3d& body_velocity) {
  return accel_model(TiltTrig(x), x, gravity, gyro, body_velocity);
}

Eigen::Matrix<double, 3, 6> AttitudeEkf::accelerometer_jacobian(const Vector6& x, double gravity,
                                                                const Eigen::Vector3d& body_velocity) {
  return accel_jacobian(TiltTrig(x), gravity, body_velocity);
}

void AttitudeEkf::predict(const Eigen::Vector3d& gyro, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw_invalid_field("AttitudeEkf.predict", "dt", dt, "be finite and > 0");
  const Propagation step = propagate_linearised(x_, euler_trig(), gyro, dt);
  const Matrix6& f = step.f;
  const Eigen::Matrix3d& t = step.t0;
  x_ = step.x;
  // P <- F P F' + Q by blocks: F = [A B; 0 I] (the bias is a random walk), so with
  // P = [P11 P12; P12' P22]: N = A P12 + B P22 is the new P12, the new P11 is
  // (A P11 + B P12') A' + N B', and P22 only gains its process noise. Six 3x3 products
  // instead of two dense 6x6 ones.
  const Eigen::Matrix3d a = f.topLeftCorner<3, 3>(), b = f.topRightCorner<3, 3>();
  const Eigen::Matrix3d p11 = p_.topLeftCorner<3, 3>(), p12 = p_.topRightCorner<3, 3>();
  const Eigen::Matrix3d p22 = p_.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d n = a * p12 + b * p22;
  Eigen::Matrix3d q11 = (a * p11 + b * p12.transpose()) * a.transpose() + n * b.transpose();
  q11 += (gyro_var_density_ * dt) * (t * t.transpose());
  p_.topLeftCorner<3, 3>() = 0.5 * (q11 + q11.transpose());
  p_.topRightCorner<3, 3>() = n;
  p_.bottomLeftCorner<3, 3>() = n.transpose();
  p_.diagonal().tail<3>().array() += bias_var_density_ * dt;
  last_gyro_ = gyro;
  last_dt_ = dt;
}

bool AttitudeEkf::update_accelerometer(const Eigen::Vector3d& specific_force) {
  return accelerometer_update(specific_force, Eigen::Vector3d::Zero());
}

bool AttitudeEkf::update_accelerometer(const Eigen::Vector3d& specific_force,
                                       const Eigen::Vector3d& body_velocity) {
  return accelerometer_update(specific_force, body_velocity);
}

bool AttitudeEkf::accelerometer_update(const Eigen::Vector3d& specific_force,
                                       const Eigen::Vector3d& body_velocity) {
  // Low-pass (first sample, or no predict yet: start the filter at the sample).
  if (params_.accel_lowpass_cutoff > 0.0 && accel_filter_started_ && last_dt_ > 0.0) {
    const double alpha = 1.0 - std::exp(-2.0 * kPi * params_.accel_lowpass_cutoff * last_dt_);
    accel_filtered_ += alpha * (specific_force - accel_filtered_);
  } else {
    accel_filtered_ = specific_force;
    accel_filter_started_ = true;
  }
  const Eigen::Vector3d& f = accel_filtered_;

  double variance = accel_var_;
  if (params_.accel_gate > 0.0) {
    const double deviation = std::abs(f.norm() - params_.gravity);
    const double limit = params_.accel_gate * params_.gravity;
    if (deviation > limit) {
      if (params_.accel_gate_mode == AccelGateMode::skip) {
        ++accel_skipped_;
        return false;
      }
      const double ratio = deviation / limit;
      variance *= ratio * ratio;
      if (!std::isfinite(variance)) {
        // A gate so tight (or a deviation so large) that the variance overflows: the
        // sample carries no information, and the update with R = inf would give 0 * inf.
        ++accel_skipped_;
        return false;
      }
      ++accel_downweighted_;
    }
  }

  const TiltTrig tilt(x_);
  const Eigen::Matrix<double, 3, 6> h = accel_jacobian(tilt, params_.gravity, body_velocity);
  const Eigen::Vector3d y = f - accel_model(tilt, x_, params_.gravity, last_gyro_, body_velocity);
  if (body_velocity.isZero(0.0)) {
    // Without a body velocity only the two angle columns h_a = [h_phi h_theta] of H are
    // non-zero, and R = r I: the exact update is then a rank-2 one (header "Covariance").
    // With C = P(:, 0:1), N = h_a' h_a, b = h_a' y, A = N P(0:1, 0:1) + r I:
    //   x += C A^-1 b,   P -= C W C',   W = A^-1 N (symmetric).
    const Eigen::Matrix<double, 3, 2> h_angles = h.leftCols<2>();
    const Eigen::Matrix<double, 6, 2> c = p_.leftCols<2>();
    const Eigen::Matrix2d n = h_angles.transpose() * h_angles;
    const Eigen::Vector2d b = h_angles.transpose() * y;
    Eigen::Matrix2d a = n * c.topRows<2>();
    a.diagonal().array() += variance;
    const Eigen::Matrix2d a_inv = a.inverse();  // det A > 0: N P PSD times PD, shifted by r > 0
    x_ += c * (a_inv * b);
    Eigen::Matrix2d w = a_inv * n;
    w = 0.5 * (w + w.transpose());
    const Eigen::Matrix<double, 6, 2> cw = c * w;
    p_.noalias() -= cw * c.transpose();
    p_ = 0.5 * (p_ + p_.transpose()).eval();
    wrap_yaw_state();
  } else {
    const Eigen::Matrix<double, 6, 3> pht = p_ * h.transpose();
    Eigen::Matrix3d s = h * pht;
    s.diagonal().array() += variance;
    const Eigen::Matrix<double, 6, 3> k = pht * s.inverse();
    x_ += k * y;
    wrap_yaw_state();
    // Joseph form (I - K H) P (I - K H)' + K R K', evaluated as two rank-3 corrections:
    // P1 = P - K (H P), then P1 - (P1 H') K' + R K K' = P1 + (R K - P1 H') K' (one
    // product for the two outer terms) instead of dense 6x6 products.
    Matrix6 p = p_;
    p.noalias() -= k * pht.transpose();  // P1; H P = (P H')' as P is symmetric
    Eigen::Matrix<double, 6, 3> correction = variance * k;
    correction.noalias() -= p * h.transpose();
    p.noalias() += correction * k.transpose();
    p_ = 0.5 * (p + p.transpose());
  }
  ++accel_used_;
  return true;
}

void AttitudeEkf::update_yaw(double yaw_measured) {
  // H = e_3: S = P33 + R, K = P(:, 2) / S.
  const double y = wrap_angle(yaw_measured - x_(2));
  const double s = p_(2, 2) + yaw_var_;
  const Vector6 k = p_.col(2) / s;
  x_ += k * y;
  wrap_yaw_state();
  // Joseph form with H = e_3' and the optimal gain k = P e_3 / S reduces exactly to the
  // symmetric rank-1 downdate P - S k k' (the Schur complement; SPD for R > 0).
  Matrix6 p = p_ - s * (k * k.transpose());
  p_ = 0.5 * (p + p.transpose());
}

bool AttitudeEkf::magnetometer_accepted(const Eigen::Vector3d& mag_body) {
  const double norm = mag_body.norm();
  if (!std::isfinite(norm) || !(norm > 0.0)) return false;
  if (params_.mag_norm_reference <= 0.0 && mag_learnt_ < params_.mag_reference_samples) {
    mag_norm_sum_ += norm;
    mag_dip_sum_ += magnetic_dip(mag_body, x_(0), x_(1));
    ++mag_learnt_;
    mag_norm_ref_ = mag_norm_sum_ / mag_learnt_;
    mag_dip_ref_ = mag_dip_sum_ / mag_learnt_;
    return true;
  }
  if (params_.mag_norm_gate > 0.0 && std::abs(norm - mag_norm_ref_) > params_.mag_norm_gate * mag_norm_ref_) {
    return false;
  }
  // The dip (a tilt-compensated atan2) only when its gate is on.
  if (params_.mag_dip_gate > 0.0 &&
      std::abs(magnetic_dip(mag_body, x_(0), x_(1)) - mag_dip_ref_) > params_.mag_dip_gate) {
    return false;
  }
  return true;
}

bool AttitudeEkf::update_compass(double yaw_measured, const Eigen::Vector3d& mag_body) {
  if (!params_.use_magnetometer) return false;
  if (!magnetometer_accepted(mag_body)) {
    ++mag_rejected_;
    return false;
  }
  update_yaw(yaw_measured);
  ++mag_used_;
  return true;
}

bool AttitudeEkf::update_magnetometer(const Eigen::Vector3d& mag_body) {
  if (!params_.use_magnetometer) return false;
  if (!magnetometer_accepted(mag_body)) {
    ++mag_rejected_;
    return false;
  }
  update_yaw(heading_from_magnetometer(mag_body, x_(0), x_(1), params_.mag_declination));
  ++mag_used_;
  return true;
}

}  // namespace quadrobust
