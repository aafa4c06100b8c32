#include "quadrobust/estimation/rate_kalman_filter.hpp"

#include <cmath>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

void RateKalmanFilterParams::validate() const {
  constexpr const char* kOwner = "RateKalmanFilterParams";
  // Squared into variances: each square must be a positive, finite double (a jerk
  // density of 1e-259 squares to 0 and freezes the rate estimate).
  require_positive_std(kOwner, "jerk_noise_density", jerk_noise_density);
  require_positive_std(kOwner, "measurement_noise_std", measurement_noise_std);
  require_positive_std(kOwner, "initial_rate_std", initial_rate_std);
  require_positive_std(kOwner, "initial_acceleration_std", initial_acceleration_std);
}

RateKalmanFilter::RateKalmanFilter(const RateKalmanFilterParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate();
  require_positive("RateKalmanFilter", "dt", dt);
  meas_var_ = params_.measurement_noise_std * params_.measurement_noise_std;
  // Stationary covariance/gain by iterating the recursion (a contraction for this
  // observable, controllable pair); 1e5 steps bound the work for extreme parameters.
  reset();
  Eigen::Matrix2d p = p_;
  for (int i = 0; i < 100000; ++i) {
    const Eigen::Matrix2d before = p;
    steady_gain_ = covariance_step(p, dt_);
    if ((p - before).cwiseAbs().maxCoeff() <= 1e-15 * p.cwiseAbs().maxCoeff()) break;
  }
  p_steady_ = p;
  reset();
}

void RateKalmanFilter::reset(const Eigen::Vector3d& rate, const Eigen::Vector3d& acceleration) {
  rate_ = rate;
  acceleration_ = acceleration;
  if (params_.steady_state_gain && steady_gain_.squaredNorm() > 0.0) {
    p_ = p_steady_;
  } else {
    p_.setZero();
    p_(0, 0) = params_.initial_rate_std * params_.initial_rate_std;
    p_(1, 1) = params_.initial_acceleration_std * params_.initial_acceleration_std;
  }
  gain_.setZero();
}

Eigen::Vector2d RateKalmanFilter::covariance_step(Eigen::Matrix2d& p, double dt) const {
  Eigen::Matrix2d f;
  f << 1.0, dt, 0.0, 1.0;
  const Eigen::Vector2d g(0.5 * dt * dt, dt);
  const double jerk_var = params_.jerk_noise_density * params_.jerk_noise_density / dt;
  Eigen::Matrix2d pp = f * p * f.transpose() + jerk_var * (g * g.transpose());
  // H = [1 0]
  const double s = pp(0, 0) + meas_var_;
  const Eigen::Vector2d k = pp.col(0) / s;
  Eigen::Matrix2d a = Eigen::Matrix2d::Identity();
  a.col(0) -= k;
  const Eigen::Matrix2d pn = a * pp * a.transpose() + meas_var_ * (k * k.transpose());
  p = 0.5 * (pn + pn.transpose());
  return k;
}

void RateKalmanFilter::update(const Eigen::Vector3d& measured_rate, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw_invalid_field("RateKalmanFilter.update", "dt", dt, "be finite and > 0");
  if (params_.steady_state_gain) {
    if (std::abs(dt - dt_) > 1e-9 * dt_) {
      throw_invalid_field("RateKalmanFilter.update", "dt", dt,
                          "equal the construction dt (" + format_value(dt_) +
                              " s) when steady_state_gain is set");
    }
    gain_ = steady_gain_;
  } else {
    gain_ = covariance_step(p_, dt);
  }
  // Predict, then correct each axis with the shared gain.
  const Eigen::Vector3d rate_pred = rate_ + dt * acceleration_;
  const Eigen::Vector3d innovation = measured_rate - rate_pred;
  rate_ = rate_pred + gain_(0) * innovation;
  acceleration_ += gain_(1) * innovation;
}

Eigen::Matrix<double, 6, 1> RateKalmanFilter::covariance_diagonal() const {
  Eigen::Matrix<double, 6, 1> d;
  d << p_(0, 0), p_(0, 0), p_(0, 0), p_(1, 1), p_(1, 1), p_(1, 1);
  return d;
}

double RateKalmanFilter::natural_frequency() const {
  return std::sqrt(params_.jerk_noise_density / (params_.measurement_noise_std * std::sqrt(dt_)));
}

}  // namespace quadrobust
