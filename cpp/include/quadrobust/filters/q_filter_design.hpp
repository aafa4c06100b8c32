#pragma once
// The numbers a researcher tunes a Q filter with, from the analytic continuous
// response (q_filter_response): peak gain (robustness / noise amplification),
// the sensitivity |1 - Q| at the harmonics of the periodic disturbance (residual
// fraction of each harmonic the DOB leaves) and at a low frequency (gusts).

#include <Eigen/Core>

#include "quadrobust/filters/q_filter.hpp"

namespace quadrobust {

struct QFilterDesign {
  double max_gain = 0.0;                   ///< max |Q(j omega)| over omega >= 0
  double max_gain_frequency = 0.0;         ///< [rad/s] where it is reached
  double low_frequency_sensitivity = 0.0;  ///< |1 - Q| at the low frequency
  double low_frequency = 0.0;              ///< [rad/s] the frequency used for it
  Eigen::VectorXd harmonic_frequencies;    ///< i w0, i = 1..n_harmonics [rad/s]
  Eigen::VectorXd harmonic_sensitivity;    ///< |1 - Q(j i w0)|
};

/// max |Q| is searched on 4000 log-spaced points from 1e-2 min(g, lowest corner)
/// to 1e2 max(g, highest corner or harmonic), plus every corner and harmonic and
/// omega = 0, then refined by golden-section search around the best point.
/// n_harmonics in [0, QFilterParams::kMaxBands]; low_frequency [rad/s] >= 0, 0 = use 0.1 g.
/// Throws std::invalid_argument when 1e2 x the highest corner or harmonic overflows.
QFilterDesign design_summary(const QFilterParams& params, int n_harmonics = 10,
                             double low_frequency = 0.0);

}  // namespace quadrobust
