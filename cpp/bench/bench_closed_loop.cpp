// Prints closed-loop steps per second of the scenario presets with each DOB
// variant, and of the chapter 6 preset (helix_af) with each allocation method and
// warm start of the optimisers (best of 5 runs of 20 simulated seconds each), one thread.
//
//   ./build/<dir>/bench_closed_loop

#include <algorithm>
#include <cstdio>

#include "quadrobust/sim/closed_loop.hpp"

namespace {

double best_steps_per_second(const quadrobust::Scenario& s, int repetitions = 5) {
  double best = 0.0;
  for (int r = 0; r < repetitions; ++r) {
    const quadrobust::SimulationLog log = quadrobust::simulate(s);
    best = std::max(best, static_cast<double>(log.steps) / log.wall_seconds);
  }
  return best;
}

}  // namespace

int main() {
  using namespace quadrobust;
  std::printf("quadrobust closed-loop benchmark (20 s at 1 kHz, best of 5, one thread)\n");
  for (const char* preset : {"hover", "helix"}) {
    const Scenario base = std::string(preset) == "hover" ? Scenario::hover() : Scenario::helix();
    struct Variant {
      const char* name;
      DobMode mode;
      QFilterKind kind;
      int n;
    };
    const Variant variants[] = {{"no DOB", DobMode::none, QFilterKind::thesis, 0},
                                {"classical DOB", DobMode::observer, QFilterKind::thesis, 0},
                                {"thesis N = 5", DobMode::observer, QFilterKind::thesis, 5},
                                {"oracle", DobMode::oracle, QFilterKind::thesis, 0}};
    for (const Variant& v : variants) {
      Scenario s = base;
      for (DobSettings* d : {&s.position_dob, &s.attitude_dob}) {
        d->mode = v.mode;
        d->q.kind = v.kind;
        d->q.n_bandpass = v.n;
      }
      std::printf("  %-5s %-14s %10.0f steps/s\n", preset, v.name, best_steps_per_second(s));
    }
  }
  const Scenario chapter6 = Scenario::helix_af();
  struct Stack {
    const char* name;
    AllocationMethod method;
    AllocationStart start;
  };
  // The optimisers with the default start (z_prev or the closed form, whichever has the
  // lower cost) and with the thesis's warm start at z_prev alone.
  constexpr AllocationStart kDefault = AllocationStart::previous_or_closed_form;
  constexpr AllocationStart kPrevious = AllocationStart::previous;
  const Stack stacks[] = {{"analytical", AllocationMethod::analytical, kDefault},
                          {"slsqp", AllocationMethod::slsqp, kDefault},
                          {"fast", AllocationMethod::fast, kDefault},
                          {"slsqp, start previous", AllocationMethod::slsqp, kPrevious},
                          {"fast, start previous", AllocationMethod::fast, kPrevious}};
  for (const Stack& st : stacks) {
    Scenario s = chapter6;
    s.allocation.method = st.method;
    s.allocation.warm_start = st.start;
    std::printf("  helix_af %-22s %10.0f steps/s\n", st.name, best_steps_per_second(s));
  }
  return 0;
}
