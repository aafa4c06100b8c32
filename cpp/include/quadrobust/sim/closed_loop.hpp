#pragma once
// The closed-loop simulator: one whole run of a Scenario in C++, in the order of
// the data flow (ARCHITECTURE.md). Per control step k, t_k = k dt:
//
//   1. wind sample (held over the step); true state derivative at t_k
//   2. sensors: IMU (needs the true acceleration), position sensor
//   3. estimator -> position, velocity, world acceleration, attitude, rates
//   4. reference p_ref(t_k); true lumped disturbances (log, oracle)
//   5. acceleration DOB: D_hat = Q[a_meas - mu_applied], mu_applied = R(Theta_meas) e_z
//      U1(k-1) / m_n - g e_z: the realised thrust along the measured body axis
//   6. position controller -> U1 and reference angles; reference-angle filter
//   7. velocity DOB: D_hat = sQ[rates] - Q[U_applied(k-1)/I_n + Gamma]
//   8. sliding-mode attitude controller -> U2..U4
//   9. mixer (nominal model, prioritised desaturation) -> rotor speeds, realised U
//      (fed back to 5 and 7)
//  10. plant RK4 over [t_k, t_k+1] with D(t) at the stage times; divergence check
//
// The true lumped disturbance is what the nominal model misses, computed from the
// true state without noise: position D = a_true - (R(Theta_true) e_z U1(k-1)/m_n - g e_z),
// i.e. external forces and the parameter-error term; attitude
// D = Theta''_true - U_applied(k-1)/I_n - Gamma(true Euler rates). The oracle
// variant feeds exactly these forward; the observers estimate them.
//
// Why the realised thrust along the *measured* attitude, not the commanded mu: the
// commanded acceleration reaches the vehicle only through the attitude loop, whose
// lag (reference filter + attitude dynamics) would otherwise count as disturbance.
// A DOB that compensates that lag closes an inner loop Q (H - 1) around it, which we
// found unstable for every Q tried at the preset gains (runs diverged within 2-6 s).

#include "quadrobust/sim/scenario.hpp"
#include "quadrobust/sim/simulation_log.hpp"

namespace quadrobust {

/// A way to stop a run from outside (the Python binding's Ctrl-C): `poll(context)` is
/// called every kInterruptPollSteps steps, between steps; when it returns true the run
/// ends there with SimulationLog::interrupted set. A null poll is never called.
struct InterruptPoll {
  bool (*poll)(void* context) = nullptr;
  void* context = nullptr;
};
/// ~4 ms of a 1 kHz run at 1 M steps/s: prompt for a person, free for the loop.
inline constexpr long kInterruptPollSteps = 4096;

/// Runs the scenario to the end, to divergence (then the log ends there, with
/// diverged = true and the reason) or to an interrupt. Throws std::invalid_argument for
/// a bad scenario. The log keeps what Scenario.log_every / log_series say; its metrics
/// (SimulationLog::metrics) are computed over every step.
SimulationLog simulate(const Scenario& scenario, const InterruptPoll& interrupt = {});

}  // namespace quadrobust
