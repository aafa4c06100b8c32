// Prints the cost of one attitude allocation (thesis ch. 5) in microseconds per call
// for the three methods over two command sequences at dt = 1 ms. The two optimisers
// run with each warm start (AttitudeAllocatorParams::warm_start): "previous" (z_prev,
// the thesis's warm start: every call iterates) and "closed form" (the better of z_prev
// and the bounded analytical solution, the default: an interior optimum is then
// certified by the exact-fit stop without an iteration). The speedup column compares
// with SLSQP at the same start.
//   "helix": mu = the helix reference's feedforward acceleration (sim/reference_trajectory.hpp,
//            default helix: r = 2 m, w = 0.5 rad/s) + coloured noise (white noise of
//            0.5 m/s^2 per axis through two first-order low-passes of 50 ms: what a
//            position loop acting on filtered estimates asks), yaw reference 3.5 deg.
//            The command then moves by ~0.01 m/s^2 per step, inside the rate bounds
//            (3 mrad of tilt per step is 0.03 m/s^2), so most calls have no active bound;
//   "aggressive": the helix plus 3 m/s^2 white noise per sample plus a 1 Hz, 8 m/s^2
//            horizontal sweep: every call is rate-bounded, often tilt-bounded.
// Each figure is the best of several repetitions of the whole sequence (the least
// disturbed by the rest of the machine). Also printed: mean iterations, the share of
// calls with an active bound, fallbacks, and the largest |z - z_slsqp| over the calls
// where both optimisers converged (each method runs its own warm-started sequence,
// so this also shows that the sequences stay together).
//
//   ./build/<dir>/bench_allocation            (built when QUADROBUST_BUILD_BENCHMARKS=ON)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "quadrobust/control/attitude_allocator.hpp"
#include "quadrobust/sim/reference_trajectory.hpp"

namespace {

using namespace quadrobust;

struct Run {
  double us_per_call = 1e300;
  double mean_iterations = 0.0;
  double bound_share = 0.0;
  long fallbacks = 0;
  long converged = 0;
  std::vector<Eigen::Vector4d> z;
  std::vector<char> ok;
};

double checksum = 0.0;

Run run(AllocationMethod method, AllocationStart start, const std::vector<Eigen::Vector3d>& mu, double yaw,
        double dt, int repetitions) {
  AttitudeAllocatorParams p;
  p.method = method;
  p.warm_start = start;
  Run out;
  out.z.resize(mu.size());
  out.ok.resize(mu.size());
  for (int rep = 0; rep < repetitions; ++rep) {
    AttitudeAllocator a(p, dt);
    long iterations = 0, bound = 0, converged = 0;
    double sum = 0.0;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t k = 0; k < mu.size(); ++k) {
      const AllocationResult r = a.allocate(mu[k], yaw);
      iterations += r.iterations;
      bound += r.bound_active;
      converged += r.converged;
      sum += r.z(0) + r.z(3);
      if (rep == 0) {
        out.z[k] = r.z;
        out.ok[k] = r.converged;
      }
    }
    const auto t1 = std::chrono::steady_clock::now();
    checksum += sum;
    out.us_per_call = std::min(out.us_per_call,
                               std::chrono::duration<double, std::micro>(t1 - t0).count() / mu.size());
    out.mean_iterations = static_cast<double>(iterations) / mu.size();
    out.bound_share = static_cast<double>(bound) / mu.size();
    out.fallbacks = a.fallback_count();
    out.converged = converged;
  }
  return out;
}

void table(const char* name, const std::vector<Eigen::Vector3d>& mu, double yaw, double dt) {
  constexpr AllocationStart kPrevious = AllocationStart::previous;
  constexpr AllocationStart kClosedForm = AllocationStart::previous_or_closed_form;
  const Run analytical = run(AllocationMethod::analytical, kClosedForm, mu, yaw, dt, 9);
  const Run slsqp_previous = run(AllocationMethod::slsqp, kPrevious, mu, yaw, dt, 3);
  const Run fast_previous = run(AllocationMethod::fast, kPrevious, mu, yaw, dt, 9);
  const Run slsqp = run(AllocationMethod::slsqp, kClosedForm, mu, yaw, dt, 5);
  const Run fast = run(AllocationMethod::fast, kClosedForm, mu, yaw, dt, 9);
  auto max_diff = [&](const Run& r, const Run& reference) {
    double d = 0.0;
    for (std::size_t k = 0; k < mu.size(); ++k) {
      if (r.ok[k] && reference.ok[k]) d = std::max(d, (r.z[k] - reference.z[k]).cwiseAbs().maxCoeff());
    }
    return d;
  };
  std::printf("\n%s: %zu commands, dt = %g s\n", name, mu.size(), dt);
  std::printf("  %-11s %-12s %9s %9s %10s %10s %10s %14s\n", "method", "start", "us/call", "speedup", "mean iter",
              "bound [%]", "fallbacks", "max|z-z_sqp|");
  auto row = [&](const char* m, const char* start, const Run& r, const Run* reference) {
    std::printf("  %-11s %-12s %9.3f ", m, start, r.us_per_call);
    if (reference) {
      std::printf("%9.1f ", reference->us_per_call / r.us_per_call);
    } else {
      std::printf("%9s ", "-");
    }
    std::printf("%10.2f %10.1f %10ld ", r.mean_iterations, 100.0 * r.bound_share, r.fallbacks);
    if (reference && reference != &r) {
      std::printf("%14.2e\n", max_diff(r, *reference));
    } else {
      std::printf("%14s\n", "-");
    }
  };
  row("analytical", "-", analytical, nullptr);
  row("slsqp", "previous", slsqp_previous, &slsqp_previous);
  row("fast", "previous", fast_previous, &slsqp_previous);
  row("slsqp", "closed form", slsqp, &slsqp);
  row("fast", "closed form", fast, &slsqp);
  std::printf("  converged: slsqp %ld / %ld, fast %ld / %ld of %zu (previous / closed form)\n",
              slsqp_previous.converged, slsqp.converged, fast_previous.converged, fast.converged, mu.size());
  std::printf("  max|z - z_sqp| across the starts: slsqp %.2e, fast %.2e\n", max_diff(slsqp, slsqp_previous),
              max_diff(fast, fast_previous));
}

}  // namespace

int main() {
  const double dt = 1e-3;
  const long n = 20000;  // 20 s
  const double yaw = 3.5 * 3.14159265358979323846 / 180.0;
  ReferenceParams helix;
  helix.kind = ReferenceKind::helix;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);

  std::vector<Eigen::Vector3d> calm(n), aggressive(n);
  const double pole = std::exp(-dt / 0.05);
  Eigen::Vector3d stage1 = Eigen::Vector3d::Zero(), stage2 = Eigen::Vector3d::Zero();
  for (long k = 0; k < n; ++k) {
    const double t = k * dt;
    const Eigen::Vector3d a = evaluate_reference(helix, t).acceleration;
    const Eigen::Vector3d noise(normal(rng), normal(rng), normal(rng));
    stage1 = pole * stage1 + std::sqrt(1.0 - pole * pole) * 0.5 * noise;  // stationary std 0.5
    stage2 = pole * stage2 + (1.0 - pole) * stage1;
    calm[k] = a + stage2;
    const double w = 2.0 * 3.14159265358979323846 * 1.0;
    aggressive[k] = a + 3.0 * noise + Eigen::Vector3d(8.0 * std::sin(w * t), 8.0 * std::cos(w * t), 0.0);
  }
  std::printf("bench_allocation: attitude allocation (thesis ch. 5), best of several repetitions\n");
  table("helix + coloured noise (0.5 m/s^2, 2 x 50 ms low-pass)", calm, yaw, dt);
  table("aggressive: helix + 3 m/s^2 noise + 8 m/s^2 1 Hz sweep", aggressive, yaw, dt);
  std::printf("\n(checksum %.6g)\n", checksum);
  return 0;
}
