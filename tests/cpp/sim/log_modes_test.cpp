// What the log keeps (every step, every k-th step, or nothing) never changes the run or
// its metrics; the scenario refuses what the log could not hold; an interrupt stops the
// loop between steps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "expect_invalid.hpp"
#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/metrics.hpp"

namespace quadrobust {
namespace {

Scenario short_hover() {
  Scenario s = Scenario::hover();
  s.duration = 8.0;
  return s;
}

void expect_same_metrics(const RunMetrics& a, const RunMetrics& b) {
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(a.rms[i], b.rms[i]) << i;
    EXPECT_EQ(a.max[i], b.max[i]) << i;
  }
  // NaN (a tracking run) on both sides counts as equal
  EXPECT_TRUE(a.xy_hull_area == b.xy_hull_area || (std::isnan(a.xy_hull_area) && std::isnan(b.xy_hull_area)));
  EXPECT_TRUE(a.xy_ellipse_area == b.xy_ellipse_area ||
              (std::isnan(a.xy_ellipse_area) && std::isnan(b.xy_ellipse_area)));
  EXPECT_EQ(a.samples, b.samples);
}

TEST(LogModes, TheLoopsMetricsAreThoseOfItsFullLog) {
  for (Scenario s : {short_hover(), Scenario::helix()}) {
    s.duration = 8.0;
    const SimulationLog log = simulate(s);
    ASSERT_FALSE(log.diverged) << log.message;
    EXPECT_EQ(log.metrics.samples, 3000);  // t = 5.000 .. 7.999 s
    expect_same_metrics(run_metrics(log), compute_metrics(log, s.metrics_window_start));
    const bool hover = s.reference.kind == ReferenceKind::hover;
    EXPECT_EQ(std::isnan(log.metrics.xy_hull_area), !hover);
    if (hover) {
      EXPECT_GT(log.metrics.xy_hull_area, 0.0);
    }
  }
}

TEST(LogModes, DecimatedAndMetricsOnlyRunsFlyTheSameSteps) {
  const Scenario full = short_hover();
  const SimulationLog reference = simulate(full);
  ASSERT_FALSE(reference.diverged) << reference.message;
  for (int every : {1, 7, 10, 1000, 100000}) {
    Scenario s = full;
    s.log_every = every;
    const SimulationLog log = simulate(s);
    EXPECT_EQ(log.steps, reference.steps);
    EXPECT_EQ(log.rows(), (reference.steps + every - 1) / every) << every;
    EXPECT_EQ(log.rows(), s.log_rows());
    for (long r = 0; r < log.rows(); ++r) {
      ASSERT_EQ(log.time(r), reference.time(r * every));
      ASSERT_TRUE(log.position.row(r) == reference.position.row(r * every)) << r;
      ASSERT_TRUE(log.disturbance_estimate.row(r) == reference.disturbance_estimate.row(r * every));
      ASSERT_EQ(log.status(r), reference.status(r * every));
    }
    expect_same_metrics(log.metrics, reference.metrics);
    if (every > 1) EXPECT_INVALID(compute_metrics(log, 2.0), "full-rate");
  }
  Scenario metrics_only = full;
  metrics_only.log_series = false;
  const SimulationLog log = simulate(metrics_only);
  EXPECT_EQ(log.rows(), 0);
  EXPECT_EQ(log.steps, reference.steps);
  expect_same_metrics(log.metrics, reference.metrics);
  EXPECT_INVALID(compute_metrics(log, 5.0), "no series");
}

TEST(LogModes, DivergedDecimatedRunEndsAtItsLastLoggedStep) {
  Scenario s = short_hover();
  s.max_position_error = 1e-3;  // the gusts push it past this within the first second
  s.log_every = 10;
  const SimulationLog log = simulate(s);
  ASSERT_TRUE(log.diverged);
  EXPECT_EQ(log.rows(), (log.steps + 9) / 10);
  EXPECT_EQ(log.time(log.rows() - 1), static_cast<double>((log.rows() - 1) * 10) * s.dt);
  EXPECT_EQ(log.metrics.samples, 0);  // it diverged before the window
  EXPECT_INVALID(run_metrics(log), "no samples");
}

TEST(LogModes, ScenarioBoundsTheRunAndItsLog) {
  Scenario s = Scenario::hover();
  s.duration = 31160040665049.92;  // passed validate() and overflowed the log's size
  EXPECT_INVALID(s.validate(), "Scenario.duration");
  s.duration = 1e20;
  EXPECT_INVALID(s.validate(), "Scenario.duration");
  s = Scenario::hover();
  s.dt = 1e-300;
  EXPECT_INVALID(s.validate(), "Scenario.dt");
  s.dt = 0.5;
  EXPECT_INVALID(s.validate(), "Scenario.dt");
  s = Scenario::hover();
  for (int substeps : {0, 101, 1000000, std::numeric_limits<int>::max()}) {
    s.substeps = substeps;
    EXPECT_INVALID(s.validate(), "Scenario.substeps");
  }
  s = Scenario::hover();
  s.duration = 1e5;  // 1e8 rows: ~55 GiB of log
  EXPECT_INVALID(s.validate(), "Scenario.max_log_megabytes");
  s.log_every = 100;  // 1e6 rows fit
  EXPECT_NO_THROW(s.validate());
  s.log_every = 1;
  s.log_series = false;  // metrics only: no log at all
  EXPECT_NO_THROW(s.validate());
  EXPECT_EQ(s.log_rows(), 0);
  s = Scenario::hover();
  s.log_every = 0;
  EXPECT_INVALID(s.validate(), "Scenario.log_every");
  s.log_every = 1;
  s.metrics_window_start = -1.0;
  EXPECT_INVALID(s.validate(), "Scenario.metrics_window_start");
  s.metrics_window_start = NAN;
  EXPECT_INVALID(s.validate(), "Scenario.metrics_window_start");
  s.metrics_window_start = 5.0;
  s.max_log_megabytes = 1.0;  // 20 s of log is ~11 MiB
  EXPECT_INVALID(s.validate(), "MiB");
}

TEST(LogModes, SimulationLogRefusesASizeThatWouldOverflow) {
  SimulationLog log;
  EXPECT_INVALID(log.allocate(SimulationLog::max_rows() + 1), "overflow");
  EXPECT_INVALID(log.allocate(std::numeric_limits<long>::max()), "overflow");
  EXPECT_GT(SimulationLog::row_bytes(), 400u);
}

struct CountingPoll {
  int calls = 0;
  int stop_at = 2;
  static bool poll(void* self) {
    auto* p = static_cast<CountingPoll*>(self);
    return ++p->calls >= p->stop_at;
  }
};

TEST(LogModes, AnInterruptStopsTheLoopBetweenSteps) {
  Scenario s = Scenario::hover();  // 20 000 steps: the second poll comes at step 8192
  s.log_every = 3;
  CountingPoll counter;
  const SimulationLog log = simulate(s, InterruptPoll{&CountingPoll::poll, &counter});
  EXPECT_TRUE(log.interrupted);
  EXPECT_FALSE(log.diverged);
  EXPECT_EQ(counter.calls, 2);
  EXPECT_EQ(log.steps, 2 * kInterruptPollSteps);
  EXPECT_EQ(log.rows(), (log.steps + 2) / 3);
  EXPECT_NE(log.message.find("interrupted at t = 8.192 s"), std::string::npos) << log.message;
  // The steps it ran are those of an uninterrupted run.
  const SimulationLog full = simulate(s);
  EXPECT_TRUE(log.position == full.position.topRows(log.rows()));
}

}  // namespace
}  // namespace quadrobust
