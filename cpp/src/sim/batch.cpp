#include "quadrobust/sim/batch.hpp"

#include <stdexcept>

namespace quadrobust {

namespace {

std::string indexed(std::size_t index, const char* what) {
  return "scenarios[" + std::to_string(index) + "]: " + what;
}

BatchRunStatus status_of(const SimulationLog& log) {
  if (log.interrupted) return BatchRunStatus::interrupted;
  if (log.diverged) return BatchRunStatus::diverged;
  return BatchRunStatus::completed;
}

}  // namespace

std::vector<BatchRunResult> simulate_batch(const std::vector<Scenario>& scenarios,
                                           const InterruptPoll& interrupt) {
  std::vector<BatchRunResult> results(scenarios.size());
  // One scenario reused for every run: assigning into it keeps the capacity of its
  // vectors (reference samples, harmonic series), so a batch copies but rarely allocates.
  Scenario flown;
  long steps_since_poll = 0;
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    // Runs shorter than the loop's poll interval never poll inside; poll between them.
    if (interrupt.poll != nullptr && steps_since_poll >= kInterruptPollSteps) {
      steps_since_poll = 0;
      if (interrupt.poll(interrupt.context)) break;  // this run and the rest: not_run
    }
    BatchRunResult& out = results[i];
    flown = scenarios[i];
    flown.log_series = false;  // metrics only: the log keeps no rows
    SimulationLog log;
    try {
      ClosedLoop loop(flown, interrupt);  // validates (std::invalid_argument naming the field)
      loop.run();
      log = loop.release_log();
    } catch (const std::invalid_argument& error) {
      out.status = BatchRunStatus::invalid;
      out.message = indexed(i, error.what());
      continue;
    }
    out.status = status_of(log);
    out.metrics = log.metrics;
    out.message = std::move(log.message);
    out.divergence_time = log.divergence_time;
    out.steps = log.steps;
    out.wall_seconds = log.wall_seconds;
    out.allocation_fallbacks = log.allocation_fallbacks;
    out.hover_reference = log.hover_reference;
    if (out.status == BatchRunStatus::interrupted) break;
    steps_since_poll += log.steps;
  }
  return results;
}

void validate_batch(const std::vector<Scenario>& scenarios) {
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    try {
      scenarios[i].validate();
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument(indexed(i, error.what()));
    }
  }
}

std::string_view to_string(BatchRunStatus status) {
  switch (status) {
    case BatchRunStatus::completed: return "completed";
    case BatchRunStatus::diverged: return "diverged";
    case BatchRunStatus::interrupted: return "interrupted";
    case BatchRunStatus::invalid: return "invalid";
    case BatchRunStatus::not_run: return "not_run";
  }
  return "unknown";
}

}  // namespace quadrobust
