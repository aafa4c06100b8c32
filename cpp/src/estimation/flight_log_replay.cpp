#include "quadrobust/estimation/flight_log_replay.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr const char* kWhere = "replay_flight_log";

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument(std::string(kWhere) + ": " + what);
}

template <typename Derived>
void require_finite_rows(const char* name, const Eigen::MatrixBase<Derived>& m) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (!m.row(i).allFinite()) fail(std::string(name) + " row " + std::to_string(i) + " is not finite");
  }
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
  const Eigen::Index n = t.size();
  if (n < 2) fail("t has " + std::to_string(n) + " samples; at least 2 are needed");
  if (gyro.rows() != n) fail("gyro has " + std::to_string(gyro.rows()) + " rows; t has " + std::to_string(n));
  if (accel.rows() != n) fail("accel has " + std::to_string(accel.rows()) + " rows; t has " + std::to_string(n));
  if (mag.rows() != t_mag.size()) {
    fail("mag has " + std::to_string(mag.rows()) + " rows; t_mag has " + std::to_string(t_mag.size()));
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!std::isfinite(t(k))) fail("t[" + std::to_string(k) + "] is not finite");
    if (k > 0 && !(t(k) > t(k - 1))) {
      fail("t must be strictly increasing (t[" + std::to_string(k) + "] = " + format_value(t(k)) +
           " <= t[" + std::to_string(k - 1) + "] = " + format_value(t(k - 1)) + ")");
    }
  }
  for (Eigen::Index j = 0; j < t_mag.size(); ++j) {
    if (!std::isfinite(t_mag(j))) fail("t_mag[" + std::to_string(j) + "] is not finite");
    if (j > 0 && t_mag(j) < t_mag(j - 1)) fail("t_mag must be non-decreasing (at " + std::to_string(j) + ")");
  }
  require_finite_rows("gyro", gyro);
  require_finite_rows("accel", accel);
  require_finite_rows("mag", mag);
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

}  // namespace quadrobust
