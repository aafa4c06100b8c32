// Prints (1) the cost of one QFilter::retune next to one update() for N = 1, 5, 20
// (goal of issue 14: < 1 us for N = 5), (2) the output jump at a retune over random
// fundamental sequences, and (3) the design cache of issue 16: construction time of
// the hover preset's DOB filters and of a 1-step hover simulate(), cold (cache off)
// against cached. One thread; best (retune, update) or median (construction) of
// several repetitions.
//
//   ./build/<dir>/bench_retune

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "quadrobust/filters/q_filter.hpp"
#include "quadrobust/observers/acceleration_dob.hpp"
#include "quadrobust/observers/velocity_dob.hpp"
#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/scenario.hpp"

namespace {

using namespace quadrobust;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

volatile double g_sink = 0.0;  // keeps the measured work alive

QFilterParams bank(QFilterKind kind, int n) {
  QFilterParams p;
  p.kind = kind;
  p.cutoff = 10.0;
  p.fundamental = 15.0;
  p.n_bandpass = n;
  p.bandwidth = 20.0;
  return p;
}

// ns per retune along a slowly drifting w0 (+-10 %), best of 5.
double retune_ns(const QFilterParams& p, bool derivative) {
  QFilter f(p, 1e-3, derivative);
  constexpr int kCalls = 20000;
  std::vector<double> w0(kCalls);
  for (int k = 0; k < kCalls; ++k) w0[k] = p.fundamental * (1.0 + 0.1 * std::sin(0.01 * k));
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    const Clock::time_point start = Clock::now();
    for (int k = 0; k < kCalls; ++k) f.retune(w0[k]);
    best = std::min(best, seconds_since(start) / kCalls);
    g_sink = g_sink + f.update(1.0);
  }
  return best * 1e9;
}

double update_ns(const QFilterParams& p, bool derivative) {
  QFilter f(p, 1e-3, derivative);
  constexpr int kCalls = 200000;
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    double sum = 0.0;
    const Clock::time_point start = Clock::now();
    for (int k = 0; k < kCalls; ++k) sum += f.update(0.001 * (k & 1023));
    best = std::min(best, seconds_since(start) / kCalls);
    g_sink = g_sink + sum;
  }
  return best * 1e9;
}

// Output jump J = |y_retuned - y_kept| on the first step after a retune, same input
// (q_filter.hpp). Over 2000 retunes to w0 in [0.8, 1.25] x nominal with a random-walk
// plus harmonic input: the worst J / |u_n - u_{n-1}| (s Q: J dt / |u_n - u_{n-1}|) for a
// random step, and the worst J for a held input relative to max(1, |y|).
void jump_figures(const QFilterParams& p, bool derivative, double& worst_step_ratio, double& worst_held) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> factor(0.8, 1.25);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double dt = 1e-3;
  QFilter f(p, dt, derivative);
  double u = 0.0;
  long t = 0;
  worst_step_ratio = 0.0;
  worst_held = 0.0;
  for (int r = 0; r < 2000; ++r) {
    const int steps = 1 + static_cast<int>(rng() % 50);
    double last = 0.0;
    for (int n = 0; n < steps; ++n, ++t) {
      u += 0.05 * noise(rng);
      last = u + 0.3 * std::sin(f.params().fundamental * dt * static_cast<double>(t));
      f.update(last);
    }
    const double w0 = p.fundamental * factor(rng);
    for (double step : {0.0, 0.5 * noise(rng)}) {
      QFilter kept = f;
      QFilter moved = f;
      moved.retune(w0);
      const double y_kept = kept.update(last + step);
      const double jump = std::abs(moved.update(last + step) - y_kept);
      if (step == 0.0) {
        worst_held = std::max(worst_held, jump / std::max(1.0, std::abs(y_kept)));
      } else {
        worst_step_ratio = std::max(worst_step_ratio, jump / (derivative ? std::abs(step) / dt : std::abs(step)));
      }
    }
    f.retune(w0);
  }
}

// Median seconds of `work` over `reps` calls.
template <typename Work>
double median_seconds(int reps, Work work) {
  std::vector<double> t(reps);
  for (int r = 0; r < reps; ++r) {
    const Clock::time_point start = Clock::now();
    work();
    t[r] = seconds_since(start);
  }
  std::nth_element(t.begin(), t.begin() + reps / 2, t.end());
  return t[reps / 2];
}

}  // namespace

int main() {
  std::printf("QFilter::retune (w0 drifting +-10 %% about 15 rad/s, 2 sigma = 20, dt = 1 ms; best of 5)\n");
  std::printf("  %-7s %4s %-4s %6s %12s %12s %8s\n", "kind", "N", "", "order", "retune [ns]", "update [ns]",
              "ratio");
  for (QFilterKind kind : {QFilterKind::thesis, QFilterKind::notch}) {
    for (int n : {1, 5, 20}) {
      for (bool derivative : {false, true}) {
        const QFilterParams p = bank(kind, n);
        const double r = retune_ns(p, derivative);
        const double u = update_ns(p, derivative);
        std::printf("  %-7s %4d %-4s %6d %12.1f %12.1f %8.1f\n", std::string(to_string(kind)).c_str(), n,
                    derivative ? "s Q" : "Q", QFilter(p, 1e-3, derivative).order(), r, u, r / u);
      }
    }
  }

  std::printf("\nOutput jump at a retune (2000 retunes to w0 in [0.8, 1.25] x 15 rad/s, random-walk + harmonic input)\n");
  std::printf("  J = |y_retuned - y_without_retune| at the first step; goal J <= |du| (s Q: |du| / dt)\n");
  std::printf("  %-7s %4s %-4s %22s %22s\n", "kind", "N", "", "max J/|du| (sQ: J dt/|du|)", "max J held / max(1,|y|)");
  for (QFilterKind kind : {QFilterKind::thesis, QFilterKind::notch}) {
    for (int n : {1, 5, 20}) {
      for (bool derivative : {false, true}) {
        double ratio = 0.0, held = 0.0;
        jump_figures(bank(kind, n), derivative, ratio, held);
        std::printf("  %-7s %4d %-4s %22.3e %22.3e\n", std::string(to_string(kind)).c_str(), n,
                    derivative ? "s Q" : "Q", ratio, held);
      }
    }
  }

  // ---- design cache (issue 16)
  const Scenario hover = Scenario::hover();
  const double dt = hover.dt;
  const auto build_dobs = [&] {
    // What a hover run builds: the scenario's validation of both Q designs, the
    // position DOB (3 Q) and the attitude DOB (3 s Q + 3 Q).
    QFilter check_position(hover.position_dob.q, dt);
    QFilter check_attitude(hover.attitude_dob.q, dt);
    AccelerationDob position(hover.position_dob.q, dt);
    VelocityDob attitude(hover.attitude_dob.q, hover.nominal.inertia(), dt);
    g_sink = g_sink + check_position.update(1.0) + check_attitude.update(1.0) + position.update(
        Eigen::Vector3d::Ones(), Eigen::Vector3d::Zero())(0) +
        attitude.update(Eigen::Vector3d::Ones(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero())(0);
  };
  Scenario one_step = hover;
  one_step.duration = one_step.dt;
  const auto run_one_step = [&] {
    const SimulationLog log = simulate(one_step);
    g_sink = g_sink + static_cast<double>(log.steps);
  };
  constexpr int kReps = 201;
  QFilterDesignCache::set_enabled(false);
  const double dobs_cold = median_seconds(kReps, build_dobs);
  const double run_cold = median_seconds(kReps, run_one_step);
  QFilterDesignCache::set_enabled(true);
  QFilterDesignCache::clear();
  build_dobs();  // fill the cache
  const double dobs_cached = median_seconds(kReps, build_dobs);
  const double run_cached = median_seconds(kReps, run_one_step);
  const QFilterCacheStats stats = QFilterDesignCache::stats();
  std::printf("\nDesign cache (hover preset, thesis N = 5 position and attitude Q; median of %d)\n", kReps);
  std::printf("  %-44s %12s %12s %8s\n", "", "cold [us]", "cached [us]", "speed-up");
  std::printf("  %-44s %12.1f %12.1f %8.1f\n", "hover DOB filters (2 checks + 3 Q + 3 sQ + 3 Q)", dobs_cold * 1e6,
              dobs_cached * 1e6, dobs_cold / dobs_cached);
  std::printf("  %-44s %12.1f %12.1f %8.1f\n", "simulate(), 1-step hover", run_cold * 1e6, run_cached * 1e6,
              run_cold / run_cached);
  std::printf("  cache after the runs: %zu entries, %zu states, %zu hits, %zu misses\n", stats.entries, stats.states,
              stats.hits, stats.misses);
  return 0;
}
