#pragma once
// A six-channel disturbance the user brings as samples (a recorded or designed series),
// added to the built-in ones (eq 8.1/8.2 and the wind): D = [forces as accelerations
// (world, m/s^2) x3, angular accelerations (rad/s^2) x3], the same slots as
// PeriodicDisturbance's, entering the plant at every RK4 stage time.
//
// Between samples D is linear in time (piecewise-linear interpolation: no overshoot of
// the samples, and a series recorded at the control rate is reproduced exactly at the
// step times). Outside [time[0], time[N-1]] it is zero: a short recording (one gust, one
// impact) needs no padding; a series meant to last the whole run must cover it. With no
// samples (the default) there is no sampled disturbance and the loop is unchanged.
//
// Evaluation keeps a cursor on the last interval, so the loop's increasing stage times
// cost O(1) each; any other time falls back to a binary search. Nothing allocates.

#include <Eigen/Core>

#include "quadrobust/common/eigen_types.hpp"

namespace quadrobust {

struct SampledDisturbanceParams {
  /// Most samples (a cost bound: 1e7 x 7 doubles is 560 MB, hours of a 1 kHz recording).
  static constexpr long kMaxSamples = 10'000'000;

  Eigen::VectorXd time;  ///< [s] N = 0 (none) or N >= 2, finite, strictly increasing
  RowMatrix<6> values;   ///< (N, 6) [m/s^2 x3 world, rad/s^2 x3], finite

  bool empty() const { return time.size() == 0; }
  /// Throws std::invalid_argument naming SampledDisturbanceParams.<field> (index and
  /// value of the first bad sample).
  void validate() const;
};

class SampledDisturbance {
 public:
  /// Validates params and keeps a copy of the samples (construction allocates, once).
  explicit SampledDisturbance(const SampledDisturbanceParams& params);

  /// D(t): linear between samples, zero outside them. Allocation-free.
  Vector6d at(double t);
  bool empty() const { return params_.empty(); }
  const SampledDisturbanceParams& params() const { return params_; }

 private:
  SampledDisturbanceParams params_;
  Eigen::Index cursor_ = 0;  ///< interval [time[cursor], time[cursor + 1]] of the last call
};

}  // namespace quadrobust
