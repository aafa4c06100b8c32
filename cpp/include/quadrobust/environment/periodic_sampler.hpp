#pragma once
// A PeriodicDisturbance sampled on a uniform time grid t_n = n * spacing, as the
// closed loop needs it (the RK4 stage times of fixed control steps). Each series'
// fundamental phasor e^{i w0 t_n} is advanced by one complex rotation per grid
// point instead of a new sincos, and re-anchored exactly every kAnchorInterval
// points so rounding cannot accumulate (between anchors the phase error stays at
// the 1e-16 level of one rotation times the interval).

#include <cstddef>
#include <vector>

#include "quadrobust/environment/periodic_disturbance.hpp"

namespace quadrobust {

class PeriodicSampler {
 public:
  static constexpr long kAnchorInterval = 1024;

  /// spacing [s] > 0; disturbance.validate_sampling(spacing) must hold. Keeps a reference
  /// to `disturbance`, which must outlive the sampler.
  PeriodicSampler(const PeriodicDisturbance& disturbance, double spacing);

  /// D at the current grid point t_n.
  const Vector6d& value() const { return value_; }
  /// Index n and time n * spacing of the current grid point.
  long index() const { return index_; }
  double time() const { return static_cast<double>(index_) * spacing_; }
  /// Moves to t_{n+1} and returns D there. Allocates nothing.
  const Vector6d& advance();

 private:
  void anchor();

  const PeriodicDisturbance& disturbance_;
  double spacing_;
  long index_ = 0;
  std::vector<double> fundamental_, sin_, cos_, sin_step_, cos_step_;
  Vector6d value_;
};

}  // namespace quadrobust
