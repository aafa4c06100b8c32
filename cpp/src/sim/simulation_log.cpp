#include "quadrobust/sim/simulation_log.hpp"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace quadrobust {

namespace {

/// Calls f(series of log 1, series of log 2, ...) for every per-step series, in the
/// order they are laid out in a log's block, so bind(), the block's size and the row
/// copies cannot disagree about which series exist.
template <typename F, typename... Logs>
void for_each_series(F&& f, Logs&... logs) {
  f(logs.time...);
  f(logs.position...);
  f(logs.reference_position...);
  f(logs.velocity...);
  f(logs.reference_velocity...);
  f(logs.euler...);
  f(logs.euler_reference...);
  f(logs.body_rates...);
  f(logs.euler_accelerations...);
  f(logs.euler_estimate...);
  f(logs.euler_rate_estimate...);
  f(logs.euler_acceleration_estimate...);
  f(logs.gyro_bias_estimate...);
  f(logs.controls...);
  f(logs.rotor_speeds...);
  f(logs.disturbance...);
  f(logs.disturbance_estimate...);
  f(logs.attitude_covariance...);
  f(logs.rate_covariance...);
  f(logs.attitude_command...);
  f(logs.allocation_iterations...);
  f(logs.status...);
}

/// Copies `bytes` from src to dst, with non-temporal (cache-bypassing) stores where dst
/// is 16-byte aligned and the processor has them: the rows are not read again during
/// the run, so they should neither be fetched before being overwritten nor evict the
/// loop's working set.
void stream_copy(void* dst, const void* src, std::size_t bytes) {
#if defined(__SSE2__)
  auto* d = static_cast<char*>(dst);
  const auto* s = static_cast<const char*>(src);
  if ((reinterpret_cast<std::uintptr_t>(d) & 15) == 0) {
    for (; bytes >= 16; bytes -= 16, d += 16, s += 16) {
      _mm_stream_si128(reinterpret_cast<__m128i*>(d),
                       _mm_loadu_si128(reinterpret_cast<const __m128i*>(s)));
    }
  }
  std::memcpy(d, s, bytes);
#else
  std::memcpy(dst, src, bytes);
#endif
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
  for_each_series([&](auto& series) {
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
  }, *this);
}

std::size_t SimulationLog::block_bytes(long capacity) {
  std::size_t bytes = 0;
  SimulationLog layout;  // empty: only the series' types are read
  for_each_series([&](auto& series) { bytes += series_bytes<std::decay_t<decltype(series)>>(capacity); },
                  layout);
  return bytes;
}

void SimulationLog::allocate(long n) {
  if (n < 0) n = 0;
  buffer_ = PageBuffer(block_bytes(n));
  capacity_ = n;
  bind(n, n);
  steps = 0;
}

void SimulationLog::copy_rows(const SimulationLog& source, long first_row, long count) {
  if (count <= 0) return;
  if (first_row < 0 || first_row + count > rows() || count > source.rows()) {
    throw std::out_of_range("SimulationLog.copy_rows: rows [" + std::to_string(first_row) + ", " +
                            std::to_string(first_row + count) + ") of a log with " +
                            std::to_string(rows()) + " rows from a source with " +
                            std::to_string(source.rows()));
  }
  for_each_series(
      [&](auto& to, const auto& from) {
        using Scalar = typename std::decay_t<decltype(to)>::Scalar;
        const auto cols = static_cast<std::size_t>(to.cols());
        stream_copy(to.data() + static_cast<std::size_t>(first_row) * cols, from.data(),
                    sizeof(Scalar) * cols * static_cast<std::size_t>(count));
      },
      *this, source);
#if defined(__SSE2__)
  _mm_sfence();  // order the streamed rows before anything the caller writes next
#endif
}

void SimulationLog::truncate() { bind(capacity_, steps); }

void SimulationLog::copy_outcome(const SimulationLog& other) {
  steps = other.steps;
  diverged = other.diverged;
  divergence_time = other.divergence_time;
  message = other.message;
  wall_seconds = other.wall_seconds;
  allocation_fallbacks = other.allocation_fallbacks;
}

SimulationLog::SimulationLog(const SimulationLog& other) {
  allocate(other.capacity_);
  if (capacity_ > 0) std::memcpy(buffer_.data(), other.buffer_.data(), block_bytes(capacity_));
  bind(capacity_, other.rows());
  copy_outcome(other);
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
