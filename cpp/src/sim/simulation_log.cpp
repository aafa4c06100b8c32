#include "quadrobust/sim/simulation_log.hpp"

namespace quadrobust {

void SimulationLog::allocate(long n) {
  time.resize(n);
  for (RowMatrix<3>* m : {&position, &reference_position, &velocity, &reference_velocity, &euler,
                          &euler_reference, &body_rates}) {
    m->resize(n, 3);
  }
  controls.resize(n, 4);
  rotor_speeds.resize(n, 4);
  disturbance.resize(n, 6);
  disturbance_estimate.resize(n, 6);
  status.resize(n);
  steps = 0;
}

void SimulationLog::truncate() {
  const long n = steps;
  time.conservativeResize(n);
  for (RowMatrix<3>* m : {&position, &reference_position, &velocity, &reference_velocity, &euler,
                          &euler_reference, &body_rates}) {
    m->conservativeResize(n, 3);
  }
  controls.conservativeResize(n, 4);
  rotor_speeds.conservativeResize(n, 4);
  disturbance.conservativeResize(n, 6);
  disturbance_estimate.conservativeResize(n, 6);
  status.conservativeResize(n);
}

}  // namespace quadrobust
