#pragma once
// The tracking metrics of one run (what sim/metrics.hpp computes and the closed loop
// accumulates): RMS and max of e_X, e_Y, e_Z [m] and e_phi, e_theta, e_psi [deg], and
// for hover runs the X-Y area the vehicle wandered over.

#include <array>

namespace quadrobust {

struct RunMetrics {
  std::array<double, 6> rms{};  ///< x, y, z [m], phi, theta, psi [deg]
  std::array<double, 6> max{};  ///< same order and units
  double xy_hull_area = 0.0;     ///< [m^2] convex hull of the X-Y track in the window (NaN: not a hover run)
  double xy_ellipse_area = 0.0;  ///< [m^2] 95 % covariance ellipse of the X-Y track (NaN: not a hover run)
  double window_start = 0.0;     ///< [s] first time included
  long samples = 0;              ///< control steps in the window
};

/// Default start of the metrics window [s]: leaves out the start-up transient.
inline constexpr double kDefaultMetricsStart = 5.0;

}  // namespace quadrobust
