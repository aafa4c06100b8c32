#include "quadrobust/control/allocation_timing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "quadrobust/common/gaussian_source.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/sim/reference_trajectory.hpp"

namespace quadrobust {

RowMatrix<3> helix_allocation_commands(long n, double dt, std::uint64_t seed) {
  if (n < 1) throw_invalid_field("helix_allocation_commands", "n", static_cast<double>(n), "be >= 1");
  require_positive("helix_allocation_commands", "dt", dt);
  ReferenceParams helix;
  helix.kind = ReferenceKind::helix;
  GaussianSource noise(seed, 0x616c6c6fULL);  // "allo"
  const double pole = std::exp(-dt / 0.05);
  const double drive = std::sqrt(1.0 - pole * pole) * 0.5;  // stationary std 0.5 m/s^2
  Eigen::Vector3d stage1 = Eigen::Vector3d::Zero(), stage2 = Eigen::Vector3d::Zero();
  RowMatrix<3> mu(n, 3);
  for (long k = 0; k < n; ++k) {
    const Eigen::Vector3d white(noise.standard_normal(), noise.standard_normal(), noise.standard_normal());
    stage1 = pole * stage1 + drive * white;
    stage2 = pole * stage2 + (1.0 - pole) * stage1;
    mu.row(k) = (evaluate_reference(helix, static_cast<double>(k) * dt).acceleration + stage2).transpose();
  }
  return mu;
}

AllocationTiming time_allocation(const AttitudeAllocatorParams& params, const RowMatrix<3>& mu,
                                 double yaw_reference, double dt, int repetitions) {
  if (repetitions < 1) throw_invalid_field("time_allocation", "repetitions", repetitions, "be >= 1");
  if (mu.rows() < 1) throw_invalid_field("time_allocation", "mu rows", static_cast<double>(mu.rows()), "be >= 1");
  AllocationTiming out;
  out.calls = static_cast<long>(mu.rows());
  out.repetitions = repetitions;
  double best = std::numeric_limits<double>::infinity();
  volatile double sink = 0.0;  // keeps the results observable, so no call is elided
  for (int rep = 0; rep < repetitions; ++rep) {
    AttitudeAllocator allocator(params, dt);
    long iterations = 0, bound = 0;
    double sum = 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    for (Eigen::Index k = 0; k < mu.rows(); ++k) {
      const AllocationResult r = allocator.allocate(mu.row(k).transpose(), yaw_reference);
      iterations += r.iterations;
      bound += r.bound_active ? 1 : 0;
      sum += r.z(0) + r.z(3);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sink = sink + sum;
    best = std::min(best, seconds);
    out.mean_iterations = static_cast<double>(iterations) / static_cast<double>(out.calls);
    out.bound_share = static_cast<double>(bound) / static_cast<double>(out.calls);
    out.fallbacks = allocator.fallback_count();
  }
  out.microseconds_per_call = 1e6 * best / static_cast<double>(out.calls);
  return out;
}

}  // namespace quadrobust
