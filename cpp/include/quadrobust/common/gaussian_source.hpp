#pragma once
// A seeded, portable, fast source of standard normal numbers.
//
// Why not std::normal_distribution: its algorithm is implementation-defined, so
// the same seed gives different numbers on libstdc++ and libc++. Here the
// generator (xoshiro256**, seeded through splitmix64) and the transform are
// fixed, so a seed means the same series on every thread count and executor.
//
// The transform is a 256-layer ziggurat (Marsaglia & Tsang, J. Stat. Softw. 5(8),
// 2000): about 99 % of draws cost one 64-bit word, a multiply and a compare,
// several times cheaper than Box-Muller's log/sqrt/sin/cos. The sensors draw
// ~16 normals per sample at 1 kHz, so this is on the simulator's hot path.
//
// Each stochastic component owns one source; `stream` separates components that
// share a scenario seed.

#include <array>
#include <cmath>
#include <cstdint>

namespace quadrobust {

class GaussianSource {
 public:
  explicit GaussianSource(std::uint64_t seed = 0, std::uint64_t stream = 0) { reseed(seed, stream); }

  /// Restarts the sequence as if freshly constructed with (seed, stream).
  void reseed(std::uint64_t seed, std::uint64_t stream = 0) {
    std::uint64_t sm = seed ^ (0x9E3779B97F4A7C15ULL * (stream + 1));
    for (auto& word : state_) word = splitmix64(sm);
  }

  /// Next raw 64-bit word (xoshiro256**).
  std::uint64_t next_u64() {
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }

  /// Uniform on the open interval (0, 1): never 0, so log() of it is safe.
  double uniform_open() { return (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53; }

  /// Standard normal N(0, 1).
  double standard_normal() {
    const Ziggurat& z = kZiggurat;
    for (;;) {
      const std::uint64_t bits = next_u64();
      const unsigned layer = static_cast<unsigned>(bits & 0xFF);
      const bool negative = (bits >> 8) & 1U;
      // u 2^-53 x[layer] with 2^-53 x[layer] tabulated: scaling by a power of two is
      // exact, so this is the same double as (u 2^-53) x[layer], one multiply fewer.
      const double x = static_cast<double>(bits >> 11) * z.x_scaled[layer];
      if (x < z.x[layer + 1]) return negative ? -x : x;  // inside the layer's core rectangle
      if (layer == 0) {
        // Base layer beyond r: sample the tail exactly (Marsaglia 1964).
        for (;;) {
          const double a = -std::log(uniform_open()) / Ziggurat::kR;
          const double b = -std::log(uniform_open());
          if (2.0 * b > a * a) return negative ? -(Ziggurat::kR + a) : Ziggurat::kR + a;
        }
      }
      // Wedge between the rectangle and the density: accept under exp(-x^2/2).
      const double y = z.f[layer] + uniform_open() * (z.f[layer + 1] - z.f[layer]);
      if (y < std::exp(-0.5 * x * x)) return negative ? -x : x;
    }
  }

 private:
  // Layer i spans heights [f(x[i]), f(x[i+1])] with width x[i]; every layer has
  // the same area V. x[0] = V / f(r) is the base strip's virtual width (it holds
  // the tail beyond r), x[1] = r, x[256] = 0.
  struct Ziggurat {
    static constexpr int kLayers = 256;
    static constexpr double kR = 3.6541528853610088;     // rightmost layer boundary
    static constexpr double kArea = 0.00492867323399;    // area of each layer
    std::array<double, kLayers + 1> x{};
    std::array<double, kLayers + 1> f{};
    std::array<double, kLayers + 1> x_scaled{};  ///< x[i] 2^-53
    Ziggurat() {
      const auto density = [](double v) { return std::exp(-0.5 * v * v); };
      x[0] = kArea / density(kR);
      x[1] = kR;
      for (int i = 1; i < kLayers - 1; ++i) {
        x[i + 1] = std::sqrt(-2.0 * std::log(density(x[i]) + kArea / x[i]));
      }
      x[kLayers] = 0.0;
      for (int i = 0; i <= kLayers; ++i) {
        f[i] = density(x[i]);
        x_scaled[i] = x[i] * 0x1.0p-53;
      }
    }
  };
  // Built once at program start-up (an inline variable, below the class), so that a
  // draw does not test a function-local static's guard: ~5 instructions of ~35.
  static const Ziggurat kZiggurat;

  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

  std::uint64_t state_[4]{};
};

inline const GaussianSource::Ziggurat GaussianSource::kZiggurat{};

}  // namespace quadrobust
