#pragma once
// Many closed-loop runs in one call, metrics only: what a Monte Carlo campaign or a
// sweep hands a worker. Each scenario is flown as simulate() flies it (the same
// ClosedLoop, the same step body, so the same metrics bit for bit), but with
// log_series forced off: no series are allocated or written, and the memory of a batch
// is a few hundred bytes per run whatever the durations. The runs are serial inside one
// call; parallelism comes from the caller running several batches at once (threads,
// processes, a Dask cluster), each an independent pure function of its scenarios.
//
// A scenario that does not validate does not stop the batch: its result says so
// (status invalid) with its index and the validation message naming the field;
// validate_batch() refuses the whole batch up front instead, for callers that want an
// error before any run.

#include <string>
#include <string_view>
#include <vector>

#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/run_metrics.hpp"
#include "quadrobust/sim/scenario.hpp"

namespace quadrobust {

/// How one run of a batch ended.
enum class BatchRunStatus {
  completed,    ///< ran to its last step
  diverged,     ///< stopped by the divergence check (message says when and why)
  interrupted,  ///< stopped by the interrupt poll (Ctrl-C) during this run
  invalid,      ///< not flown: the scenario did not validate (message names the field)
  not_run,      ///< not flown: the batch was interrupted before this run
};

/// What a batch keeps of one run: the SimulationLog without its series.
struct BatchRunResult {
  BatchRunStatus status = BatchRunStatus::not_run;
  /// Over the scenario's metrics window (Scenario.metrics_window_start), every step flown;
  /// samples = 0 when no step fell in the window (an early divergence, invalid, not run).
  RunMetrics metrics{};
  /// SimulationLog::message: "ok", why the run stopped, or for an invalid scenario
  /// "scenarios[i]: <validation message>"; empty for a run not flown.
  std::string message;
  double divergence_time = 0.0;   ///< [s] when it diverged (status diverged)
  long steps = 0;                 ///< control steps completed
  double wall_seconds = 0.0;      ///< the run's construction and stepping (SimulationLog::wall_seconds)
  long allocation_fallbacks = 0;  ///< steps on which the attitude optimiser fell back
  bool hover_reference = true;    ///< the reference was a hover point (X-Y areas defined)
};

/// Flies every scenario in order, metrics only (log_series off; every other field as
/// given, so the metrics equal simulate(scenario)'s bit for bit). One result per
/// scenario, in order. An invalid scenario gets status invalid and the next one runs.
/// `interrupt` is polled inside each run as simulate() polls it and between runs once
/// at least kInterruptPollSteps steps have passed since the last poll (a batch of short
/// runs stays interruptible); after an interrupt the remaining runs are not_run.
std::vector<BatchRunResult> simulate_batch(const std::vector<Scenario>& scenarios,
                                           const InterruptPoll& interrupt = {});

/// Validates every scenario; throws std::invalid_argument "scenarios[i]: <message>" for
/// the first that fails (a batch refused before any run).
void validate_batch(const std::vector<Scenario>& scenarios);

/// "completed", "diverged", "interrupted", "invalid" or "not_run".
std::string_view to_string(BatchRunStatus status);

}  // namespace quadrobust
