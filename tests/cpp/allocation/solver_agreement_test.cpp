// SLSQP (NLopt) against the dedicated projected-Newton solver: the same problem, so
// where both converge to the same minimiser they must agree to 1e-6 rad and 1e-6 N.
//  - Random calls: z_prev = the solution of a random command, then a new command
//    perturbed by 0.01 ... 30 m/s^2 (from interior optima to every bound active, incl.
//    mu pointing down faster than gravity) and a yaw reference moved by 0.001 ... 3 rad;
//    dt = 10 ms. J is not convex: when the command is far out of reach, two faces of
//    the box can both hold a local minimum. Such cases are classified, not hidden:
//    both results verified first-order stationary on the box and > 1e-3 apart ->
//    "distinct local minima" (counted, must stay rare); U1 = 0 at the solution ->
//    "degenerate" (B does not depend on the angles there); anything else must agree.
//  - A closed-loop-like command sequence (helix + noise, dt = 1 ms), each solver on its
//    own warm-started sequence: every step must agree.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "quadrobust/control/attitude_allocator.hpp"
#include "quadrobust/sim/reference_trajectory.hpp"

namespace quadrobust {
namespace {

constexpr double kTwoPi = 6.283185307179586;

AttitudeAllocatorParams params_for(AllocationMethod m, AllocationStart start = AllocationStart::previous_or_closed_form) {
  AttitudeAllocatorParams p;
  p.method = m;
  p.warm_start = start;
  return p;
}

/// max_i |z_i - P(z - grad J)_i|: zero exactly at a first-order stationary point on the box.
double first_order_error(const AllocationCost& c, const Eigen::Vector4d& z, const Eigen::Vector4d& lo,
                         const Eigen::Vector4d& hi) {
  Eigen::Vector4d g;
  c.evaluate(z, &g);
  return (z - (z - g).cwiseMax(lo).cwiseMin(hi)).cwiseAbs().maxCoeff();
}

/// Both solvers from the same warm start (start_kind) over the random calls of the header.
void check_random_commands(AllocationStart start_kind, const char* start_name) {
  const double dt = 0.01;
  const AttitudeAllocatorParams ps = params_for(AllocationMethod::slsqp, start_kind);
  AttitudeAllocator slsqp(ps, dt), fast(params_for(AllocationMethod::fast, start_kind), dt),
      start(params_for(AllocationMethod::fast), 1.0);
  std::mt19937 rng(2024);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const double sigma_mu[4] = {0.01, 0.3, 3.0, 30.0};
  const double sigma_psi[3] = {0.001, 0.1, 3.0};

  const int n = 20000;
  int both_converged = 0, slsqp_only_failed = 0, fast_only_failed = 0, compared = 0, with_bound = 0, interior = 0;
  int distinct = 0, fast_lower = 0, degenerate = 0, disagree = 0;
  double max_diff = 0.0, max_diff_interior = 0.0, distinct_cost_gap = 0.0;
  for (int k = 0; k < n; ++k) {
    // Previous solution: the optimum of a random command mu0 (any tilt, clipped by the bounds).
    const Eigen::Vector3d mu0(3 * normal(rng), 3 * normal(rng), 3 * normal(rng));
    const double psi0 = 3.0 * uniform(rng);
    start.reset({0.0, 0.0, psi0, 1.15 * 9.8});
    const Eigen::Vector4d z_prev = start.allocate(mu0, psi0).z;
    Eigen::Vector3d mu = mu0 + sigma_mu[k % 4] * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    if (k % 10 == 7) mu.z() = -9.8 - 5.0 * std::abs(normal(rng));  // falls faster than gravity
    const double psi_ref = psi0 + sigma_psi[k % 3] * normal(rng);

    slsqp.reset(z_prev);
    fast.reset(z_prev);
    const Eigen::Vector4d lo = fast.box_lower(), hi = fast.box_upper();
    const AllocationResult rs = slsqp.allocate(mu, psi_ref);
    const AllocationResult rf = fast.allocate(mu, psi_ref);
    ASSERT_FALSE(rs.fell_back || rf.fell_back) << "case " << k;
    if (!rs.converged || !rf.converged) {
      slsqp_only_failed += !rs.converged && rf.converged;
      fast_only_failed += rs.converged && !rf.converged;
      continue;
    }
    ++both_converged;
    const double diff = (rs.z - rf.z).cwiseAbs().maxCoeff();
    if (rs.z(3) < 1e-9 && rf.z(3) < 1e-9) {
      ++degenerate;
      EXPECT_NEAR(rs.cost, rf.cost, 1e-9 * (1.0 + rf.cost));  // same J, angles free
      continue;
    }
    AllocationCost c{mu, z_prev(2) + std::remainder(psi_ref - z_prev(2), kTwoPi), ps.yaw_weight, ps.nominal_mass,
                     ps.gravity};
    if (diff > 1e-3 && first_order_error(c, rs.z, lo, hi) < 1e-7 && first_order_error(c, rf.z, lo, hi) < 1e-7) {
      ++distinct;
      fast_lower += rf.cost < rs.cost;
      distinct_cost_gap = std::max(distinct_cost_gap, std::abs(rs.cost - rf.cost));
      continue;
    }
    ++compared;
    with_bound += rf.bound_active;
    max_diff = std::max(max_diff, diff);
    if (!rf.bound_active) {
      ++interior;
      max_diff_interior = std::max(max_diff_interior, diff);
    }
    if (diff > 1e-6) {
      ++disagree;
      if (disagree <= 5) {
        std::cout << "  disagreement " << diff << " at case " << k << ": slsqp [" << rs.z.transpose() << "] J "
                  << rs.cost << ", fast [" << rf.z.transpose() << "] J " << rf.cost << "\n";
      }
    }
  }
  std::cout << "[ figures  ] " << start_name << ", " << n << " random calls (dt = 10 ms): both converged "
            << both_converged
            << " (slsqp alone not converged " << slsqp_only_failed << ", fast alone " << fast_only_failed
            << "); compared " << compared << " (" << with_bound << " with an active bound, " << interior
            << " interior): max |z_slsqp - z_fast| = " << max_diff << " (interior " << max_diff_interior
            << "), > 1e-6 in " << disagree << "; distinct local minima " << distinct << " (fast's the lower in "
            << fast_lower << ", cost gap up to "
            << distinct_cost_gap << "), degenerate U1 = 0 " << degenerate << "\n";
  EXPECT_EQ(disagree, 0);
  EXPECT_LT(max_diff, 1e-6);
  EXPECT_GT(compared, 0.9 * n);
  EXPECT_GT(with_bound, n / 2);   // the set does exercise active bounds ...
  EXPECT_GT(interior, n / 20);    // ... and interior optima
  EXPECT_LT(distinct, n / 200);   // two-minima cases stay rare (< 0.5 %)
  // SLSQP stalls short of the first-order test in a few calls (NLopt reports XTOL_REACHED
  // without moving; see attitude_allocator_slsqp.cpp); the projected Newton method does not.
  EXPECT_LT(slsqp_only_failed, n / 100);
  EXPECT_LT(fast_only_failed, n / 2000);
}

TEST(SolverAgreement, SlsqpAndFastAgreeOverRandomCommandsFromThePreviousSolution) {
  check_random_commands(AllocationStart::previous, "start previous");
}

TEST(SolverAgreement, SlsqpAndFastAgreeOverRandomCommandsFromTheBetterOfPreviousAndClosedForm) {
  check_random_commands(AllocationStart::previous_or_closed_form, "start closed form");
}

TEST(SolverAgreement, WarmStartedSequencesStayTogether) {
  // What the closed loop does: mu = helix feedforward + noise, every 1 ms, each solver
  // warm started from its own previous solution.
  const double dt = 0.001;
  AttitudeAllocator slsqp(params_for(AllocationMethod::slsqp), dt), fast(params_for(AllocationMethod::fast), dt);
  ReferenceParams helix;
  helix.kind = ReferenceKind::helix;
  std::mt19937 rng(99);
  std::normal_distribution<double> normal(0.0, 1.0);
  // Coloured noise: 0.5 m/s^2 white noise through two 50 ms low-passes, so the command
  // moves ~0.01 m/s^2 per step and the optimum stays inside the rate box.
  const double pole = std::exp(-dt / 0.05);
  Eigen::Vector3d stage1 = Eigen::Vector3d::Zero(), stage2 = Eigen::Vector3d::Zero();
  double max_diff = 0.0;
  int bound = 0, not_converged = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d white(normal(rng), normal(rng), normal(rng));
    stage1 = pole * stage1 + std::sqrt(1.0 - pole * pole) * 0.5 * white;
    stage2 = pole * stage2 + (1.0 - pole) * stage1;
    // Second half: add a 3 m/s^2 white component: rate bounds active at every step.
    const Eigen::Vector3d mu =
        evaluate_reference(helix, k * dt).acceleration + stage2 + (k >= n / 2 ? 3.0 : 0.0) * white;
    const AllocationResult rs = slsqp.allocate(mu, 0.06);
    const AllocationResult rf = fast.allocate(mu, 0.06);
    not_converged += !rs.converged || !rf.converged;
    bound += rf.bound_active;
    max_diff = std::max(max_diff, (rs.z - rf.z).cwiseAbs().maxCoeff());
  }
  std::cout << "[ figures  ] helix sequence, " << n << " steps: max |z_slsqp - z_fast| = " << max_diff << ", "
            << bound << " steps with an active bound, " << not_converged << " not converged\n";
  EXPECT_LT(max_diff, 1e-6);
  EXPECT_GT(bound, n / 2 - 10);  // the whole second half ...
  EXPECT_LT(bound, n / 2 + n / 10);  // ... and little of the first
  EXPECT_LT(not_converged, 10);
  EXPECT_EQ(slsqp.fallback_count() + fast.fallback_count(), 0);
}

}  // namespace
}  // namespace quadrobust
