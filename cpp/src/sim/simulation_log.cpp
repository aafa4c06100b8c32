#include "quadrobust/sim/simulation_log.hpp"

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

void SimulationLog::allocate(long n) {
  time.resize(n);
  status.resize(n);
  allocation_iterations.resize(n);
  for_each_series(*this, [n](auto& m, int cols) { m.resize(n, cols); });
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
