#include "quadrobust/model/state_check.hpp"

#include <cmath>
#include <cstdio>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

std::string state_problem(const QuadrotorState& state) {
  // The closed loop asks this every step: the healthy case is one vectorised test.
  if (state.x.allFinite() && std::abs(state.x(7)) <= kPitchSingularityLimit) return {};
  static const char* const kNames[16] = {
      "position[0]", "position[1]", "position[2]", "velocity[0]", "velocity[1]", "velocity[2]",
      "euler[0] (roll)", "euler[1] (pitch)", "euler[2] (yaw)", "body_rates[0]", "body_rates[1]",
      "body_rates[2]", "rotor_speeds[0]", "rotor_speeds[1]", "rotor_speeds[2]", "rotor_speeds[3]"};
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(state.x(i))) {
      return std::string(kNames[i]) + " became " + format_value(state.x(i));
    }
  }
  if (std::abs(state.x(7)) > kPitchSingularityLimit) {
    char pitch[32];
    std::snprintf(pitch, sizeof pitch, "%.4f", state.x(7));
    return std::string("pitch ") + pitch +
           " rad reached the ZYX Euler-angle singularity (|pitch| > 1.56 rad)";
  }
  return {};
}

}  // namespace quadrobust
