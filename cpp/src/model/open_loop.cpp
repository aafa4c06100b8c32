#include "quadrobust/model/open_loop.hpp"

#include <stdexcept>
#include <string>

#include "quadrobust/common/divergence_error.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/state_check.hpp"

namespace quadrobust {

OpenLoopTrajectory simulate_open_loop(const Quadrotor& plant, const QuadrotorState& initial,
                                      const Eigen::Ref<const RowMatrix<4>>& controls, double dt,
                                      int substeps,
                                      const Eigen::Ref<const RowMatrix<3>>& wind_velocity,
                                      const Eigen::Ref<const RowMatrix<6>>& disturbance) {
  require_positive("simulate_open_loop", "dt", dt);
  if (substeps < 1) {
    throw_invalid_field("simulate_open_loop", "substeps", substeps, "be >= 1");
  }
  const Eigen::Index n = controls.rows();
  auto check_rows = [n](const char* field, Eigen::Index rows) {
    if (rows != 0 && rows != n) {
      throw std::invalid_argument("simulate_open_loop." + std::string(field) + " has " +
                                  std::to_string(rows) + " rows; it must have 0 (none) or " +
                                  std::to_string(n) + " (one per control row)");
    }
  };
  check_rows("wind_velocity", wind_velocity.rows());
  check_rows("disturbance", disturbance.rows());
  if (!controls.allFinite()) {
    throw std::invalid_argument("simulate_open_loop.controls must be finite");
  }
  if (const std::string problem = state_problem(initial); !problem.empty()) {
    throw std::invalid_argument("simulate_open_loop.initial state is unusable: " + problem);
  }

  OpenLoopTrajectory out;
  out.time.resize(n + 1);
  out.states.resize(n + 1, 16);
  out.realised_controls.resize(n, 4);
  out.clipped.resize(n, 4);
  QuadrotorState state = initial;
  out.time(0) = 0.0;
  out.states.row(0) = state.x.transpose();
  PlantInput input;
  for (Eigen::Index k = 0; k < n; ++k) {
    const MixerOutput mix = plant.mixer().allocate(controls.row(k).transpose());
    input.rotor_speed_command = mix.rotor_speeds;
    if (wind_velocity.rows()) input.wind_velocity = wind_velocity.row(k).transpose();
    if (disturbance.rows()) input.disturbance = disturbance.row(k).transpose();
    state = plant.step(state, input, dt, substeps);
    const double t = static_cast<double>(k + 1) * dt;
    if (const std::string problem = state_problem(state); !problem.empty()) {
      throw DivergenceError(t, static_cast<long>(k + 1), problem);
    }
    out.time(k + 1) = t;
    out.states.row(k + 1) = state.x.transpose();
    out.realised_controls.row(k) = mix.realised_controls.transpose();
    out.clipped.row(k) = mix.clipped.transpose();
  }
  return out;
}

}  // namespace quadrobust
