// FrequencyLockDetector: removed-power ratio over an exponential window, hysteresis,
// warm-up and the no-signal guard, fed directly with powers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "expect_invalid.hpp"
#include "quadrobust/observers/frequency_lock_detector.hpp"

namespace quadrobust {
namespace {

constexpr double kDt = 1e-3;

/// Feeds a constant input power 1 and residual power `residual` for `seconds`.
void feed(FrequencyLockDetector& d, double residual, double seconds) {
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int k = 0; k < n; ++k) d.update(1.0, residual);
}

TEST(FrequencyLockDetector, RatioIsTheRemovedPowerFraction) {
  FrequencyLockDetector d(FrequencyLockDetectorParams{}, kDt);
  feed(d, 0.25, 3.0);
  EXPECT_NEAR(d.ratio(), 0.75, 1e-12);
  EXPECT_NEAR(d.input_power(), 1.0, 1e-12);
  EXPECT_NEAR(d.residual_power(), 0.25, 1e-12);
  EXPECT_TRUE(d.locked());
}

TEST(FrequencyLockDetector, HysteresisBetweenTheTwoThresholds) {
  // Defaults: lock at rho >= 0.6, unlock at rho < 0.4.
  FrequencyLockDetector d(FrequencyLockDetectorParams{}, kDt);
  feed(d, 0.5, 5.0);  // rho = 0.5: between the thresholds, never locked from below
  EXPECT_FALSE(d.locked());
  feed(d, 0.35, 5.0);  // rho = 0.65
  EXPECT_TRUE(d.locked());
  feed(d, 0.5, 5.0);  // back to 0.5: stays locked (hysteresis)
  EXPECT_TRUE(d.locked());
  feed(d, 0.65, 5.0);  // 0.35 < 0.4: unlocks
  EXPECT_FALSE(d.locked());
  feed(d, 0.5, 5.0);  // 0.5 again: stays unlocked
  EXPECT_FALSE(d.locked());
}

TEST(FrequencyLockDetector, NoLockBeforeOneWindowTime) {
  FrequencyLockDetectorParams p;
  p.window_time = 0.5;
  FrequencyLockDetector d(p, kDt);
  int first = -1;
  for (int k = 0; k < 2000 && first < 0; ++k) {
    if (d.update(1.0, 0.0)) first = k;
  }
  EXPECT_EQ(first, 499);  // the 500th sample completes the 0.5 s window
  d.reset();
  EXPECT_FALSE(d.locked());
  EXPECT_EQ(d.ratio(), 0.0);
  EXPECT_FALSE(d.update(1.0, 0.0));
}

TEST(FrequencyLockDetector, NoSignalIsNoLock) {
  FrequencyLockDetectorParams p;
  p.min_input_power = 1e-6;
  FrequencyLockDetector d(p, kDt);
  for (int k = 0; k < 3000; ++k) d.update(0.0, 0.0);
  EXPECT_FALSE(d.locked());
  EXPECT_EQ(d.ratio(), 0.0);
  for (int k = 0; k < 3000; ++k) d.update(1e-7, 0.0);  // removes everything, but below the floor
  EXPECT_FALSE(d.locked());
  EXPECT_NEAR(d.ratio(), 1.0, 1e-12);
  for (int k = 0; k < 3000; ++k) d.update(1e-5, 0.0);
  EXPECT_TRUE(d.locked());
}

TEST(FrequencyLockDetector, RejectsBadInputAndParams) {
  FrequencyLockDetector d(FrequencyLockDetectorParams{}, kDt);
  EXPECT_INVALID(d.update(-1.0, 0.0), "FrequencyLockDetector.update.input_square (-1)");
  EXPECT_INVALID(d.update(1.0, std::nan("")), "residual_square (nan)");
  using P = FrequencyLockDetectorParams;
  auto with = [](auto change) {
    P p;
    change(p);
    return p;
  };
  EXPECT_NO_THROW(P{}.validate());
  EXPECT_INVALID(with([](P& p) { p.window_time = -1.0; }).validate(), "FrequencyLockDetectorParams.window_time (-1)");
  EXPECT_INVALID(with([](P& p) { p.lock_ratio = 1.5; }).validate(), "lock_ratio (1.5)");
  EXPECT_INVALID(with([](P& p) { p.unlock_ratio = -0.1; }).validate(), "unlock_ratio (-0.1)");
  EXPECT_INVALID(with([](P& p) { p.unlock_ratio = 0.6; }).validate(),
                 "unlock_ratio (0.6) must be < lock_ratio (0.6)");
  EXPECT_INVALID(with([](P& p) { p.min_input_power = std::numeric_limits<double>::infinity(); }).validate(),
                 "min_input_power (inf)");
  EXPECT_INVALID(FrequencyLockDetector(P{}, 0.0), "FrequencyLockDetector.dt (0)");
}

}  // namespace
}  // namespace quadrobust
