// What a run costs besides its steps (issue 16): hover runs of 1 s and 0.5 s flown
//   - bare:   simulate(scenario) one after another (log_series off: metrics only),
//   - batch:  simulate_batch(scenarios) on the same scenarios,
//   - steps:  the stepping alone (ClosedLoop built beforehand, then run()),
// for each DOB variant of the preset that builds Q filters (classical, thesis N = 5) and
// the oracle. Printed per run: the median over rounds of the three, the batch's overhead
// over bare simulate() and, for both, what is spent outside the stepping (construction,
// validation, copies, bookkeeping) as a share of the run. One thread; rounds interleaved so
// the three see the same machine state.
//
//   ./build/<dir>/bench_batch [runs per round (default 200)] [rounds (default 9)]

#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "quadrobust/sim/batch.hpp"
#include "quadrobust/sim/closed_loop.hpp"

namespace {

using namespace quadrobust;
/// CPU time of this thread [s]: on a machine shared with other jobs, wall time measures
/// the others too.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double seconds_since(double start) { return cpu_seconds() - start; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

std::vector<Scenario> hover_runs(double duration, DobMode mode, int n_bandpass, int runs) {
  std::vector<Scenario> out;
  for (int i = 0; i < runs; ++i) {
    Scenario s = Scenario::hover();
    s.duration = duration;
    s.metrics_window_start = 0.25 * duration;
    s.log_series = false;
    s.seed = static_cast<std::uint64_t>(1000 + i);  // each run its own noise, as in a campaign
    for (DobSettings* d : {&s.position_dob, &s.attitude_dob}) {
      d->mode = mode;
      d->q.kind = QFilterKind::thesis;
      d->q.n_bandpass = n_bandpass;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 200;
  const int rounds = argc > 2 ? std::max(1, std::atoi(argv[2])) : 9;
  std::printf("quadrobust batch overhead: %d hover runs per round, median of %d rounds, one thread, thread CPU time\n", runs,
              rounds);
  std::printf("  per run [us]: bare = simulate() each, batch = simulate_batch(all), steps = run() of a built loop\n");
  std::printf("  %-9s %-15s %9s %9s %9s %10s %12s %12s\n", "duration", "variant", "bare", "batch", "steps",
              "batch/bare", "bare-steps", "batch-steps");
  struct Variant {
    const char* name;
    DobMode mode;
    int n;
  };
  const Variant variants[] = {{"classical", DobMode::observer, 0},
                              {"thesis N = 5", DobMode::observer, 5},
                              {"oracle", DobMode::oracle, 0}};
  double checksum = 0.0;  // keeps the runs from being optimised away
  for (double duration : {1.0, 0.5}) {
    for (const Variant& v : variants) {
      const std::vector<Scenario> scenarios = hover_runs(duration, v.mode, v.n, runs);
      std::vector<double> bare, batch, steps;
      for (int r = 0; r < rounds; ++r) {
        double start = cpu_seconds();
        for (const Scenario& s : scenarios) checksum += simulate(s).metrics.rms[0];
        bare.push_back(seconds_since(start) / runs);

        start = cpu_seconds();
        for (const BatchRunResult& b : simulate_batch(scenarios)) checksum += b.metrics.rms[0];
        batch.push_back(seconds_since(start) / runs);

        // The loops built first (outside the clock), then only their stepping timed.
        std::vector<std::unique_ptr<ClosedLoop>> loops;
        loops.reserve(scenarios.size());
        for (const Scenario& s : scenarios) loops.push_back(std::make_unique<ClosedLoop>(s));
        start = cpu_seconds();
        for (auto& loop : loops) loop->run();
        steps.push_back(seconds_since(start) / runs);
        for (auto& loop : loops) checksum += loop->release_log().metrics.rms[0];
      }
      const double b = median(bare), t = median(batch), s = median(steps);
      std::printf("  %6.1f s  %-15s %9.1f %9.1f %9.1f %9.3fx %7.1f (%4.1f%%) %7.1f (%4.1f%%)\n", duration, v.name,
                  1e6 * b, 1e6 * t, 1e6 * s, t / b, 1e6 * (b - s), 100.0 * (b - s) / b, 1e6 * (t - s),
                  100.0 * (t - s) / t);
    }
  }
  std::printf("  (checksum %.6g)\n", checksum);
  return 0;
}
