#include "quadrobust/sim/simulation_log.hpp"

#include <cstddef>
#include <cstring>
#include <limits>
#include <algorithm>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace quadrobust {

namespace {

/// Calls f(series) for every per-step series of the log, in the order they are laid out
/// in its block, so bind() and the block's size cannot disagree about which series exist.
template <typename F>
void for_each_series(SimulationLog& log, F&& f) {
  f(log.time);
  f(log.position);
  f(log.reference_position);
  f(log.velocity);
  f(log.reference_velocity);
  f(log.euler);
  f(log.euler_reference);
  f(log.body_rates);
  f(log.euler_accelerations);
  f(log.euler_estimate);
  f(log.euler_rate_estimate);
  f(log.euler_acceleration_estimate);
  f(log.gyro_bias_estimate);
  f(log.controls);
  f(log.rotor_speeds);
  f(log.rotor_thrust);
  f(log.disturbance);
  f(log.disturbance_estimate);
  f(log.attitude_covariance);
  f(log.rate_covariance);
  f(log.attitude_command);
  f(log.fundamental_estimate);
  f(log.fundamental_true);
  f(log.allocation_iterations);
  f(log.status);
}

/// Each series starts on a cache line of its own.
std::size_t slice_bytes(std::size_t bytes) { return (bytes + 63) & ~std::size_t{63}; }

template <typename Series>
std::size_t series_bytes(long capacity) {
  return slice_bytes(sizeof(typename Series::Scalar) * static_cast<std::size_t>(Series::ColsAtCompileTime) *
                     static_cast<std::size_t>(capacity));
}

}  // namespace

void SimulationLog::bind(long capacity, long rows) {
  char* const base = static_cast<char*>(buffer_.data());
  std::size_t offset = 0;
  for_each_series(*this, [&](auto& series) {
    using Series = std::decay_t<decltype(series)>;
    using Scalar = typename Series::Scalar;
    Scalar* const data = base == nullptr ? nullptr : reinterpret_cast<Scalar*>(base + offset);
    // Re-pointing a Map is done by constructing it again in place (Eigen's documented way).
    if constexpr (Series::IsVectorAtCompileTime) {
      new (&series) Series(data, rows);
    } else {
      new (&series) Series(data, rows, Series::ColsAtCompileTime);
    }
    offset += series_bytes<Series>(capacity);
  });
}

std::size_t SimulationLog::row_bytes() {
  std::size_t bytes = 0;
  SimulationLog layout;  // empty: only the series' types are read
  for_each_series(layout, [&](auto& series) {
    using Series = std::decay_t<decltype(series)>;
    bytes += sizeof(typename Series::Scalar) * static_cast<std::size_t>(Series::ColsAtCompileTime);
  });
  return bytes;
}

long SimulationLog::max_rows() {
  // Each series adds at most 63 bytes of padding; keep the block's size, and every
  // series' offset within it, far from wrapping a size_t or a pointer (a quarter of the
  // address range). A real limit on memory comes first: Scenario::validate bounds the
  // log by Scenario.max_log_megabytes.
  const std::size_t limit = std::numeric_limits<std::size_t>::max() / 4 - 64 * 64;
  return static_cast<long>(std::min<std::size_t>(limit / row_bytes(),
                                                 static_cast<std::size_t>(std::numeric_limits<long>::max())));
}

std::size_t SimulationLog::block_bytes(long capacity) {
  std::size_t bytes = 0;
  SimulationLog layout;  // empty: only the series' types are read
  for_each_series(layout, [&](auto& series) { bytes += series_bytes<std::decay_t<decltype(series)>>(capacity); });
  return bytes;
}

void SimulationLog::allocate(long n) {
  if (n < 0) {
    throw std::invalid_argument("SimulationLog.allocate: n is " + std::to_string(n) + "; it must be >= 0");
  }
  if (n > max_rows()) {
    throw std::invalid_argument("SimulationLog.allocate: n is " + std::to_string(n) +
                                "; it must be <= " + std::to_string(max_rows()) +
                                " (the block's size in bytes would overflow)");
  }
  buffer_ = PageBuffer(block_bytes(n));
  capacity_ = n;
  bind(n, n);
  steps = 0;
}

void SimulationLog::truncate(long rows) {
  if (rows < 0 || rows > capacity_) {
    throw std::invalid_argument("SimulationLog.truncate: rows is " + std::to_string(rows) +
                                "; it must be within [0, " + std::to_string(capacity_) + "]");
  }
  bind(capacity_, rows);
}

void SimulationLog::copy_outcome(const SimulationLog& other) {
  steps = other.steps;
  log_every = other.log_every;
  dt = other.dt;
  hover_reference = other.hover_reference;
  metrics = other.metrics;
  interrupted = other.interrupted;
  diverged = other.diverged;
  divergence_time = other.divergence_time;
  message = other.message;
  wall_seconds = other.wall_seconds;
  allocation_fallbacks = other.allocation_fallbacks;
}

SimulationLog::SimulationLog(const SimulationLog& other) { *this = head(other, other.rows()); }

SimulationLog SimulationLog::head(const SimulationLog& other, long rows) {
  if (rows < 0 || rows > other.rows()) {
    throw std::invalid_argument("SimulationLog.head: rows is " + std::to_string(rows) +
                                "; it must be within [0, " + std::to_string(other.rows()) + "]");
  }
  // Series by series, the first `rows` rows (contiguous: every series is row-major), into
  // a block sized for them: a copy taken early in a long run costs what it holds.
  SimulationLog out;
  out.allocate(rows);
  std::vector<const void*> sources;
  for_each_series(const_cast<SimulationLog&>(other), [&](auto& series) { sources.push_back(series.data()); });
  std::size_t i = 0;
  for_each_series(out, [&](auto& series) {
    using Series = std::decay_t<decltype(series)>;
    const std::size_t bytes = sizeof(typename Series::Scalar) * static_cast<std::size_t>(series.size());
    if (bytes > 0) std::memcpy(series.data(), sources[i], bytes);
    ++i;
  });
  out.copy_outcome(other);
  return out;
}

SimulationLog& SimulationLog::operator=(const SimulationLog& other) {
  if (this != &other) *this = SimulationLog(other);
  return *this;
}

SimulationLog::SimulationLog(SimulationLog&& other) noexcept { *this = std::move(other); }

SimulationLog& SimulationLog::operator=(SimulationLog&& other) noexcept {
  if (this != &other) {
    const long rows = other.rows();
    buffer_ = std::move(other.buffer_);  // the block does not move: views stay valid
    capacity_ = std::exchange(other.capacity_, 0);
    bind(capacity_, rows);
    other.bind(0, 0);
    copy_outcome(other);
  }
  return *this;
}

}  // namespace quadrobust
