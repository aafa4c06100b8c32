#pragma once
// Tracking metrics of a run, as the thesis's Tables 8.2-8.7 report them:
// RMS and max of e_X, e_Y, e_Z [m] and e_phi, e_theta, e_psi [deg] over a window
// that leaves out the start-up transient, plus the X-Y area covered while hovering.
//
// Errors are reference minus truth (eq 7.3, 7.13); the attitude reference is the
// filtered reference the attitude controller tracks; the yaw error is wrapped to
// (-180, 180] deg. The thesis quotes the hover area in m^2 without a definition; we
// report the area of the convex hull of the X-Y track in the window (the region the
// vehicle actually visited) and, less sensitive to single excursions, the area of
// the 95 % covariance ellipse, pi * 5.991 * sqrt(det cov(X, Y)).

#include <array>

#include "quadrobust/sim/simulation_log.hpp"

namespace quadrobust {

struct RunMetrics {
  std::array<double, 6> rms{};  ///< x, y, z [m], phi, theta, psi [deg]
  std::array<double, 6> max{};  ///< same order and units
  double xy_hull_area = 0.0;     ///< [m^2] convex hull of the X-Y track in the window
  double xy_ellipse_area = 0.0;  ///< [m^2] 95 % covariance ellipse of the X-Y track
  double window_start = 0.0;     ///< [s] first time included
  long samples = 0;              ///< rows in the window
};

/// Default start of the metrics window [s]: leaves out the start-up transient.
inline constexpr double kDefaultMetricsStart = 5.0;

/// Metrics over t >= window_start. Throws std::invalid_argument if the window is empty.
RunMetrics compute_metrics(const SimulationLog& log, double window_start = kDefaultMetricsStart);

/// Area of the convex hull of points (x_i, y_i) [same units squared].
double convex_hull_area(const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::Ref<const Eigen::VectorXd>& y);

}  // namespace quadrobust
