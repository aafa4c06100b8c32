#pragma once
// Tracking metrics of a run, as the thesis's Tables 8.2-8.7 report them:
// RMS and max of e_X, e_Y, e_Z [m] and e_phi, e_theta, e_psi [deg] over a window
// that leaves out the start-up transient, plus the X-Y area covered while hovering.
//
// Errors are reference minus truth (eq 7.3, 7.13); the attitude reference is the
// filtered reference the attitude controller tracks; the yaw error is wrapped to
// [-180, 180] deg. The thesis quotes the hover area in m^2 without a definition; we
// report the area of the convex hull of the X-Y track in the window (the region the
// vehicle actually visited) and, less sensitive to single excursions, the area of
// the 95 % covariance ellipse, pi * 5.991 * sqrt(det cov(X, Y)). Both are defined for
// hover runs only (NaN for a tracking reference: the area of a helix means nothing).
//
// The closed loop computes the metrics of its own window (Scenario.metrics_window_start)
// on the full-rate signals while it runs (MetricsAccumulator), whatever part of the log
// it keeps; compute_metrics() recomputes them from a full-rate log for another window.

#include <Eigen/Core>

#include "quadrobust/sim/run_metrics.hpp"
#include "quadrobust/sim/simulation_log.hpp"

namespace quadrobust {

/// Metrics over t >= window_start from the log's rows. Throws std::invalid_argument if
/// the window is empty or the log does not keep every step (decimated or metrics-only).
RunMetrics compute_metrics(const SimulationLog& log, double window_start = kDefaultMetricsStart);

/// The metrics the closed loop computed over its own window (SimulationLog::metrics).
/// Throws std::invalid_argument if no step fell in that window.
RunMetrics run_metrics(const SimulationLog& log);

/// Area of the convex hull of points (x_i, y_i) [same units squared]. Throws
/// std::invalid_argument if x and y differ in length or a point is not finite.
double convex_hull_area(const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::Ref<const Eigen::VectorXd>& y);

}  // namespace quadrobust
