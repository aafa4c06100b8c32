#pragma once
// Timing of the attitude allocators (thesis ch. 5) inside C++, for `quadrobust bench`
// and notebooks: the loop over commands runs here, so the figure is the solver's cost,
// not Python's call overhead.

#include <cstdint>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/control/attitude_allocator.hpp"

namespace quadrobust {

struct AllocationTiming {
  double microseconds_per_call = 0.0;  ///< best repetition's wall time / calls
  double mean_iterations = 0.0;        ///< per call
  double bound_share = 0.0;            ///< fraction of calls with an active bound
  long fallbacks = 0;                  ///< calls that fell back to the analytical solution
  long calls = 0;                      ///< commands per repetition
  int repetitions = 0;
};

/// The commands a position loop asks for along the default helix (r = 2 m, 0.5 rad/s):
/// its feedforward acceleration plus coloured noise (0.5 m/s^2 per axis through two
/// first-order low-passes of 50 ms), one row per control step of dt [s].
RowMatrix<3> helix_allocation_commands(long n, double dt, std::uint64_t seed);

/// Allocates every row of mu in sequence (warm started, as in the control loop) with a
/// fresh allocator per repetition; reports the best repetition. repetitions >= 1.
AllocationTiming time_allocation(const AttitudeAllocatorParams& params, const RowMatrix<3>& mu,
                                 double yaw_reference, double dt, int repetitions);

}  // namespace quadrobust
