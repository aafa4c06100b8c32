#include "quadrobust/sim/simulation_log.hpp"

#include <cstddef>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace quadrobust {

namespace {

/// Calls f(series, columns) for every per-step series of the log, so allocate() and
/// truncate() cannot disagree about which series exist.
template <typename F>
void for_each_series(SimulationLog& log, F&& f) {
  for (RowMatrix<3>* m : {&log.position, &log.reference_position, &log.velocity,
                          &log.reference_velocity, &log.euler, &log.euler_reference,
                          &log.body_rates, &log.euler_accelerations, &log.euler_estimate,
                          &log.euler_rate_estimate, &log.euler_acceleration_estimate,
                          &log.gyro_bias_estimate}) {
    f(*m, 3);
  }
  f(log.controls, 4);
  f(log.rotor_speeds, 4);
  f(log.disturbance, 6);
  f(log.disturbance_estimate, 6);
  f(log.attitude_covariance, 6);
  f(log.rate_covariance, 6);
  f(log.attitude_command, 4);
}

}  // namespace

namespace {
/// Maps the whole pages of [data, data + bytes) now, in one system call, instead of one
/// page fault per 4 KiB page when the loop first writes there. A 20 s log is ~13 MB, ~3000
/// pages: measured on the 2-core VM, the faults took ~12 ms of a ~70 ms run, inside the
/// hot loop; with the pre-fault the run's CPU time fell by 5-8 % (perf stat -r 30). Linux
/// >= 5.14 (MADV_POPULATE_WRITE); elsewhere, or if the call fails, pages fault in lazily
/// as before: only the timing differs, never the numbers.
void prefault(void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  static const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto first = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t begin = (first + page - 1) & ~(page - 1);
  const std::uintptr_t end = (first + bytes) & ~(page - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_POPULATE_WRITE);
#else
  (void)data;
  (void)bytes;
#endif
}
}  // namespace

void SimulationLog::allocate(long n) {
  time.resize(n);
  status.resize(n);
  allocation_iterations.resize(n);
  for_each_series(*this, [n](auto& m, int cols) {
    m.resize(n, cols);
    prefault(m.data(), sizeof(double) * static_cast<std::size_t>(m.size()));
  });
  prefault(time.data(), sizeof(double) * static_cast<std::size_t>(n));
  steps = 0;
}

void SimulationLog::truncate() {
  const long n = steps;
  time.conservativeResize(n);
  status.conservativeResize(n);
  allocation_iterations.conservativeResize(n);
  for_each_series(*this, [n](auto& m, int cols) { m.conservativeResize(n, cols); });
}

}  // namespace quadrobust
