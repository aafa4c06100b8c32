#pragma once
// The tracking metrics of sim/metrics.hpp, accumulated one sample at a time, so the
// closed loop computes them on the full-rate signals while it keeps only every k-th
// row of its log (Scenario.log_every) or no rows at all (Scenario.log_series = false).
// compute_metrics() on a stored log feeds its rows through the same accumulator, so the
// two agree bit for bit on the same samples.
//
// Cost per sample: six errors, their squares and maxima; for a hover reference also the
// running X-Y covariance (Welford) and the convex hull (StreamingConvexHull, exact).
//
// The X-Y areas are defined for hover runs only (the region a hovering vehicle wandered
// over); for a tracking reference they are NaN.

#include <Eigen/Core>
#include <array>

#include "quadrobust/sim/convex_hull.hpp"
#include "quadrobust/sim/run_metrics.hpp"

namespace quadrobust {

class MetricsAccumulator {
 public:
  /// Samples at t >= window_start count; `xy_area` turns the hover areas on.
  MetricsAccumulator(double window_start, bool xy_area);

  /// One control step's truth and references (position [m], Euler angles [rad]); steps
  /// before the window are passed over here, inline (most of a short run's steps).
  void add(double t, const Eigen::Vector3d& position, const Eigen::Vector3d& reference_position,
           const Eigen::Vector3d& euler, const Eigen::Vector3d& euler_reference) {
    if (t >= window_start_) add_in_window(position, reference_position, euler, euler_reference);
  }

  long samples() const { return samples_; }
  double window_start() const { return window_start_; }

  /// The metrics so far; `samples == 0` if none fell in the window (the caller decides
  /// whether that is an error).
  RunMetrics result() const;

 private:
  void add_in_window(const Eigen::Vector3d& position, const Eigen::Vector3d& reference_position,
                     const Eigen::Vector3d& euler, const Eigen::Vector3d& euler_reference);

  double window_start_;
  bool xy_area_;
  long samples_ = 0;
  std::array<double, 6> sum_sq_{};
  std::array<double, 6> max_{};
  // Sums of X, Y offsets from the window's first point and of their products.
  double origin_x_ = 0.0, origin_y_ = 0.0;
  double sum_x_ = 0.0, sum_y_ = 0.0, sum_xx_ = 0.0, sum_yy_ = 0.0, sum_xy_ = 0.0;
  StreamingConvexHull hull_;
};

}  // namespace quadrobust
