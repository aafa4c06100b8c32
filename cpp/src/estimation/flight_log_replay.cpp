#include "quadrobust/estimation/flight_log_replay.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr const char* kWhere = "replay_flight_log";

[[noreturn]] void fail(const std::string& what, const char* where = kWhere) {
  throw std::invalid_argument(std::string(where) + ": " + what);
}

template <typename Derived>
void require_finite_rows(const char* name, const Eigen::MatrixBase<Derived>& m, const char* where) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (!m.row(i).allFinite()) fail(std::string(name) + " row " + std::to_string(i) + " is not finite", where);
  }
}

/// The checks both replays make on the IMU and magnetometer series.
void check_imu_log(const Eigen::Ref<const Eigen::VectorXd>& t, const Eigen::Ref<const RowMatrix<3>>& gyro,
                   const Eigen::Ref<const RowMatrix<3>>& accel, const Eigen::Ref<const Eigen::VectorXd>& t_mag,
                   const Eigen::Ref<const RowMatrix<3>>& mag, const char* where) {
  const Eigen::Index n = t.size();
  if (n < 2) fail("t has " + std::to_string(n) + " samples; at least 2 are needed", where);
  if (gyro.rows() != n) fail("gyro has " + std::to_string(gyro.rows()) + " rows; t has " + std::to_string(n), where);
  if (accel.rows() != n) fail("accel has " + std::to_string(accel.rows()) + " rows; t has " + std::to_string(n), where);
  if (mag.rows() != t_mag.size()) {
    fail("mag has " + std::to_string(mag.rows()) + " rows; t_mag has " + std::to_string(t_mag.size()), where);
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!std::isfinite(t(k))) fail("t[" + std::to_string(k) + "] is not finite", where);
    if (k > 0 && !(t(k) > t(k - 1))) {
      fail("t must be strictly increasing (t[" + std::to_string(k) + "] = " + format_value(t(k)) +
           " <= t[" + std::to_string(k - 1) + "] = " + format_value(t(k - 1)) + ")", where);
    }
  }
  for (Eigen::Index j = 0; j < t_mag.size(); ++j) {
    if (!std::isfinite(t_mag(j))) fail("t_mag[" + std::to_string(j) + "] is not finite", where);
    if (j > 0 && t_mag(j) < t_mag(j - 1)) fail("t_mag must be non-decreasing (at " + std::to_string(j) + ")", where);
  }
  require_finite_rows("gyro", gyro, where);
  require_finite_rows("accel", accel, where);
  require_finite_rows("mag", mag, where);
}

}  // namespace

FlightLogReplayResult replay_flight_log(const CascadeEstimatorParams& params,
                                        const Eigen::Ref<const Eigen::VectorXd>& t,
                                        const Eigen::Ref<const RowMatrix<3>>& gyro,
                                        const Eigen::Ref<const RowMatrix<3>>& accel,
                                        const Eigen::Ref<const Eigen::VectorXd>& t_mag,
                                        const Eigen::Ref<const RowMatrix<3>>& mag,
                                        const std::optional<Eigen::Vector3d>& initial_euler,
                                        const std::optional<Eigen::Vector3d>& initial_gyro_bias) {
  params.validate();
  if (params.rate.steady_state_gain) {
    throw std::invalid_argument(
        "RateKalmanFilterParams.steady_state_gain (1) must be false for replay_flight_log: the "
        "log's sample interval varies, the stationary gain holds for one dt only");
  }
  check_imu_log(t, gyro, accel, t_mag, mag, kWhere);
  const Eigen::Index n = t.size();
  if (initial_euler) require_finite(kWhere, "initial_euler", *initial_euler);
  if (initial_gyro_bias) require_finite(kWhere, "initial_gyro_bias", *initial_gyro_bias);

  const double nominal_dt = (t(n - 1) - t(0)) / static_cast<double>(n - 1);
  CascadeEstimator estimator(params, nominal_dt);

  Eigen::Vector3d euler0;
  if (initial_euler) {
    euler0 = *initial_euler;
  } else {
    euler0 = euler_from_gravity(accel.row(0).transpose());
    if (t_mag.size() > 0 && params.ekf.use_magnetometer) {
      euler0.z() = heading_from_magnetometer(mag.row(0).transpose(), euler0.x(), euler0.y(),
                                             params.ekf.mag_declination);
    }
  }
  const Eigen::Vector3d bias0 = initial_gyro_bias ? *initial_gyro_bias : Eigen::Vector3d::Zero();
  estimator.reset(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), euler0, bias0);

  FlightLogReplayResult out;
  out.time = t;
  out.euler.resize(n, 3);
  out.gyro_bias.resize(n, 3);
  out.body_rates.resize(n, 3);
  out.body_angular_acceleration.resize(n, 3);
  out.euler_rates.resize(n, 3);
  out.euler_accelerations.resize(n, 3);
  out.ekf_covariance_diagonal.resize(n, 6);
  out.rate_covariance_diagonal.resize(n, 6);
  out.mag_used = Eigen::VectorXi::Constant(t_mag.size(), -1);
  out.initial_euler = estimator.estimate().euler;
  out.initial_gyro_bias = bias0;

  Eigen::Index j = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double dt = k == 0 ? t(1) - t(0) : t(k) - t(k - 1);
    estimator.update_attitude(gyro.row(k).transpose(), accel.row(k).transpose(), dt);
    while (j < t_mag.size() && t_mag(j) <= t(k)) {
      out.mag_used(j) = estimator.update_magnetometer(mag.row(j).transpose()) ? 1 : 0;
      ++j;
    }
    const StateEstimate& e = estimator.estimate();
    out.euler.row(k) = e.euler.transpose();
    out.gyro_bias.row(k) = estimator.gyro_bias().transpose();
    out.body_rates.row(k) = e.body_rates.transpose();
    out.body_angular_acceleration.row(k) = estimator.body_angular_acceleration().transpose();
    out.euler_rates.row(k) = e.euler_rates.transpose();
    out.euler_accelerations.row(k) = e.euler_accelerations.transpose();
    out.ekf_covariance_diagonal.row(k) = estimator.ekf_covariance_diagonal().transpose();
    out.rate_covariance_diagonal.row(k) = estimator.rate_covariance_diagonal().transpose();
  }
  out.accel_updates_used = estimator.accel_updates_used();
  out.accel_updates_skipped = estimator.accel_updates_skipped();
  out.accel_updates_downweighted = estimator.accel_updates_downweighted();
  out.mag_updates_used = estimator.mag_updates_used();
  out.mag_updates_rejected = estimator.mag_updates_rejected();
  out.mag_norm_reference = estimator.ekf().mag_norm_reference();
  out.mag_dip_reference = estimator.ekf().mag_dip_reference();
  return out;
}

AidedReplayResult replay_flight_log_aided(const BiasAugmentedEkfParams& params,
                                          const Eigen::Ref<const Eigen::VectorXd>& t,
                                          const Eigen::Ref<const RowMatrix<3>>& gyro,
                                          const Eigen::Ref<const RowMatrix<3>>& accel,
                                          const Eigen::Ref<const Eigen::VectorXd>& t_mag,
                                          const Eigen::Ref<const RowMatrix<3>>& mag,
                                          const Eigen::Ref<const Eigen::VectorXd>& t_aid,
                                          const Eigen::Ref<const RowMatrix<3>>& aid_position,
                                          const Eigen::Ref<const RowMatrix<3>>& aid_velocity,
                                          const std::optional<Eigen::Vector3d>& initial_euler,
                                          const std::optional<Eigen::Vector3d>& initial_gyro_bias,
                                          const std::optional<Eigen::Vector3d>& initial_accel_bias,
                                          bool tilt_from_accelerometer) {
  constexpr const char* kAided = "replay_flight_log_aided";
  params.validate();
  check_imu_log(t, gyro, accel, t_mag, mag, kAided);
  const Eigen::Index n = t.size();
  const Eigen::Index m = t_aid.size();
  if (aid_position.rows() != m || aid_velocity.rows() != m) {
    fail("aid_position / aid_velocity have " + std::to_string(aid_position.rows()) + " / " +
         std::to_string(aid_velocity.rows()) + " rows; t_aid has " + std::to_string(m), kAided);
  }
  for (Eigen::Index j = 0; j < m; ++j) {
    if (!std::isfinite(t_aid(j))) fail("t_aid[" + std::to_string(j) + "] is not finite", kAided);
    if (j > 0 && t_aid(j) < t_aid(j - 1)) fail("t_aid must be non-decreasing (at " + std::to_string(j) + ")", kAided);
  }
  if (initial_euler) require_finite(kAided, "initial_euler", *initial_euler);
  if (initial_gyro_bias) require_finite(kAided, "initial_gyro_bias", *initial_gyro_bias);
  if (initial_accel_bias) require_finite(kAided, "initial_accel_bias", *initial_accel_bias);

  Eigen::Vector3d euler0;
  if (initial_euler) {
    euler0 = *initial_euler;
  } else {
    euler0 = euler_from_gravity(accel.row(0).transpose());
    if (t_mag.size() > 0 && params.use_magnetometer) {
      euler0.z() = heading_from_magnetometer(mag.row(0).transpose(), euler0.x(), euler0.y(),
                                             params.mag_declination);
    }
  }
  // The aiding sample the start takes its velocity and position from.
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero(), p0 = Eigen::Vector3d::Zero();
  if (m > 0) {
    Eigen::Index j0 = 0;
    while (j0 + 1 < m && t_aid(j0 + 1) <= t(0)) ++j0;
    for (int i = 0; i < 3; ++i) {
      if (std::isfinite(aid_velocity(j0, i))) v0(i) = aid_velocity(j0, i);
      if (std::isfinite(aid_position(j0, i))) p0(i) = aid_position(j0, i);
    }
  }
  const Eigen::Vector3d bg0 = initial_gyro_bias ? *initial_gyro_bias : Eigen::Vector3d::Zero();
  const Eigen::Vector3d ba0 = initial_accel_bias ? *initial_accel_bias : Eigen::Vector3d::Zero();
  BiasAugmentedEkf ekf(params);
  ekf.reset(euler0, v0, p0, bg0, ba0);
  if (tilt_from_accelerometer) ekf.couple_tilt_to_accel_bias();

  AidedReplayResult out;
  out.time = t;
  out.euler.resize(n, 3);
  out.gyro_bias.resize(n, 3);
  out.accel_bias.resize(n, 3);
  out.velocity.resize(n, 3);
  out.position.resize(n, 3);
  out.covariance_diagonal.resize(n, 15);
  out.aided.resize(n);
  out.bias_learning.resize(n);
  out.initial_euler = ekf.euler();
  out.initial_gyro_bias = bg0;
  out.initial_accel_bias = ba0;

  Eigen::Index j_aid = 0, j_mag = 0;
  // aiding samples before the start are not fused (the start already took its values)
  while (j_aid < m && t_aid(j_aid) < t(0)) ++j_aid;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double dt = k == 0 ? t(1) - t(0) : t(k) - t(k - 1);
    ekf.predict(gyro.row(k).transpose(), accel.row(k).transpose(), dt);
    while (j_aid < m && t_aid(j_aid) <= t(k)) {
      ekf.update_velocity(aid_velocity.row(j_aid).transpose());
      ekf.update_position(aid_position.row(j_aid).transpose());
      ++j_aid;
    }
    while (j_mag < t_mag.size() && t_mag(j_mag) <= t(k)) {
      ekf.update_magnetometer(mag.row(j_mag).transpose());
      ++j_mag;
    }
    out.euler.row(k) = ekf.euler().transpose();
    out.gyro_bias.row(k) = ekf.gyro_bias().transpose();
    out.accel_bias.row(k) = ekf.accel_bias().transpose();
    out.velocity.row(k) = ekf.velocity().transpose();
    out.position.row(k) = ekf.position().transpose();
    out.covariance_diagonal.row(k) = ekf.covariance_diagonal().transpose();
    out.aided(k) = ekf.aided() ? 1 : 0;
    out.bias_learning(k) = ekf.accel_bias_learning() ? 1 : 0;
  }
  out.velocity_updates_used = ekf.velocity_updates_used();
  out.velocity_updates_rejected = ekf.velocity_updates_rejected();
  out.position_updates_used = ekf.position_updates_used();
  out.position_updates_rejected = ekf.position_updates_rejected();
  out.gravity_updates_used = ekf.gravity_updates_used();
  out.gravity_updates_skipped = ekf.gravity_updates_skipped();
  out.mag_updates_used = ekf.mag_updates_used();
  out.mag_updates_rejected = ekf.mag_updates_rejected();
  out.unaided_steps = ekf.unaided_steps();
  out.accel_bias_limited = ekf.accel_bias_limited();
  return out;
}

}  // namespace quadrobust
