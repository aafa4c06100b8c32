// Figures of the frequency estimators (observers/frequency_estimator_*.hpp), printed:
//   1. convergence time and steady-state error of SignalFrequencyEstimator (defaults,
//      dt = 1 ms) on w0 = 15 rad/s with harmonics and Gaussian noise, from initial
//      guesses 10 and 22 rad/s, over 10 seeds;
//   2. tracking lag on a linear ramp 12 -> 20 rad/s over 20 s;
//   3. an SNR sweep: a sinusoid in white noise, SNR = signal power / noise power over
//      the sampled band (0 .. pi/dt); per SNR the fraction of the last 10 s of 30 s runs
//      the lock detector reports lock, and the RMS frequency error there (5 seeds);
//   4. the cost of one update() in ns (best of 7 repetitions of a long loop, input precomputed).
//
//   ./build/<dir>/bench_frequency            (built when QUADROBUST_BUILD_BENCHMARKS=ON)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "quadrobust/common/gaussian_source.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"
#include "quadrobust/observers/frequency_lock_detector.hpp"

namespace {

using namespace quadrobust;

constexpr double kDt = 1e-3;
double checksum = 0.0;

/// sin(15 t) + 0.5 sin(30 t + 1) + 0.25 sin(45 t + 2) + N(0, noise^2).
double harmonic_signal(double t, double noise_std, GaussianSource& noise) {
  const double w = 15.0;
  return std::sin(w * t) + 0.5 * std::sin(2 * w * t + 1.0) + 0.25 * std::sin(3 * w * t + 2.0) +
         noise_std * noise.standard_normal();
}

struct Convergence {
  double settle_time;  ///< first time after which |error| < 5 % of w0 for good [s]
  double settle_time_2;  ///< the same for 2 %
  double rms_error;    ///< over the last 10 s of 20 s [rad/s]
  double mean_error;
};

Convergence converge(double initial, std::uint64_t seed, double noise_std) {
  SignalFrequencyEstimatorParams p;
  p.channels = 1;
  p.initial_frequency = initial;
  SignalFrequencyEstimator est(p, kDt);
  GaussianSource noise(seed);
  const int n = 20000;
  double last_outside = 0.0, last_outside_2 = 0.0, sum2 = 0.0, sum = 0.0;
  int count = 0;
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    const double w = est.update(harmonic_signal(t, noise_std, noise));
    const double err = w - 15.0;
    if (std::abs(err) >= 0.75) last_outside = t + kDt;
    if (std::abs(err) >= 0.3) last_outside_2 = t + kDt;
    if (t >= 10.0) {
      sum2 += err * err;
      sum += err;
      ++count;
    }
  }
  return {last_outside, last_outside_2, std::sqrt(sum2 / count), sum / count};
}

double best_ns_per_call(const std::function<void(long)>& loop, long calls, int repetitions = 7) {
  double best = 1e300;
  for (int r = 0; r < repetitions; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    loop(calls);
    const auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::nano>(t1 - t0).count() / calls);
  }
  return best;
}

}  // namespace

int main() {
  std::printf("SignalFrequencyEstimator, defaults (B = 5 rad/s, adaptation 0.5 s, lock window 1 s), dt = 1 ms\n");
  std::printf("\n1. Convergence on sin(15t) + 0.5 sin(30t+1) + 0.25 sin(45t+2) + noise, 10 seeds\n");
  std::printf("   settle = last time |w - 15| >= 0.75 rad/s (5 %%) [0.3 rad/s, 2 %%]; error stats over t in [10, 20] s\n");
  for (double noise_std : {0.1, 0.5, 1.0}) {
    for (double initial : {11.0, 19.0}) {
      std::vector<double> settle, settle_2, rms, mean;
      for (std::uint64_t seed = 1; seed <= 10; ++seed) {
        const Convergence c = converge(initial, seed, noise_std);
        settle.push_back(c.settle_time);
        settle_2.push_back(c.settle_time_2);
        rms.push_back(c.rms_error);
        mean.push_back(c.mean_error);
      }
      std::sort(settle.begin(), settle.end());
      std::sort(settle_2.begin(), settle_2.end());
      const double max_rms = *std::max_element(rms.begin(), rms.end());
      double mean_bias = 0.0;
      for (double m : mean) mean_bias += m / mean.size();
      std::printf("   noise std %.1f (fundamental SNR %5.1f dB), start %4.1f: settle median %.2f s, max %.2f s"
                  " [2 %%: median %.2f s, max %.2f s]; RMS error max %.3f rad/s, mean bias %+.3f rad/s\n",
                  noise_std, 10 * std::log10(0.5 / (noise_std * noise_std)), initial,
                  settle[settle.size() / 2], settle.back(), settle_2[settle_2.size() / 2], settle_2.back(),
                  max_rms, mean_bias);
    }
  }

  std::printf("\n2. Ramp 12 -> 20 rad/s over 20 s (0.4 rad/s^2), sinusoid + noise std 0.3, limits [10, 22], 5 seeds\n");
  for (double adaptation_time : {0.2, 0.5, 1.0}) {
    double worst_abs = 0.0, mean_err = 0.0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      SignalFrequencyEstimatorParams p;
      p.channels = 1;
      p.initial_frequency = 12.0;
      p.min_frequency = 10.0;
      p.max_frequency = 22.0;
      p.adaptation_time = adaptation_time;
      SignalFrequencyEstimator est(p, kDt);
      GaussianSource noise(seed);
      double sum = 0.0;
      int count = 0;
      for (int k = 0; k < 20000; ++k) {
        const double t = k * kDt;
        const double w_true = 12.0 + 0.4 * t;
        const double w = est.update(std::sin(12.0 * t + 0.2 * t * t) + 0.3 * noise.standard_normal());
        if (t >= 5.0) {
          worst_abs = std::max(worst_abs, std::abs(w - w_true));
          sum += w - w_true;
          ++count;
        }
      }
      mean_err += sum / count / 5.0;
    }
    std::printf("   adaptation_time %.1f s: mean error %+.3f rad/s (lag %.2f s at 0.4 rad/s^2), max |error| %.3f rad/s (t in [5, 20] s)\n",
                adaptation_time, mean_err, -mean_err / 0.4, worst_abs);
  }

  std::printf("\n2b. Acquisition range: start 15 rad/s, limits [5, 40], sin(w t) + noise std 0.1, seed 1\n");
  for (double w_true : {8.0, 10.0, 12.0, 18.0, 20.0, 22.0, 26.0, 30.0}) {
    SignalFrequencyEstimatorParams p;
    p.channels = 1;
    p.min_frequency = 5.0;
    p.max_frequency = 40.0;
    SignalFrequencyEstimator est(p, kDt);
    GaussianSource noise(1);
    double last_outside = 0.0;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * kDt;
      const double w = est.update(std::sin(w_true * t) + 0.1 * noise.standard_normal());
      if (std::abs(w - w_true) >= 0.05 * w_true) last_outside = t + kDt;
    }
    std::printf("   true %4.1f rad/s: within 5 %% for good after %5.2f s (of 20), final %.3f rad/s\n", w_true,
                last_outside, est.frequency());
  }

  std::printf("\n3. SNR sweep: sin(15t) + white noise, start 12 rad/s, 30 s runs, 5 seeds; stats over t in [20, 30] s\n");
  for (double snr_db = 10.0; snr_db >= -16.0; snr_db -= 2.0) {
    const double noise_std = std::sqrt(0.5 / std::pow(10.0, snr_db / 10.0));
    double locked_fraction = 0.0, sum2 = 0.0;
    long count = 0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      SignalFrequencyEstimatorParams p;
      p.channels = 1;
      p.initial_frequency = 12.0;
      SignalFrequencyEstimator est(p, kDt);
      GaussianSource noise(seed);
      for (int k = 0; k < 30000; ++k) {
        const double t = k * kDt;
        const double w = est.update(std::sin(15.0 * t) + noise_std * noise.standard_normal());
        if (t >= 20.0) {
          locked_fraction += est.locked();
          sum2 += (w - 15.0) * (w - 15.0);
          ++count;
        }
      }
    }
    std::printf("   SNR %+5.1f dB: locked %5.1f %% of the time, RMS frequency error %.3f rad/s\n", snr_db,
                100.0 * locked_fraction / count, std::sqrt(sum2 / count));
  }
  {
    // Noise alone: how often does the detector claim a lock?
    double locked_fraction = 0.0;
    long count = 0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      SignalFrequencyEstimator est(SignalFrequencyEstimatorParams{}, kDt);
      GaussianSource noise(seed);
      for (int k = 0; k < 30000; ++k) {
        est.update(Eigen::Vector3d(noise.standard_normal(), noise.standard_normal(), noise.standard_normal()));
        locked_fraction += est.locked();
        ++count;
      }
    }
    std::printf("   white noise alone (3 channels): locked %.1f %% of the time\n", 100.0 * locked_fraction / count);
  }

  std::printf("\n4. Cost of one update() [ns] (input precomputed: 3 channels of sin + noise, 65536 samples cycled)\n");
  const long calls = 2'000'000;
  std::vector<Eigen::Vector3d> input(1 << 16);
  {
    GaussianSource noise(3);
    for (std::size_t k = 0; k < input.size(); ++k) {
      const double s = std::sin(15.0 * k * kDt);
      input[k] = Eigen::Vector3d(s + 0.1 * noise.standard_normal(), 0.5 * s + 0.1 * noise.standard_normal(),
                                 noise.standard_normal());
    }
  }
  const std::size_t mask = input.size() - 1;
  for (int channels : {1, 3}) {
    for (int harmonics : {1, 3, 5}) {
      SignalFrequencyEstimatorParams p;
      p.channels = channels;
      p.n_harmonics = harmonics;
      SignalFrequencyEstimator est(p, kDt);
      const double ns = best_ns_per_call([&](long n) {
        for (long k = 0; k < n; ++k) checksum += est.update(input[static_cast<std::size_t>(k) & mask]);
      }, calls);
      std::printf("   SignalFrequencyEstimator channels %d, n_harmonics %d: %6.1f ns\n", channels, harmonics, ns);
    }
  }
  {
    FrequencyLockDetector lock(FrequencyLockDetectorParams{}, kDt);
    const double ns_lock = best_ns_per_call([&](long n) {
      for (long k = 0; k < n; ++k) {
        const Eigen::Vector3d& u = input[static_cast<std::size_t>(k) & mask];
        checksum += lock.update(u(0) * u(0), 0.1 * u(1) * u(1));
      }
    }, calls);
    std::printf("   FrequencyLockDetector (inside the above): %.1f ns\n", ns_lock);
    RotorSpeedFrequencyEstimator rotor(RotorSpeedFrequencyEstimatorParams{}, kDt);
    const double ns = best_ns_per_call([&](long n) {
      for (long k = 0; k < n; ++k) {
        const Eigen::Vector3d& u = input[static_cast<std::size_t>(k) & mask];
        checksum += rotor.update(Eigen::Vector4d(600.0 + u(0), 600.0 + u(1), 600.0 + u(2), 600.0));
      }
    }, calls);
    std::printf("   RotorSpeedFrequencyEstimator: %.1f ns\n", ns);
  }
  std::printf("\n(checksum %g)\n", checksum);
  return 0;
}
