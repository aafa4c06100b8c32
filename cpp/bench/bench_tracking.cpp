// Prints the cost of position-DOB frequency tracking (issue 14) per control step:
// simulate() steps/s on hover_drifting with a notch N = 5 position DOB fixed at 12 rad/s
// against the same Q with 'signal' tracking, and on hover_rotor_locked with 'rotor_speed'
// tracking, in the same process, interleaved, best of several repetitions (one thread,
// metrics only: log_series off, so the log's writes do not dominate), plus the retunes
// each tracking run made (the threshold keeps most steps free of one).
//
//   ./build/<dir>/bench_tracking [repetitions]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/scenario.hpp"

namespace {

using namespace quadrobust;
using Clock = std::chrono::steady_clock;

Scenario notch_run(bool rotor_locked, TrackingMode mode) {
  Scenario s = rotor_locked ? Scenario::hover_rotor_locked() : Scenario::hover_drifting();
  s.position_dob.q.kind = QFilterKind::notch;
  s.position_dob.q.n_bandpass = 5;
  s.position_dob.q.bandwidth = 20.0;
  s.position_dob.q.fundamental = 12.0;
  s.position_dob.q.lower_corner_floor = 0.0;
  s.position_dob.tracking = mode;
  s.position_dob.signal_tracking.n_harmonics = 3;
  s.position_dob.signal_tracking.min_frequency = 11.0;
  s.position_dob.signal_tracking.max_frequency = 22.0;
  s.position_dob.signal_tracking.initial_frequency = 12.0;
  s.position_dob.rotor_speed_tracking.ratio = 0.05;
  s.position_dob.rotor_speed_tracking.min_frequency = 11.0;
  s.position_dob.rotor_speed_tracking.max_frequency = 22.0;
  s.log_series = false;
  return s;
}

struct Timing {
  double best_seconds = 1e300;
  long steps = 0;
  long retunes = 0;
};

void time_once(const Scenario& s, Timing& t) {
  ClosedLoop loop(s);
  const auto start = Clock::now();
  loop.run();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  t.best_seconds = std::min(t.best_seconds, seconds);
  t.steps = loop.steps();
  t.retunes = loop.position_dob_retunes();
}

}  // namespace

int main(int argc, char** argv) {
  const int repetitions = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  struct Case {
    const char* name;
    Scenario scenario;
    Timing timing;
  } cases[] = {
      {"hover_drifting, notch N=5 fixed", notch_run(false, TrackingMode::none), {}},
      {"hover_drifting, notch N=5 + signal tracking", notch_run(false, TrackingMode::signal), {}},
      {"hover_rotor_locked, notch N=5 fixed", notch_run(true, TrackingMode::none), {}},
      {"hover_rotor_locked, notch N=5 + rotor_speed tracking", notch_run(true, TrackingMode::rotor_speed), {}},
  };
  for (int r = 0; r < repetitions; ++r) {
    for (Case& c : cases) time_once(c.scenario, c.timing);  // interleaved: same machine load
  }
  std::printf("position-DOB frequency tracking, best of %d runs of 20 s at 1 kHz (one thread)\n", repetitions);
  for (int i = 0; i < 4; ++i) {
    const Case& c = cases[i];
    const double per_step = c.timing.best_seconds / static_cast<double>(c.timing.steps);
    std::printf("  %-55s %9.0f steps/s  %6.3f us/step  retunes %ld\n", c.name, 1.0 / per_step, 1e6 * per_step,
                c.timing.retunes);
    if (i % 2 == 1) {
      const double base = cases[i - 1].timing.best_seconds / static_cast<double>(cases[i - 1].timing.steps);
      std::printf("  %-55s %+9.3f us/step (%+.1f %%)\n", "  extra cost of tracking", 1e6 * (per_step - base),
                  100.0 * (per_step / base - 1.0));
    }
  }
  return 0;
}
