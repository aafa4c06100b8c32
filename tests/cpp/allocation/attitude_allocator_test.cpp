// Attitude allocator (thesis ch. 5, eq 5.1-5.7): the model B(z) against the rotation
// matrix, its derivatives against finite differences, the closed-form solution when no
// bound is active, the magnitude and rate bounds under feasible and infeasible
// commands, the yaw drift of the thesis's cost (w = 0), the fallback on non-finite
// input (through NLopt's failure path for SLSQP), copies, no allocation in the fast and
// analytical paths, and every params check.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/control/attitude_allocator.hpp"
#include "quadrobust/model/rotations.hpp"

// ---- heap-allocation counter: every malloc of the test executable is counted ----
// (operator new and NLopt's C code both end in malloc). Counts only while enabled.
// Under AddressSanitizer (QUADROBUST_SANITIZE=address) the sanitizer owns malloc: a
// second definition of malloc crashes its start-up, so the count goes through the
// sanitizer allocator's own hook instead. Otherwise malloc is interposed, which needs glibc (it
// exports __libc_malloc); elsewhere the allocation test is skipped.
#include <atomic>
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
void count_allocation() {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
// The sanitizers that bring their own allocator: GCC says so with __SANITIZE_*__, Clang
// with __has_feature.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define QUADROBUST_SANITIZER_OWNS_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define QUADROBUST_SANITIZER_OWNS_MALLOC 1
#endif
#endif

#if defined(QUADROBUST_SANITIZER_OWNS_MALLOC)
#define QUADROBUST_COUNTS_ALLOCATIONS 1
// Exported by the sanitizer runtimes (compiler-rt's sanitizer/allocator_interface.h, which
// GCC does not install): called on every allocation and free of the sanitizer's allocator.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_sanitizer_malloc(const volatile void*, std::size_t) { count_allocation(); }
void on_sanitizer_free(const volatile void*) {}
const int g_sanitizer_hooks = __sanitizer_install_malloc_and_free_hooks(on_sanitizer_malloc, on_sanitizer_free);
}  // namespace
#elif defined(__GLIBC__)
#define QUADROBUST_COUNTS_ALLOCATIONS 1
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t size) {
  count_allocation();
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  count_allocation();
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  count_allocation();
  return __libc_realloc(p, size);
}
#endif

namespace quadrobust {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr AllocationMethod kMethods[3] = {AllocationMethod::analytical, AllocationMethod::slsqp,
                                          AllocationMethod::fast};
const char* name(AllocationMethod m) {
  return m == AllocationMethod::analytical ? "analytical" : m == AllocationMethod::slsqp ? "slsqp" : "fast";
}

AttitudeAllocatorParams params_for(AllocationMethod m) {
  AttitudeAllocatorParams p;
  p.method = m;
  return p;
}

/// eq 6.12-6.14 written out independently of the library (no floor: mu_Z + g > 0 here).
Eigen::Vector4d closed_form(const Eigen::Vector3d& mu, double psi, double m, double g) {
  const double n = std::sqrt(mu.x() * mu.x() + mu.y() * mu.y() + (mu.z() + g) * (mu.z() + g));
  const double phi = std::asin((std::sin(psi) * mu.x() - std::cos(psi) * mu.y()) / n);
  const double theta = std::asin((std::cos(psi) * mu.x() + std::sin(psi) * mu.y()) / (n * std::cos(phi)));
  return {phi, theta, psi, m * n};
}

void expect_within_box(const Eigen::Vector4d& z, const Eigen::Vector4d& z_prev, const AttitudeAllocatorParams& p,
                       double dt, const char* what) {
  for (int i = 0; i < 4; ++i) {
    const double slack = 1e-12 * (1.0 + std::abs(z(i)));
    EXPECT_TRUE(std::isfinite(z(i))) << what;
    EXPECT_GE(z(i), p.lower(i) - slack) << what << " z[" << i << "]";
    EXPECT_LE(z(i), p.upper(i) + slack) << what << " z[" << i << "]";
    EXPECT_LE(std::abs(z(i) - z_prev(i)), p.rate_limit(i) * dt + slack) << what << " rate z[" << i << "]";
  }
}

// ---- params ----

TEST(AttitudeAllocatorParams, DefaultsAreValidAndDocumented) {
  const AttitudeAllocatorParams p;
  EXPECT_NO_THROW(p.validate());
  EXPECT_EQ(p.method, AllocationMethod::slsqp);
  EXPECT_NEAR(p.upper(0), 30 * kDeg, 1e-15);
  EXPECT_NEAR(p.lower(1), -30 * kDeg, 1e-15);
  EXPECT_NEAR(p.upper(2), kPi, 1e-15);
  EXPECT_EQ(p.lower(3), 0.0);
  EXPECT_EQ(p.upper(3), 36.0);  // = PositionControllerParams::max_thrust, 80 % of 45 N
  EXPECT_EQ(p.rate_limit, Eigen::Vector4d(3.0, 3.0, 1.0, 200.0));
  EXPECT_EQ(p.yaw_weight, 50.0);
  EXPECT_NEAR(p.min_vertical_acceleration, 0.3 * p.gravity, 1e-12);
  // Hover is inside the bounds with margin.
  EXPECT_LT(p.nominal_mass * p.gravity, 0.5 * p.upper(3));
}

TEST(AttitudeAllocatorParams, EveryFieldIsChecked) {
  auto with = [](auto change) {
    AttitudeAllocatorParams p;
    change(p);
    return p;
  };
  EXPECT_INVALID(with([](auto& p) { p.lower(1) = 0.6; }).validate(), "AttitudeAllocatorParams.lower[1] (0.6) must be <= upper[1]");
  EXPECT_INVALID(with([](auto& p) { p.lower(3) = 40.0; }).validate(), "lower[3] (40) must be <= upper[3] (36) (U1)");
  EXPECT_INVALID(with([](auto& p) { p.upper(2) = kNaN; }).validate(), "AttitudeAllocatorParams.upper[2] (nan)");
  EXPECT_INVALID(with([](auto& p) { p.lower(0) = -kInf; }).validate(), "AttitudeAllocatorParams.lower[0] (-inf)");
  EXPECT_INVALID(with([](auto& p) { p.upper(0) = 1.6; }).validate(), "upper[0] (1.6) must be <= pi/2");
  EXPECT_INVALID(with([](auto& p) { p.lower(1) = -1.6; }).validate(), "lower[1] (-1.6) must be >= -pi/2");
  EXPECT_INVALID(with([](auto& p) { p.lower(3) = -1.0; }).validate(), "lower[3] (-1) must be >= 0");
  EXPECT_INVALID(with([](auto& p) { p.rate_limit(2) = -0.1; }).validate(), "AttitudeAllocatorParams.rate_limit[2] (-0.1)");
  EXPECT_INVALID(with([](auto& p) { p.rate_limit(0) = kInf; }).validate(), "rate_limit[0] (inf)");
  EXPECT_INVALID(with([](auto& p) { p.yaw_weight = -1.0; }).validate(), "AttitudeAllocatorParams.yaw_weight (-1)");
  EXPECT_INVALID(with([](auto& p) { p.yaw_weight = kNaN; }).validate(), "yaw_weight (nan)");
  EXPECT_INVALID(with([](auto& p) { p.nominal_mass = 0.0; }).validate(), "AttitudeAllocatorParams.nominal_mass (0)");
  EXPECT_INVALID(with([](auto& p) { p.nominal_mass = -1.15; }).validate(), "nominal_mass (-1.15)");
  EXPECT_INVALID(with([](auto& p) { p.gravity = 0.0; }).validate(), "AttitudeAllocatorParams.gravity (0)");
  EXPECT_INVALID(with([](auto& p) { p.min_vertical_acceleration = 0.0; }).validate(), "min_vertical_acceleration (0)");
  EXPECT_INVALID(with([](auto& p) { p.min_vertical_acceleration = 9.8; }).validate(), "min_vertical_acceleration (9.8) must be < gravity");
  EXPECT_INVALID(with([](auto& p) { p.max_iterations = 0; }).validate(), "AttitudeAllocatorParams.max_iterations (0) must be >= 1");
  EXPECT_INVALID(with([](auto& p) { p.tolerance = 0.0; }).validate(), "AttitudeAllocatorParams.tolerance (0)");
  // Equal bounds (a fixed variable) and a zero rate limit are allowed for psi.
  EXPECT_NO_THROW(with([](auto& p) { p.lower(2) = p.upper(2) = 0.1; }).validate());
  EXPECT_NO_THROW(with([](auto& p) { p.rate_limit(2) = 0.0; }).validate());
  // The constructor validates, and checks dt.
  EXPECT_INVALID(AttitudeAllocator(with([](auto& p) { p.yaw_weight = -2.0; }), 0.01), "yaw_weight (-2)");
  EXPECT_INVALID(AttitudeAllocator(AttitudeAllocatorParams{}, 0.0), "AttitudeAllocator.dt (0)");
  EXPECT_INVALID(AttitudeAllocator(AttitudeAllocatorParams{}, kNaN), "AttitudeAllocator.dt (nan)");
}

TEST(AttitudeAllocator, ResetRejectsPointsOutsideTheBounds) {
  AttitudeAllocator a(AttitudeAllocatorParams{}, 0.001);
  EXPECT_INVALID(a.reset({0.0, 0.7, 0.0, 10.0}), "AttitudeAllocator.reset.z0[1] (0.7) must lie within [lower, upper]");
  EXPECT_INVALID(a.reset({0.0, 0.0, 0.0, 40.0}), "z0[3] (40)");
  EXPECT_INVALID(a.reset({kNaN, 0.0, 0.0, 10.0}), "z0[0] (nan)");
  const Eigen::Vector4d z0(0.1, -0.2, 1.0, 20.0);
  a.reset(z0);
  EXPECT_EQ(a.previous(), z0);
  EXPECT_EQ(a.box_lower(), Eigen::Vector4d(0.1 - 0.003, -0.2 - 0.003, 1.0 - 0.001, 20.0 - 0.2));
  EXPECT_EQ(a.box_upper(), Eigen::Vector4d(0.1 + 0.003, -0.2 + 0.003, 1.0 + 0.001, 20.0 + 0.2));
  a.reset({0.5235987755982988, 0.0, 0.0, 36.0});  // on the magnitude bounds: the box is clipped
  EXPECT_EQ(a.box_upper()(0), 0.5235987755982988);
  EXPECT_EQ(a.box_upper()(3), 36.0);
}

// ---- the model ----

TEST(AllocationModel, OutputIsTheCorrectedRotationTimesThrust) {
  // eq 5.4 = R(phi, theta, psi) e_z U1 / m - g e_z with R of model/rotations.hpp.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector4d z(u(rng), u(rng), 2.0 * u(rng), 20.0 + 10.0 * u(rng));
    const Eigen::Vector3d expected =
        rotation_matrix(z.head<3>()).col(2) * z(3) / 1.15 - Eigen::Vector3d(0, 0, 9.8);
    worst = std::max(worst, (allocation_output(z, 1.15, 9.8) - expected).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-13);
  // Level hover: U1 = m g gives B = 0.
  EXPECT_LT(allocation_output({0, 0, 0.7, 1.15 * 9.8}, 1.15, 9.8).norm(), 1e-15);
}

TEST(AllocationModel, JacobianGradientAndHessianMatchFiniteDifferences) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_jac = 0.0, worst_grad = 0.0, worst_hess = 0.0, worst_gn = 0.0;
  for (int k = 0; k < 100; ++k) {
    AllocationCost c;
    c.mu = Eigen::Vector3d(8 * u(rng), 8 * u(rng), 8 * u(rng));  // large residuals too
    c.yaw_reference = u(rng);
    c.yaw_weight = k % 2 ? 50.0 : 0.0;
    const Eigen::Vector4d z(0.8 * u(rng), 0.8 * u(rng), 3.0 * u(rng), 15.0 + 10.0 * u(rng));
    Eigen::Vector4d g;
    Eigen::Matrix4d h, gn;
    c.evaluate(z, &g, &h, &gn);
    const Eigen::Matrix<double, 3, 4> jac = allocation_jacobian(z, c.nominal_mass);
    for (int i = 0; i < 4; ++i) {
      const double step = i == 3 ? 1e-4 : 1e-6;
      Eigen::Vector4d zp = z, zm = z;
      zp(i) += step;
      zm(i) -= step;
      const Eigen::Vector3d dB = (allocation_output(zp, c.nominal_mass, c.gravity) -
                                  allocation_output(zm, c.nominal_mass, c.gravity)) / (2 * step);
      worst_jac = std::max(worst_jac, (dB - jac.col(i)).cwiseAbs().maxCoeff() / (1.0 + jac.col(i).norm()));
      const double dJ = (c.evaluate(zp) - c.evaluate(zm)) / (2 * step);
      worst_grad = std::max(worst_grad, std::abs(dJ - g(i)) / (1.0 + std::abs(g(i))));
      Eigen::Vector4d gp, gm;
      c.evaluate(zp, &gp);
      c.evaluate(zm, &gm);
      const Eigen::Vector4d dg = (gp - gm) / (2 * step);
      worst_hess = std::max(worst_hess, (dg - h.col(i)).cwiseAbs().maxCoeff() / (1.0 + h.col(i).norm()));
    }
    // Gauss-Newton Hessian = dB^T dB + 2 w e_psi e_psi^T.
    Eigen::Matrix4d expected_gn = jac.transpose() * jac;
    expected_gn(2, 2) += 2.0 * c.yaw_weight;
    worst_gn = std::max(worst_gn, (gn - expected_gn).cwiseAbs().maxCoeff());
    EXPECT_LT((h - h.transpose()).cwiseAbs().maxCoeff(), 1e-15);
  }
  std::cout << "[ figures  ] finite-difference errors (relative): jacobian " << worst_jac << ", gradient "
            << worst_grad << ", hessian " << worst_hess << "; Gauss-Newton " << worst_gn << "\n";
  EXPECT_LT(worst_jac, 1e-8);
  EXPECT_LT(worst_grad, 1e-7);
  EXPECT_LT(worst_hess, 1e-7);
  EXPECT_LT(worst_gn, 1e-10);
}

// ---- solutions ----

TEST(AttitudeAllocator, EqualsTheClosedFormWhenNoBoundIsActive) {
  // psi fixed by the yaw term (w > 0, psi_ref reachable), command reachable: the
  // minimiser is the closed form of eq 6.12-6.14 with psi = psi_ref, and J = 0 there.
  // The optimisers run from both starts: from z_prev they have to find it by iterating;
  // from the closed-form start they certify it (the exact-fit stop, next test).
  const double dt = 0.01;
  for (AllocationMethod m : kMethods) {
    for (AllocationStart start : {AllocationStart::previous, AllocationStart::previous_or_closed_form}) {
      if (m == AllocationMethod::analytical && start == AllocationStart::previous) continue;  // no start
      const char* start_name = start == AllocationStart::previous ? "start previous" : "start closed form";
      std::mt19937 rng(11);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      AttitudeAllocatorParams p = params_for(m);
      p.warm_start = start;
      AttitudeAllocator a(p, dt);
      double worst_z = 0.0, worst_mu = 0.0;
      int active = 0, converged = 0;
      long iterations = 0;
      const int n = 500;
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d mu(3 * u(rng), 3 * u(rng), 3 * u(rng));  // tilt < 25 deg, U1 < 17 N
        const double psi_ref = 3.0 * u(rng);
        const Eigen::Vector4d star = closed_form(mu, psi_ref, p.nominal_mass, p.gravity);
        // Warm start near the solution, inside 40 % of the rate box: no bound can be active.
        Eigen::Vector4d z0 = star;
        for (int i = 0; i < 4; ++i) z0(i) += 0.4 * p.rate_limit(i) * dt * u(rng);
        a.reset(z0);
        const AllocationResult r = a.allocate(mu, psi_ref);
        worst_z = std::max(worst_z, (r.z - star).cwiseAbs().maxCoeff());
        worst_mu = std::max(worst_mu, (r.mu_applied - mu).cwiseAbs().maxCoeff());
        active += r.bound_active;
        converged += r.converged;
        iterations += r.iterations;
        EXPECT_FALSE(r.fell_back);
        EXPECT_LT(r.cost, 1e-16);
      }
      std::cout << "[ figures  ] " << name(m) << ", " << start_name << ": max |z - closed form| " << worst_z
                << ", max |B(z) - mu| " << worst_mu << ", mean iterations "
                << static_cast<double>(iterations) / n << " over " << n << " commands\n";
      EXPECT_LT(worst_z, 1e-9) << name(m) << ", " << start_name;
      EXPECT_LT(worst_mu, 1e-9) << name(m) << ", " << start_name;
      EXPECT_EQ(active, 0) << name(m);
      EXPECT_EQ(converged, n) << name(m);
      if (start == AllocationStart::previous) {
        EXPECT_GE(iterations, 2 * n) << name(m);  // it did iterate
      }
    }
  }
}

// The closed form reports J and B(z) from the sines it builds its angles from (no
// trigonometry of its own); they must be those of its z, bound acting or not.
TEST(AttitudeAllocator, ClosedFormCostAndOutputAreThoseOfItsSolution) {
  const AttitudeAllocatorParams p = params_for(AllocationMethod::analytical);
  AttitudeAllocator a(p, 1.0);  // a 1 s step: the rate box is wider than the tilt bounds
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_cost = 0.0, worst_output = 0.0;
  int clipped = 0;
  for (int k = 0; k < 2000; ++k) {
    // Up to 12 m/s^2 sideways: beyond the 30 deg tilt bound in most of the samples.
    const Eigen::Vector3d mu(12.0 * u(rng), 12.0 * u(rng), 4.0 * u(rng));
    const double psi_ref = 3.0 * u(rng);
    const AllocationResult r = a.analytical(mu, psi_ref);
    const AllocationCost c{mu, psi_ref, p.yaw_weight, p.nominal_mass, p.gravity};
    Eigen::Vector3d output;
    const double j = c.evaluate(r.z, nullptr, nullptr, nullptr, &output);
    worst_cost = std::max(worst_cost, std::abs(j - r.cost) / (1.0 + j));
    worst_output = std::max(worst_output, (output - r.mu_applied).cwiseAbs().maxCoeff());
    clipped += r.bound_active;
  }
  std::cout << "[ figures  ] closed form vs fresh evaluation: max |dJ|/(1+J) " << worst_cost
            << ", max |dB| " << worst_output << " m/s^2 (" << clipped << " of 2000 bounded)\n";
  EXPECT_GT(clipped, 100);   // the path with a bound acting, and
  EXPECT_LT(clipped, 1950);  // the one without (the sines' trigonometry) both ran
  EXPECT_LT(worst_cost, 1e-13);
  EXPECT_LT(worst_output, 1e-13);
}

TEST(AttitudeAllocator, ExactFitStopCertifiesAReachableCommand) {
  // J >= 0, so J(z) <= 1/2 (tolerance / m_n)^2 makes z a global minimiser to tolerance.
  // From the closed-form start that holds at once for a reachable command: fast returns
  // it with 0 iterations, SLSQP after NLopt's first evaluation (stopval, code 2).
  const Eigen::Vector3d mu(1.2, -0.7, 0.4);
  const double psi_ref = 0.3;
  for (AllocationMethod m : {AllocationMethod::slsqp, AllocationMethod::fast}) {
    AttitudeAllocatorParams p = params_for(m);
    AttitudeAllocator a(p, 0.01);
    const Eigen::Vector4d star = closed_form(mu, psi_ref, p.nominal_mass, p.gravity);
    a.reset(star + Eigen::Vector4d(0.01, -0.01, 0.005, 0.5));  // near, but not at, the optimum
    const AllocationResult r = a.allocate(mu, psi_ref);
    EXPECT_EQ(r.solver_code, 2) << name(m);
    EXPECT_TRUE(r.converged);
    EXPECT_EQ(r.iterations, m == AllocationMethod::fast ? 0 : 1) << name(m);
    EXPECT_LE(r.cost, p.exact_fit_cost());
    EXPECT_LT((r.z - star).cwiseAbs().maxCoeff(), 1e-12) << name(m);
    // A command out of reach (tilt beyond 30 deg) has no exact fit: the optimiser iterates.
    a.reset(star);
    const AllocationResult far = a.allocate({9.0, 0.0, 0.0}, psi_ref);
    EXPECT_NE(far.solver_code, 2) << name(m);
    EXPECT_GT(far.cost, p.exact_fit_cost());
    EXPECT_GE(far.iterations, 1);
    EXPECT_TRUE(far.bound_active);
  }
}

TEST(AttitudeAllocator, ReachesTheClosedFormFromHoverThroughTheRateLimits) {
  // A step command from hover: the optimisers move at the rate limits until they reach
  // the closed form, and then stay on it. Time to arrive = the slowest component.
  const double dt = 0.001;
  const Eigen::Vector3d mu(2.0, -1.0, 1.5);
  const double psi_ref = 0.3;
  for (AllocationMethod m : {AllocationMethod::slsqp, AllocationMethod::fast}) {
    const AttitudeAllocatorParams p = params_for(m);
    AttitudeAllocator a(p, dt);
    const Eigen::Vector4d start = a.previous();
    const Eigen::Vector4d star = closed_form(mu, psi_ref, p.nominal_mass, p.gravity);
    const double expected_steps =
        ((star - start).cwiseAbs().cwiseQuotient(p.rate_limit * dt)).maxCoeff();  // yaw: 300 steps
    int arrived = -1;
    for (int k = 0; k < 600; ++k) {
      const Eigen::Vector4d before = a.previous();
      const AllocationResult r = a.allocate(mu, psi_ref);
      expect_within_box(r.z, before, p, dt, name(m));
      if (arrived < 0 && (r.z - star).cwiseAbs().maxCoeff() < 1e-9) arrived = k + 1;
    }
    std::cout << "[ figures  ] " << name(m) << ": reached the closed form after " << arrived
              << " steps (slowest component needs " << expected_steps << ")\n";
    EXPECT_GE(arrived, static_cast<int>(std::floor(expected_steps)));
    EXPECT_LE(arrived, static_cast<int>(std::ceil(expected_steps)) + 30);
    EXPECT_LT((a.previous() - star).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(AttitudeAllocator, NeverViolatesABoundOrARateLimitEvenForInfeasibleCommands) {
  // Random sequences mixing feasible commands, mu pointing down faster than gravity,
  // huge horizontal requests and jumps; every method, every step.
  const double dt = 0.002;
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (AllocationMethod m : kMethods) {
    const AttitudeAllocatorParams p = params_for(m);
    AttitudeAllocator a(p, dt);
    int tilt_at_bound = 0, thrust_at_zero = 0, thrust_at_max = 0, fallbacks = 0;
    Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
    for (int k = 0; k < 6000; ++k) {
      if (k % 300 == 0) direction = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();  // per segment
      const Eigen::Vector3d wobble(u(rng), u(rng), u(rng));
      Eigen::Vector3d mu;
      switch ((k / 300) % 5) {
        case 0: mu = 2.0 * wobble; break;                                                   // feasible
        case 1: mu = Eigen::Vector3d(wobble.x(), wobble.y(), -15.0 - 5 * std::abs(wobble.z())); break;  // falls faster than g
        case 2: mu = 1e3 * Eigen::Vector3d(direction.x(), direction.y(), 0.0) + wobble; break;  // huge horizontal
        case 3: mu = 1e6 * direction + 1e3 * wobble; break;                                 // absurd
        default: mu = Eigen::Vector3d(0.0, 0.0, 40.0) + wobble; break;                      // beyond max thrust
      }
      const Eigen::Vector4d before = a.previous();
      const double yaw = 4.0 * u(rng);
      const AllocationResult bounded_analytical = a.analytical(mu, yaw);  // pure: the fallback
      const AllocationResult r = a.allocate(mu, yaw);
      expect_within_box(r.z, before, p, dt, name(m));
      EXPECT_TRUE(r.mu_applied.allFinite());
      EXPECT_TRUE(std::isfinite(r.cost));
      EXPECT_LT((r.mu_applied - allocation_output(r.z, p.nominal_mass, p.gravity)).norm(), 1e-12);
      tilt_at_bound += std::abs(r.z(0)) > p.upper(0) - 1e-9 || std::abs(r.z(1)) > p.upper(1) - 1e-9;
      if (r.fell_back) {
        // Only NLopt gives up, and only on the absurd segment (|mu| ~ 1e6 m/s^2): its
        // QP fails (code -1); the bounded analytical solution is then used.
        EXPECT_EQ(m, AllocationMethod::slsqp) << "step " << k;
        EXPECT_EQ((k / 300) % 5, 3) << "step " << k;
        EXPECT_EQ(r.z, bounded_analytical.z);
      }
      thrust_at_zero += r.z(3) < 1e-9;
      thrust_at_max += r.z(3) > p.upper(3) - 1e-9;
      fallbacks += r.fell_back;
    }
    std::cout << "[ figures  ] " << name(m) << ": 6000 steps, tilt on its bound " << tilt_at_bound
              << ", U1 = 0 " << thrust_at_zero << ", U1 = max " << thrust_at_max << ", fallbacks " << fallbacks
              << "\n";
    if (m != AllocationMethod::slsqp) {
      EXPECT_EQ(fallbacks, 0);
    }
    EXPECT_LT(fallbacks, 100);
    EXPECT_GT(tilt_at_bound, 0);  // the huge commands did reach the magnitude bounds
    EXPECT_GT(thrust_at_max, 0);
    if (m == AllocationMethod::analytical) {
      EXPECT_EQ(thrust_at_zero, 0);  // the vertical floor keeps a positive thrust
    } else {
      EXPECT_GT(thrust_at_zero, 0);  // the optimisers shed all thrust to fall (rotors cannot pull)
    }
  }
}

TEST(AttitudeAllocator, FallingFasterThanGravity) {
  // mu_Z = -15 m/s^2: the best a rotor can do is U1 = 0. The optimisers go there at the
  // thrust rate limit (11.27 N / 0.2 N per step = 57 steps); the analytical solution keeps
  // the floored vertical specific force 0.3 g, i.e. U1 = 0.3 m g.
  const double dt = 0.001;
  for (AllocationMethod m : kMethods) {
    AttitudeAllocator a(params_for(m), dt);
    int steps_to_zero = -1;
    for (int k = 0; k < 200; ++k) {
      const AllocationResult r = a.allocate({0.0, 0.0, -15.0}, 0.0);
      if (steps_to_zero < 0 && r.z(3) == 0.0) steps_to_zero = k + 1;
    }
    const double u1 = a.previous()(3);
    std::cout << "[ figures  ] " << name(m) << ": U1 after 200 steps " << u1 << " N, at 0 after "
              << steps_to_zero << " steps\n";
    if (m == AllocationMethod::analytical) {
      EXPECT_NEAR(u1, 0.3 * 1.15 * 9.8, 1e-9);
    } else {
      EXPECT_EQ(u1, 0.0);
      EXPECT_EQ(steps_to_zero, 57);  // ceil(11.27 / 0.2)
    }
  }
}

TEST(AttitudeAllocator, YawDriftsWithoutTheYawTerm) {
  // The thesis's cost (w = 0) leaves yaw free: for any psi the closed form finds phi,
  // theta with B = mu. (1) Non-uniqueness: J = 0 at every psi. (2) Drift: a feasible
  // horizontal command rotating at 0.5 rad/s (3 m/s^2, 17 deg of tilt) for 20 s is
  // followed exactly by both optimisers, but with w = 0 yaw wanders off psi_ref = 0:
  // from the thesis's warm start z_prev by radians (each step's minimum-norm correction
  // turns yaw with the command); from the closed-form start (psi = psi_ref, an exact fit
  // whenever the command is reachable, so the start itself brings yaw back) still by
  // ~0.1 rad while the rate bounds act in the first second's tilt-up, where turning yaw
  // costs nothing. With w = 50 it stays at psi_ref from either start.
  const AttitudeAllocatorParams p;
  AllocationCost thesis;
  thesis.mu = Eigen::Vector3d(3.0, -1.0, 0.5);
  thesis.yaw_weight = 0.0;
  for (double psi : {-2.5, -1.0, 0.0, 0.7, 2.0}) {
    EXPECT_LT(thesis.evaluate(closed_form(thesis.mu, psi, p.nominal_mass, p.gravity)), 1e-25) << psi;
  }
  for (AllocationMethod m : {AllocationMethod::slsqp, AllocationMethod::fast}) {
    for (AllocationStart start : {AllocationStart::previous, AllocationStart::previous_or_closed_form}) {
      const char* start_name = start == AllocationStart::previous ? "start previous" : "start closed form";
      for (double w : {0.0, 50.0}) {
        AttitudeAllocatorParams q = params_for(m);
        q.yaw_weight = w;
        q.warm_start = start;
        AttitudeAllocator a(q, 0.001);
        double max_psi = 0.0, final_psi = 0.0, max_residual = 0.0;
        for (int k = 0; k < 20000; ++k) {
          const double t = 0.001 * k;
          const Eigen::Vector3d mu(3.0 * std::cos(0.5 * t), 3.0 * std::sin(0.5 * t), 0.0);
          const AllocationResult r = a.allocate(mu, 0.0);
          max_psi = std::max(max_psi, std::abs(r.z(2)));
          final_psi = r.z(2);
          if (t > 1.0) max_residual = std::max(max_residual, (r.mu_applied - mu).norm());
        }
        std::cout << "[ figures  ] " << name(m) << ", " << start_name << ", w = " << w
                  << ": max |psi - psi_ref| " << max_psi << " rad (at 20 s " << final_psi
                  << "), max |B - mu| after 1 s " << max_residual << " m/s^2\n";
        EXPECT_LT(max_residual, 1e-6) << start_name;  // the command is followed either way ...
        if (w == 0.0 && start == AllocationStart::previous) {
          EXPECT_GT(max_psi, 1.0);  // ... but yaw drifts by radians
        } else if (w == 0.0) {
          EXPECT_GT(max_psi, 0.05);  // ... or by a tenth of a radian under the bounds
        } else {
          EXPECT_LT(max_psi, 2e-3) << start_name;  // ... or stays within the initial transient
        }
      }
    }
  }
}

TEST(AttitudeAllocator, YawReferenceIsWrappedToTheNearestTurn) {
  // z_prev's yaw at 3.1 rad, reference -3.1 rad (= 3.18 rad): the short way is up, to the
  // +pi bound, not 6.2 rad down through zero.
  for (AllocationMethod m : kMethods) {
    AttitudeAllocator a(params_for(m), 0.01);
    a.reset({0.0, 0.0, 3.1, 11.27});
    for (int k = 0; k < 20; ++k) a.allocate(Eigen::Vector3d::Zero(), -3.1);
    EXPECT_NEAR(a.previous()(2), kPi, 1e-9) << name(m);
  }
}

TEST(AttitudeAllocator, NonFiniteInputGivesTheHeldBoundedAnalyticalSolution) {
  // Decision (header): no throw, no NaN command. SLSQP gets there through NLopt's own
  // failure path (the objective throws nlopt::forced_stop: code -5).
  for (AllocationMethod m : kMethods) {
    AttitudeAllocator a(params_for(m), 0.001);
    for (int k = 0; k < 50; ++k) a.allocate({1.0, 0.5, 0.2}, 0.1);
    const long before = a.fallback_count();
    const Eigen::Vector4d held = a.previous();
    const AllocationResult expected = a.analytical({kNaN, 0.0, 0.0}, 0.1);
    const AllocationResult r = a.allocate({kNaN, 0.0, 0.0}, 0.1);
    EXPECT_TRUE(r.fell_back) << name(m);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.z, expected.z);
    // The NaN-safe closed form: phi, theta, U1 cannot be computed and hold z_prev; psi
    // comes from the (finite) yaw reference alone and moves towards it at the rate limit.
    EXPECT_EQ(r.z(0), held(0)) << name(m);
    EXPECT_EQ(r.z(1), held(1));
    EXPECT_EQ(r.z(3), held(3));
    EXPECT_EQ(r.z(2), std::min(0.1, held(2) + 0.001));
    EXPECT_TRUE(r.mu_applied.allFinite());
    EXPECT_TRUE(std::isnan(r.cost));
    EXPECT_EQ(r.solver_code, m == AllocationMethod::slsqp ? -5 : AllocationResult::kNonFiniteInput) << name(m);
    EXPECT_EQ(a.fallback_count(), before + 1);
    // Infinite mu and a NaN yaw reference too; a NaN yaw reference still computes
    // phi, theta, U1 in closed form around the held yaw.
    EXPECT_TRUE(a.allocate({kInf, 0.0, 0.0}, 0.1).fell_back);
    const double yaw_before = a.previous()(2);
    const AllocationResult nan_yaw = a.allocate({1.0, 0.5, 0.2}, kNaN);
    EXPECT_TRUE(nan_yaw.fell_back);
    EXPECT_TRUE(nan_yaw.z.allFinite());
    EXPECT_EQ(nan_yaw.z(2), yaw_before);
    EXPECT_EQ(a.fallback_count(), before + 3);
    // Recovery: the next finite command is solved normally.
    const AllocationResult next = a.allocate({1.0, 0.5, 0.2}, 0.1);
    EXPECT_FALSE(next.fell_back);
    EXPECT_TRUE(next.converged);
    EXPECT_EQ(a.solve_count(), 54);
  }
}

TEST(AttitudeAllocator, IterationLimitKeepsAFeasibleIterate) {
  AttitudeAllocatorParams p = params_for(AllocationMethod::fast);
  p.max_iterations = 1;
  AttitudeAllocator a(p, 0.05);  // wide box: one Newton step does not finish
  const Eigen::Vector4d before = a.previous();
  const AllocationResult r = a.allocate({4.0, -3.0, 2.0}, 0.5);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.fell_back);
  EXPECT_EQ(r.solver_code, 5);
  EXPECT_EQ(r.iterations, 1);
  expect_within_box(r.z, before, p, 0.05, "max_iterations = 1");
  const AllocationCost c{Eigen::Vector3d(4.0, -3.0, 2.0), 0.5, p.yaw_weight, p.nominal_mass, p.gravity};
  EXPECT_LT(r.cost, c.evaluate(before));  // still a descent step
}

TEST(AttitudeAllocator, CopiesAreIndependentAndOwnTheirOptimiser) {
  auto original = std::make_unique<AttitudeAllocator>(params_for(AllocationMethod::slsqp), 0.001);
  for (int k = 0; k < 20; ++k) original->allocate({1.0, 0.0, 0.0}, 0.0);
  AttitudeAllocator copy(*original);
  AttitudeAllocator assigned(params_for(AllocationMethod::slsqp), 0.01);
  assigned = *original;
  const AllocationResult from_original = original->allocate({0.5, 0.5, 0.0}, 0.0);
  original.reset();  // the copies' NLopt objective data must not point into it
  const AllocationResult from_copy = copy.allocate({0.5, 0.5, 0.0}, 0.0);
  const AllocationResult from_assigned = assigned.allocate({0.5, 0.5, 0.0}, 0.0);
  EXPECT_EQ(from_copy.z, from_original.z);
  EXPECT_EQ(from_assigned.z, from_original.z);
  EXPECT_EQ(copy.solve_count(), 21);
  AttitudeAllocator moved(std::move(copy));
  EXPECT_TRUE(moved.allocate({0.5, 0.5, 0.0}, 0.0).converged);
}

TEST(AttitudeAllocator, FastAndAnalyticalPathsAllocateNothing) {
#if !defined(QUADROBUST_COUNTS_ALLOCATIONS)
  GTEST_SKIP() << "counting mallocs needs glibc (interposition) or a sanitizer runtime (its allocator hook)";
#endif
#if defined(QUADROBUST_SANITIZER_OWNS_MALLOC)
  ASSERT_NE(g_sanitizer_hooks, 0) << "the sanitizer runtime refused the allocation hook";
#endif
  for (AllocationMethod m : kMethods) {
    AttitudeAllocator a(params_for(m), 0.001);
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    std::vector<Eigen::Vector3d> mu(1000);
    for (auto& v : mu) v = Eigen::Vector3d(u(rng), u(rng), u(rng));
    double sink = 0.0;
    g_allocations = 0;
    g_count_allocations = true;
    for (const auto& v : mu) sink += a.allocate(v, 0.2).z(3);
    g_count_allocations = false;
    const long count = g_allocations.load();
    std::cout << "[ figures  ] " << name(m) << ": " << count << " heap allocations in 1000 calls (" << sink
              << ")\n";
    if (m == AllocationMethod::slsqp) {
      EXPECT_GT(count, 0);  // NLopt mallocs its SLSQP work arrays in every optimize()
    } else {
      EXPECT_EQ(count, 0) << name(m);
    }
  }
}

TEST(AttitudeAllocatorParams, TiltAndThrustMustBeFreeAndHoverInsideTheBox) {
  auto with = [](auto change) {
    AttitudeAllocatorParams p;
    change(p);
    return p;
  };
  // phi, theta and U1 are how the position loop acts: none may be frozen ...
  EXPECT_INVALID(with([](auto& p) { p.rate_limit(0) = 0.0; }).validate(),
                 "AttitudeAllocatorParams.rate_limit[0] (0) must be > 0: with 0 phi can never leave");
  EXPECT_INVALID(with([](auto& p) { p.rate_limit(3) = 0.0; }).validate(), "AttitudeAllocatorParams.rate_limit[3] (0)");
  EXPECT_INVALID(with([](auto& p) { p.lower(1) = p.upper(1) = 0.0; }).validate(),
                 "AttitudeAllocatorParams.lower[1] (0) must be < upper[1] (0): theta must be free");
  // ... and the start z = [0, 0, psi, m g] must lie in the box (reset() refused it mid-run).
  EXPECT_INVALID(with([](auto& p) { p.lower(0) = 0.1; }).validate(), "AttitudeAllocatorParams.lower[0] (0.1) must be <= 0");
  EXPECT_INVALID(with([](auto& p) { p.upper(1) = -0.1; p.lower(1) = -0.5; }).validate(),
                 "AttitudeAllocatorParams.upper[1] (-0.1) must be >= 0");
  EXPECT_INVALID(with([](auto& p) { p.upper(3) = 10.0; }).validate(),
                 "AttitudeAllocatorParams.upper[3] (10) must be > nominal_mass gravity (11.27 N)");
  EXPECT_INVALID(with([](auto& p) { p.lower(3) = 12.0; }).validate(), "AttitudeAllocatorParams.lower[3] (12) must be < nominal_mass gravity");
  // Iterations and tolerance that make one control step unbounded or never converge.
  EXPECT_NO_THROW(with([](auto& p) { p.max_iterations = AttitudeAllocatorParams::kMaxIterations; }).validate());
  EXPECT_INVALID(with([](auto& p) { p.max_iterations = 2147483647; }).validate(),
                 "AttitudeAllocatorParams.max_iterations (2147483647) must be <= 10000");
  EXPECT_NO_THROW(with([](auto& p) { p.tolerance = 1e-14; }).validate());
  EXPECT_INVALID(with([](auto& p) { p.tolerance = 1e-300; }).validate(), "AttitudeAllocatorParams.tolerance (1e-300) must be >= 1e-14");
}

}  // namespace
}  // namespace quadrobust
