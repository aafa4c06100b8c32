// Frequency tracking of the position DOB (issue 14, closed_loop.hpp "Frequency
// tracking"): stepping with either estimator allocates nothing, the Q is retuned only
// when the estimate moved by more than the threshold, the tracked Q follows a trusted
// estimate, and without tracking nothing of it runs.
#include <gtest/gtest.h>

#include <cmath>

#define QUADROBUST_ALLOCATION_COUNT_ONLY  // the hook is in reference_trajectory_test.cpp
#include "counting_allocator.hpp"
#include "quadrobust/sim/closed_loop.hpp"

namespace quadrobust {
namespace {

/// hover_drifting() (or rotor-locked) with the position DOB a notch N = 5, 2 sigma = 20
/// rad/s at 12 rad/s, tracking over [11, 22] rad/s.
Scenario tracked(TrackingMode mode, bool rotor_locked = false) {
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
  return s;
}

TEST(Tracking, SteppingWithSignalTrackingAllocatesNothing) {
  Scenario s = tracked(TrackingMode::signal);
  s.duration = 4.0;  // through the lock (after ~1.2 s) and retunes
  ClosedLoop loop(s);
  const long before = testing::allocation_count();
  loop.run();
  EXPECT_EQ(testing::allocation_count(), before);
  EXPECT_GT(loop.position_dob_retunes(), 0);  // the retune path ran
}

TEST(Tracking, SteppingWithRotorSpeedTrackingAllocatesNothing) {
  Scenario s = tracked(TrackingMode::rotor_speed, true);
  s.duration = 2.0;
  ClosedLoop loop(s);
  const long before = testing::allocation_count();
  loop.run();
  EXPECT_EQ(testing::allocation_count(), before);
  EXPECT_GT(loop.position_dob_retunes(), 0);
}

TEST(Tracking, RetunesOnlyWhenTheEstimateMovedByTheThreshold) {
  // Signal tracking on the 12 -> 20 rad/s ramp: with threshold 0.05 rad/s the 8 rad/s of
  // drift need at least 8 / (0.05 + the estimate's step per sample) retunes and, without
  // the threshold, the estimate moves every step. Checked step by step: after every step
  // the tuned frequency is within the threshold of the last trusted estimate.
  Scenario s = tracked(TrackingMode::signal);
  s.duration = 10.0;
  ClosedLoop loop(s);
  long trusted_steps = 0;
  double last_trusted = NAN;
  while (!loop.done()) {
    const long before = loop.position_dob_retunes();
    loop.step(1);
    if (loop.tracking_locked()) {
      ++trusted_steps;
      last_trusted = loop.fundamental_estimate();
      EXPECT_LE(std::abs(loop.tuned_fundamental() - last_trusted), s.position_dob.retune_threshold);
      if (loop.position_dob_retunes() > before) EXPECT_EQ(loop.tuned_fundamental(), last_trusted);
    } else {
      EXPECT_EQ(loop.position_dob_retunes(), before);  // never retuned to an untrusted estimate
    }
  }
  ASSERT_GT(trusted_steps, loop.steps() / 2);
  EXPECT_GT(loop.position_dob_retunes(), 10);
  EXPECT_LT(loop.position_dob_retunes(), trusted_steps / 5);  // the threshold skips most steps
  EXPECT_EQ(loop.position_dob_filter_fundamental(), loop.tuned_fundamental());
}

TEST(Tracking, NoneRunsNoTracking) {
  Scenario s = tracked(TrackingMode::none);
  s.duration = 1.0;
  ClosedLoop loop(s);
  loop.run();
  EXPECT_EQ(loop.position_dob_retunes(), 0);
  EXPECT_TRUE(std::isnan(loop.fundamental_estimate()));
  EXPECT_FALSE(loop.tracking_locked());
  const SimulationLog log = loop.release_log();
  for (long i = 0; i < log.rows(); ++i) {
    ASSERT_TRUE(std::isnan(log.fundamental_estimate(i)));
    ASSERT_EQ(log.status(i) & kStatusTrackingLocked, 0);
    ASSERT_NEAR(log.fundamental_true(i), 12.0 + 0.4 * log.time(i), 1e-9);  // the ramp's truth
  }
}

TEST(Tracking, RotorSpeedTrackingWithoutLowPassIsTheTruthAndRetunesTheFilters) {
  // The estimator reads the true rotor speeds the rotor-locked disturbance follows: with
  // time_constant 0 its estimate is the disturbance's w0 of the same step whenever inside
  // the limits, and the filters' design follows it within the threshold.
  Scenario s = tracked(TrackingMode::rotor_speed, true);
  s.position_dob.rotor_speed_tracking.time_constant = 0.0;
  s.duration = 2.0;
  ClosedLoop loop(s);
  long in_range = 0;
  while (!loop.done()) {
    loop.step(1);
    if (!loop.tracking_locked()) continue;
    ++in_range;
    ASSERT_NEAR(loop.fundamental_estimate(), loop.periodic_fundamental(0), 1e-9) << "t = " << loop.time();
    ASSERT_NEAR(loop.position_dob_filter_fundamental(), loop.fundamental_estimate(),
                s.position_dob.retune_threshold);
  }
  EXPECT_GT(in_range, loop.steps() / 2);
}

}  // namespace
}  // namespace quadrobust
