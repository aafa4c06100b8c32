#pragma once
// Why a plant state can no longer be trusted, or an empty string if it can.

#include <string>

#include "quadrobust/model/quadrotor_state.hpp"

namespace quadrobust {

/// Pitch beyond which T(Theta) of eq 3.8 is treated as singular [rad] (89.4 deg).
inline constexpr double kPitchSingularityLimit = 1.56;

/// "" if the state is usable; otherwise which entry is non-finite, or that the
/// pitch reached the ZYX Euler singularity. Allocates only when it reports.
std::string state_problem(const QuadrotorState& state);

}  // namespace quadrobust
