// The frequency estimators' update() and reset() allocate nothing. This file replaces
// (counting_allocator.hpp) the global operator new/delete of the observers test
// executable with counting versions; it must stay the only one there that includes it.
#include <gtest/gtest.h>

#include <cmath>

#include "counting_allocator.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"

namespace quadrobust {
namespace {

using quadrobust::testing::allocation_count;

TEST(FrequencyEstimatorAllocation, UpdateAndResetAllocateNothing) {
  SignalFrequencyEstimatorParams p;
  p.n_harmonics = 3;
  SignalFrequencyEstimator signal(p, 1e-3);  // construction may allocate
  RotorSpeedFrequencyEstimator rotor(RotorSpeedFrequencyEstimatorParams{}, 1e-3);
  FrequencyLockDetector lock(FrequencyLockDetectorParams{}, 1e-3);
  double sink = 0.0;
  const long before = allocation_count();
  for (int k = 0; k < 20000; ++k) {
    const double t = k * 1e-3;
    sink += signal.update(Eigen::Vector3d(std::sin(15.0 * t), std::cos(15.0 * t), 0.1));
    sink += signal.update(std::sin(15.0 * t));
    sink += rotor.update(Eigen::Vector4d::Constant(600.0 + t));
    sink += lock.update(1.0, 0.1 * t);
  }
  signal.reset();
  signal.reset(12.0);
  rotor.reset();
  rotor.reset(15.0);
  lock.reset();
  EXPECT_EQ(allocation_count(), before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace quadrobust
