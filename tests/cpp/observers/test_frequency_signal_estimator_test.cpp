// SignalFrequencyEstimator (adaptive lattice notch, Regalia 1991): convergence on a
// sinusoid with harmonics and Gaussian noise, tracking of a linear ramp, the projection
// onto the limits, three channels sharing one frequency, harmonic cascades, the lock
// verdict, determinism and the parameter rules. Figures stated in the header and the
// report come from cpp/bench/bench_frequency.cpp; the bounds here have margin over them.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/common/gaussian_source.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"

namespace quadrobust {
namespace {

constexpr double kDt = 1e-3;

/// sin(15 t) + 0.5 sin(30 t + 1) + 0.25 sin(45 t + 2): a fundamental with harmonics.
double harmonic_signal(double t) {
  return std::sin(15.0 * t) + 0.5 * std::sin(30.0 * t + 1.0) + 0.25 * std::sin(45.0 * t + 2.0);
}

SignalFrequencyEstimatorParams one_channel(double initial) {
  SignalFrequencyEstimatorParams p;
  p.channels = 1;
  p.initial_frequency = initial;
  return p;
}

struct RunStats {
  double last_outside = 0.0;  ///< last time |w - truth| >= band [s]
  double rms = 0.0;           ///< over the steady-state window
  double mean = 0.0;
  double final_frequency = 0.0;
};

RunStats converge(const SignalFrequencyEstimatorParams& p, double noise_std, std::uint64_t seed,
                  double band, double duration = 20.0, double steady_from = 10.0) {
  SignalFrequencyEstimator est(p, kDt);
  GaussianSource noise(seed);
  RunStats s;
  double sum = 0.0, sum2 = 0.0;
  int count = 0;
  const int n = static_cast<int>(duration / kDt);
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    const double err = est.update(harmonic_signal(t) + noise_std * noise.standard_normal()) - 15.0;
    if (std::abs(err) >= band) s.last_outside = t + kDt;
    if (t >= steady_from) {
      sum += err;
      sum2 += err * err;
      ++count;
    }
  }
  s.mean = sum / count;
  s.rms = std::sqrt(sum2 / count);
  s.final_frequency = est.frequency();
  return s;
}

TEST(SignalFrequencyEstimator, ConvergesOnHarmonicsInNoiseWithinStatedTimeAndError) {
  // Stated (bench): from 11 or 19 rad/s the estimate enters 15 +- 0.75 rad/s (5 %) for
  // good within 2.5 s at noise std 0.1 .. 1.0 (measured max 1.5 .. 2.3 s); steady-state
  // RMS error <= 0.2 rad/s (measured <= 0.17), bias within 0.05 rad/s (measured +0.007).
  for (double noise_std : {0.1, 0.5, 1.0}) {
    for (double initial : {11.0, 19.0}) {
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        const RunStats s = converge(one_channel(initial), noise_std, seed, 0.75);
        EXPECT_LT(s.last_outside, 2.5) << "noise " << noise_std << " start " << initial << " seed " << seed;
        EXPECT_LT(s.rms, 0.2) << "noise " << noise_std << " start " << initial;
        EXPECT_LT(std::abs(s.mean), 0.05) << "noise " << noise_std << " start " << initial;
      }
    }
  }
}

TEST(SignalFrequencyEstimator, FirstStepsDoNotThrowTheEstimateOntoALimit) {
  // Before the gradient lattice has filled, psi ~ 0 and an unfloored Gauss-Newton step
  // e / psi is huge; the floor keeps the start smooth (header: "Update").
  for (double initial : {11.0, 19.0}) {
    SignalFrequencyEstimator est(one_channel(initial), kDt);
    GaussianSource noise(1);
    double max_move = 0.0;
    for (int k = 0; k < 200; ++k) {
      const double w = est.update(harmonic_signal(k * kDt) + 0.3 * noise.standard_normal());
      max_move = std::max(max_move, std::abs(w - initial));
      ASSERT_FALSE(est.at_limit()) << "start " << initial << ", k = " << k;
    }
    EXPECT_LT(max_move, 2.0) << "start " << initial;
  }
}

TEST(SignalFrequencyEstimator, CleanSinusoidConvergesToItsFrequency) {
  SignalFrequencyEstimator est(one_channel(12.0), kDt);
  for (int k = 0; k < 15000; ++k) est.update(2.0 * std::sin(17.0 * k * kDt + 0.3));
  EXPECT_NEAR(est.frequency(), 17.0, 1e-3);
  EXPECT_TRUE(est.locked());
  EXPECT_FALSE(est.at_limit());
  EXPECT_GT(est.lock_ratio(), 0.99);
  // The notch removes the sinusoid: the residual is small next to the amplitude 2.
  EXPECT_LT(std::abs(est.residual()(0)), 0.05);
}

TEST(SignalFrequencyEstimator, EstimateDoesNotDependOnTheAmplitude) {
  // The normalised step makes the run scale-invariant: the same signal in m/s^2 or
  // scaled by 1e4 gives the same trajectory (to rounding).
  SignalFrequencyEstimator a(one_channel(12.0), kDt), b(one_channel(12.0), kDt);
  GaussianSource na(5), nb(5);
  double max_diff = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * kDt;
    const double wa = a.update(harmonic_signal(t) + 0.3 * na.standard_normal());
    const double wb = b.update(1e4 * (harmonic_signal(t) + 0.3 * nb.standard_normal()));
    max_diff = std::max(max_diff, std::abs(wa - wb));
  }
  EXPECT_LT(max_diff, 1e-6);
}

TEST(SignalFrequencyEstimator, TracksALinearRampWithTheStatedLag) {
  // 12 -> 20 rad/s over 20 s (0.4 rad/s^2). A first-order adaptation with time constant
  // T lags by about rate x T: stated lag 0.5 s (0.2 rad/s) at the default T = 0.5 s,
  // max |error| 0.5 rad/s after 5 s (bench: mean -0.20 rad/s, max 0.30 rad/s).
  SignalFrequencyEstimatorParams p = one_channel(12.0);
  p.min_frequency = 10.0;
  p.max_frequency = 22.0;
  for (std::uint64_t seed : {1u, 2u}) {
    SignalFrequencyEstimator est(p, kDt);
    GaussianSource noise(seed);
    double sum = 0.0, worst = 0.0;
    int count = 0;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * kDt;
      const double truth = 12.0 + 0.4 * t;
      const double w = est.update(std::sin(12.0 * t + 0.2 * t * t) + 0.3 * noise.standard_normal());
      if (t >= 5.0) {
        sum += w - truth;
        worst = std::max(worst, std::abs(w - truth));
        ++count;
        EXPECT_TRUE(est.locked()) << "t = " << t;
      }
    }
    const double lag_seconds = -(sum / count) / 0.4;
    EXPECT_GT(lag_seconds, 0.3) << "the estimate should trail a rising frequency";
    EXPECT_LT(lag_seconds, 0.7);
    EXPECT_LT(worst, 0.5);
  }
}

TEST(SignalFrequencyEstimator, ShorterAdaptationTimeGivesShorterLag) {
  auto mean_error = [](double adaptation_time) {
    SignalFrequencyEstimatorParams p = one_channel(12.0);
    p.max_frequency = 22.0;
    p.adaptation_time = adaptation_time;
    SignalFrequencyEstimator est(p, kDt);
    double sum = 0.0;
    int count = 0;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * kDt;
      const double w = est.update(std::sin(12.0 * t + 0.2 * t * t));
      if (t >= 5.0) {
        sum += w - (12.0 + 0.4 * t);
        ++count;
      }
    }
    return sum / count;
  };
  const double fast = mean_error(0.2), slow = mean_error(1.0);
  EXPECT_LT(std::abs(fast), 0.5 * std::abs(slow));
}

TEST(SignalFrequencyEstimator, ProjectionKeepsTheEstimateWithinTheLimits) {
  // A sinusoid above max_frequency: the adaptation pushes up and rests on the bound.
  SignalFrequencyEstimator est(one_channel(15.0), kDt);
  for (int k = 0; k < 10000; ++k) {
    const double w = est.update(std::sin(26.0 * k * kDt));
    ASSERT_GE(w, 10.0);
    ASSERT_LE(w, 20.0);
  }
  EXPECT_EQ(est.frequency(), 20.0);
  EXPECT_TRUE(est.at_limit());
  // ... and below min_frequency it rests on the lower bound.
  SignalFrequencyEstimator low(one_channel(15.0), kDt);
  for (int k = 0; k < 20000; ++k) ASSERT_GE(low.update(std::sin(8.0 * k * kDt)), 10.0);
  EXPECT_LT(low.frequency(), 10.1);  // pressed against the bound (the DC blocker slows the last bit)
  // A notch at a bound 6 rad/s from the sinusoid removes little: no lock.
  EXPECT_FALSE(est.locked());
}

TEST(SignalFrequencyEstimator, AnEstimateRestingOnALimitIsNotLocked) {
  // 20.5 rad/s, just above max_frequency = 20: the notch at the bound removes ~96 % of
  // the power, so the detector alone would lock; the estimate is the bound, not the
  // signal's frequency, and locked() says so.
  SignalFrequencyEstimator est(one_channel(15.0), kDt);
  for (int k = 0; k < 10000; ++k) est.update(std::sin(20.5 * k * kDt));
  EXPECT_TRUE(est.at_limit());
  EXPECT_TRUE(est.lock_detector().locked());
  EXPECT_GT(est.lock_ratio(), 0.9);
  EXPECT_FALSE(est.locked());
}

TEST(SignalFrequencyEstimator, ThreeChannelsShareOneFrequencyAndReduceTheVariance) {
  // The same fundamental on three axes with different amplitudes and phases and
  // independent noise: pooling the channels beats using one of them.
  auto steady_rms = [](int channels) {
    SignalFrequencyEstimatorParams p;
    p.channels = channels;
    p.initial_frequency = 12.0;
    SignalFrequencyEstimator est(p, kDt);
    GaussianSource noise(11);
    double sum2 = 0.0;
    int count = 0;
    for (int k = 0; k < 30000; ++k) {
      const double t = k * kDt;
      const Eigen::Vector3d u(std::sin(15.0 * t) + 1.0 * noise.standard_normal(),
                              0.8 * std::sin(15.0 * t + 2.0) + 1.0 * noise.standard_normal(),
                              1.2 * std::sin(15.0 * t - 1.0) + 1.0 * noise.standard_normal());
      const double w = est.update(u);
      if (t >= 10.0) {
        sum2 += (w - 15.0) * (w - 15.0);
        ++count;
      }
    }
    return std::sqrt(sum2 / count);
  };
  const double one = steady_rms(1), three = steady_rms(3);
  EXPECT_LT(three, 0.1);
  EXPECT_LT(three, 0.8 * one) << "one channel " << one << ", three " << three;
}

TEST(SignalFrequencyEstimator, OneChannelUpdateEqualsVectorUpdateWithZeros) {
  SignalFrequencyEstimator a(SignalFrequencyEstimatorParams{}, kDt), b(SignalFrequencyEstimatorParams{}, kDt);
  for (int k = 0; k < 3000; ++k) {
    const double u = harmonic_signal(k * kDt);
    ASSERT_EQ(a.update(u), b.update(Eigen::Vector3d(u, 0.0, 0.0)));
  }
  EXPECT_EQ(a.residual()(1), 0.0);
}

TEST(SignalFrequencyEstimator, HarmonicCascadeLocksOnAHarmonicRichSignal) {
  // Three equal harmonics (eq 8.1's shape, first three terms) in noise. One notch takes
  // out only the fundamental's third of the power (no lock); three notches at k w0
  // remove nearly all of it, lock, and estimate w0 better.
  auto run = [](int harmonics, double& ratio, bool& locked) {
    SignalFrequencyEstimatorParams p = one_channel(13.0);
    p.n_harmonics = harmonics;
    SignalFrequencyEstimator est(p, kDt);
    GaussianSource noise(4);
    double sum2 = 0.0;
    int count = 0;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * kDt;
      double u = 0.2 * noise.standard_normal();
      for (int j = 1; j <= 3; ++j) u += std::sin(15.0 * j * t);
      const double w = est.update(u);
      if (t >= 10.0) {
        sum2 += (w - 15.0) * (w - 15.0);
        ++count;
      }
    }
    ratio = est.lock_ratio();
    locked = est.locked();
    return std::sqrt(sum2 / count);
  };
  double ratio1 = 0.0, ratio3 = 0.0;
  bool locked1 = true, locked3 = false;
  const double rms1 = run(1, ratio1, locked1);
  const double rms3 = run(3, ratio3, locked3);
  // Measured: RMS 0.31 (one notch) and 0.053 rad/s (three), ratios 0.29 and 0.97.
  EXPECT_LT(rms1, 0.5);
  EXPECT_LT(rms3, 0.2);
  EXPECT_LT(rms3, 0.5 * rms1);
  EXPECT_NEAR(ratio1, 1.0 / 3.0, 0.07);  // the fundamental's third (minus the DC blocker's share)
  EXPECT_FALSE(locked1);
  EXPECT_GT(ratio3, 0.9);
  EXPECT_TRUE(locked3);
}

TEST(SignalFrequencyEstimator, BroadbandNoiseIsNeverLocked) {
  // White noise, and noise low-passed like the DOB estimate (first order, 10 rad/s).
  for (bool low_passed : {false, true}) {
    SignalFrequencyEstimator est(SignalFrequencyEstimatorParams{}, kDt);
    GaussianSource noise(21);
    const double a = std::exp(-10.0 * kDt);
    Eigen::Vector3d state = Eigen::Vector3d::Zero();
    double max_ratio = -1.0;
    for (int k = 0; k < 60000; ++k) {
      const Eigen::Vector3d white(noise.standard_normal(), noise.standard_normal(), noise.standard_normal());
      state = a * state + (1.0 - a) * white;
      est.update(low_passed ? state : white);
      ASSERT_FALSE(est.locked()) << "low_passed " << low_passed << " k " << k;
      if (k > 1000) max_ratio = std::max(max_ratio, est.lock_ratio());
    }
    // Measured max ratio (this seed, 60 s): 0.006 (white), 0.4-0.44 (low-passed: the
    // notch parks where the noise is strongest), below the 0.6 lock threshold.
    EXPECT_LT(max_ratio, low_passed ? 0.5 : 0.05) << "low_passed " << low_passed;
  }
}

TEST(SignalFrequencyEstimator, LocksOnACleanSinusoidAfterTheWarmUp) {
  SignalFrequencyEstimator est(one_channel(14.0), kDt);
  int first_lock = -1;
  for (int k = 0; k < 5000; ++k) {
    est.update(std::sin(15.0 * k * kDt));
    if (est.locked() && first_lock < 0) first_lock = k;
    if (first_lock >= 0) ASSERT_TRUE(est.locked()) << "lost lock at k = " << k;
  }
  ASSERT_GE(first_lock, 0);
  // Sample k completes (k + 1) dt of window.
  EXPECT_GE((first_lock + 1) * kDt, 1.0 - 1e-9) << "no lock before one window_time";
  EXPECT_LT((first_lock + 1) * kDt, 2.0);
}

TEST(SignalFrequencyEstimator, SameSeedSameNumbersAndResetRestarts) {
  auto trajectory = [](std::uint64_t seed, SignalFrequencyEstimator& est) {
    GaussianSource noise(seed);
    std::vector<double> w;
    for (int k = 0; k < 4000; ++k) w.push_back(est.update(harmonic_signal(k * kDt) + 0.5 * noise.standard_normal()));
    return w;
  };
  SignalFrequencyEstimator a(one_channel(12.0), kDt), b(one_channel(12.0), kDt);
  const std::vector<double> wa = trajectory(7, a), wb = trajectory(7, b);
  EXPECT_EQ(wa, wb);
  a.reset();
  EXPECT_EQ(a.frequency(), 12.0);
  EXPECT_FALSE(a.locked());
  EXPECT_EQ(trajectory(7, a), wa) << "reset() must restart exactly";
  SignalFrequencyEstimator c(one_channel(12.0), kDt);
  EXPECT_NE(trajectory(8, c), wa) << "another seed gives other numbers";
  a.reset(18.5);
  EXPECT_EQ(a.frequency(), 18.5);
}

TEST(SignalFrequencyEstimator, ZeroInputLeavesTheEstimateAndStaysUnlocked) {
  SignalFrequencyEstimator est(SignalFrequencyEstimatorParams{}, kDt);
  for (int k = 0; k < 3000; ++k) est.update(Eigen::Vector3d::Zero());
  EXPECT_EQ(est.frequency(), 15.0);
  EXPECT_FALSE(est.locked());
}

TEST(SignalFrequencyEstimator, RejectsNonFiniteInputNamingTheChannel) {
  SignalFrequencyEstimator est(SignalFrequencyEstimatorParams{}, kDt);
  EXPECT_INVALID(est.update(Eigen::Vector3d(0.0, std::nan(""), 0.0)), "signal[1]");
  EXPECT_INVALID(est.update(std::numeric_limits<double>::infinity()), "signal[0]");
  EXPECT_INVALID(est.reset(25.0), "SignalFrequencyEstimator.reset.frequency (25)");
  // Entries beyond `channels` are not read.
  SignalFrequencyEstimator one(one_channel(15.0), kDt);
  EXPECT_NO_THROW(one.update(Eigen::Vector3d(1.0, std::nan(""), 0.0)));
}

TEST(SignalFrequencyEstimatorParams, BadValuesNameTheField) {
  const SignalFrequencyEstimatorParams good;
  EXPECT_NO_THROW(good.validate_sampling(kDt));
  auto with = [&](auto change) {
    SignalFrequencyEstimatorParams p = good;
    change(p);
    return p;
  };
  using P = SignalFrequencyEstimatorParams;
  EXPECT_INVALID(with([](P& p) { p.min_frequency = 0.0; }).validate(),
                 "SignalFrequencyEstimatorParams.min_frequency (0)");
  EXPECT_INVALID(with([](P& p) { p.max_frequency = 10.0; }).validate(),
                 "SignalFrequencyEstimatorParams.max_frequency (10) must be > min_frequency (10)");
  EXPECT_INVALID(with([](P& p) { p.max_frequency = std::nan(""); }).validate(), "max_frequency (nan)");
  EXPECT_INVALID(with([](P& p) { p.initial_frequency = 25.0; }).validate(),
                 "SignalFrequencyEstimatorParams.initial_frequency (25) must lie in [min_frequency, "
                 "max_frequency] = [10, 20] (it is not clamped)");
  EXPECT_INVALID(with([](P& p) { p.n_harmonics = 0; }).validate(), "n_harmonics (0) must be in [1, 8]");
  EXPECT_INVALID(with([](P& p) { p.n_harmonics = 9; }).validate(), "n_harmonics (9)");
  EXPECT_INVALID(with([](P& p) { p.channels = 0; }).validate(), "channels (0) must be in [1, 3]");
  EXPECT_INVALID(with([](P& p) { p.channels = 4; }).validate(), "channels (4)");
  EXPECT_INVALID(with([](P& p) { p.notch_bandwidth = -1.0; }).validate(), "notch_bandwidth (-1)");
  EXPECT_INVALID(with([](P& p) { p.adaptation_time = 0.0; }).validate(), "adaptation_time (0)");
  EXPECT_INVALID(with([](P& p) { p.lock.window_time = 0.0; }).validate(),
                 "FrequencyLockDetectorParams.window_time (0)");
  // Sampling: the top notch (8 x 20 + 2.5 rad/s) must stay below Nyquist (157 rad/s at 20 ms).
  EXPECT_INVALID(with([](P& p) { p.n_harmonics = 8; p.max_frequency = 20.0; }).validate_sampling(0.02),
                 "SignalFrequencyEstimatorParams.max_frequency (20) must keep the top notch");
  EXPECT_INVALID(good.validate_sampling(0.0), "SignalFrequencyEstimator.dt (0)");
  EXPECT_INVALID(SignalFrequencyEstimator(with([](P& p) { p.channels = 5; }), kDt), "channels (5)");
  EXPECT_INVALID(SignalFrequencyEstimator(good, -1.0), "dt (-1)");
}

}  // namespace
}  // namespace quadrobust
