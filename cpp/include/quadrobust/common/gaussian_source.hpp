#pragma once
// A seeded, portable source of standard normal numbers.
//
// Why not std::normal_distribution: its algorithm is implementation-defined, so
// the same seed gives different numbers on libstdc++ and libc++. Here the
// generator (xoshiro256**, seeded through splitmix64) and the transform
// (Box-Muller, both outputs used) are fixed, so a seed means the same series
// on every platform, thread count and executor. Each stochastic component owns
// one source; `stream` separates components that share a scenario seed.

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
    has_spare_ = false;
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

  /// Uniform on the open interval (0, 1): never 0, so log() below is safe.
  double uniform_open() { return (static_cast<double>(next_u64() >> 11) + 0.5) * 0x1.0p-53; }

  /// Standard normal N(0, 1).
  double standard_normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double radius = std::sqrt(-2.0 * std::log(uniform_open()));
    const double angle = 6.283185307179586476925 * uniform_open();
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

  std::uint64_t state_[4]{};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace quadrobust
