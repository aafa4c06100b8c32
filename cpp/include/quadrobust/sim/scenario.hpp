#pragma once
// Everything one closed-loop run needs: plant and nominal model, disturbances,
// sensors, estimator, controllers, observers, reference, duration and seed.
//
// The presets hover() and helix() are the thesis's section 8.2 experiments:
// Dryden gusts + eq 8.1 on position + eq 8.2 on attitude + sensor noise and
// biases + 15 % mass error, flown by the chapter 7 stack (analytical reference
// angles, sliding-mode attitude control with the velocity DOB). helix_af() is the
// section 8.1 experiment: the chapter 6 stack (EKF + KF cascade, SLSQP reference
// angles, nested angle/rate/acceleration loops, classical acceleration DOB) on the
// helix under gusts, noise, biases and mass error, without the periodic terms. Every number the thesis does not give is chosen in
// scenario.cpp, once, and is the same for every DOB variant (README "Scenario
// presets" lists them).

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "quadrobust/control/attitude_allocator.hpp"
#include "quadrobust/control/nested_attitude_controller.hpp"
#include "quadrobust/control/position_controller.hpp"
#include "quadrobust/control/reference_angle_filter.hpp"
#include "quadrobust/control/sliding_mode_attitude.hpp"
#include "quadrobust/environment/periodic_disturbance.hpp"
#include "quadrobust/environment/sampled_disturbance.hpp"
#include "quadrobust/environment/wind_field.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"
#include "quadrobust/estimation/pass_through_estimator.hpp"
#include "quadrobust/filters/q_filter.hpp"
#include "quadrobust/model/quadrotor_params.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"
#include "quadrobust/sensors/imu.hpp"
#include "quadrobust/sensors/position_sensor.hpp"
#include "quadrobust/sim/reference_trajectory.hpp"
#include "quadrobust/sim/run_metrics.hpp"
#include "quadrobust/sim/scenario_event.hpp"

namespace quadrobust {

/// What feeds the "-D_hat" term of a control law.
enum class DobMode {
  none,      ///< no disturbance compensation
  observer,  ///< the disturbance observer with Q filter `q`
  oracle,    ///< the exact lumped disturbance from the true state (the best any observer could do)
};

/// Which estimator the controllers fly on.
enum class EstimatorKind {
  pass_through,  ///< attitude = truth + noise + bias, rates = gyro (PassThroughEstimator; chapter 7 runs)
  cascade,       ///< EKF (attitude, gyro bias) + rate/acceleration KF of section 6.2.1 (CascadeEstimator)
};

/// Which attitude controller turns the reference angles into torques.
enum class AttitudeControllerKind {
  sliding_mode,  ///< eq 7.23-7.26 with the velocity DOB (chapter 7)
  nested,        ///< angle PID / rate PI / acceleration PI loops, eq 6.26-6.31 (chapter 6)
};

/// Allocation settings of a scenario with the analytical method (eq 6.12-6.14 inside
/// PositionController, psi fixed at position_control.yaw_reference): what the chapter 7
/// presets and a default-constructed Scenario use.
AttitudeAllocatorParams analytical_allocation();

/// Whether (and from what) a DOB slot's Q filter follows the periodic disturbance's
/// fundamental online (issue 14; the loop's side is documented in closed_loop.hpp,
/// "Frequency tracking").
enum class TrackingMode {
  none,         ///< the Q keeps q.fundamental (every run before issue 14)
  signal,       ///< SignalFrequencyEstimator on a parallel classical DOB's estimate
  rotor_speed,  ///< RotorSpeedFrequencyEstimator on the true rotor speeds x a known ratio
};

struct DobSettings {
  DobMode mode = DobMode::observer;
  QFilterParams q{};
  /// none | signal | rotor_speed. Not none: needs mode 'observer' and q.kind 'thesis' or
  /// 'notch' (the kinds QFilter::retune moves); position DOB only for now.
  TrackingMode tracking = TrackingMode::none;
  /// tracking 'signal': the estimator, fed with a classical DOB's estimate (channels X, Y, Z).
  /// Its [min_frequency, max_frequency] must be frequencies q can be retuned to.
  SignalFrequencyEstimatorParams signal_tracking{};
  /// tracking 'rotor_speed': w0 = ratio x mean rotor speed; its limits as signal_tracking's.
  RotorSpeedFrequencyEstimatorParams rotor_speed_tracking{};
  /// [rad/s] >= 0: the Q is retuned only when the estimate moved by more than this from
  /// the frequency it is tuned to (a retune costs ~1-3 us; 0 = every step it moved).
  double retune_threshold = 0.05;
};

struct Scenario {
  QuadrotorParams nominal{};             ///< the model the controllers and observers believe
  ParameterError parameter_error{};      ///< plant = parameter_error.apply(nominal)
  WindParams wind{};                     ///< mean wind + Dryden gusts
  PeriodicDisturbance periodic{};        ///< D(t) added at the RK4 stage times
  /// The user's own six-channel series, added to `periodic` at the RK4 stage times
  /// (linear between samples, zero outside them; empty: none).
  SampledDisturbanceParams sampled_disturbance{};
  ImuParams imu{};
  PositionSensorParams position_sensor{};
  EstimatorKind estimator_kind = EstimatorKind::pass_through;
  PassThroughEstimatorParams estimator{};  ///< used when estimator_kind is pass_through
  CascadeEstimatorParams cascade{};        ///< used when estimator_kind is cascade
  PositionControllerParams position_control{};
  ReferenceAngleFilterParams reference_filter{};
  /// How (phi_r, theta_r, psi_r, U1) follow from the position loop's mu: 'analytical'
  /// takes PositionController's closed form (its tilt/thrust limits apply); 'slsqp' and
  /// 'fast' solve the chapter 5 problem with these bounds and rate limits.
  AttitudeAllocatorParams allocation = analytical_allocation();
  AttitudeControllerKind attitude_controller = AttitudeControllerKind::sliding_mode;
  SlidingModeParams attitude_control{};    ///< used when attitude_controller is sliding_mode
  NestedAttitudeParams nested_attitude{};  ///< used when attitude_controller is nested
  DobSettings position_dob{};            ///< acceleration-based DOB (eq 7.9-7.11)
  DobSettings attitude_dob{};            ///< velocity-based DOB (eq 7.24-7.26)
  ReferenceParams reference{};
  /// Timed changes applied by the loop at their step: rotor faults, payload changes, wind
  /// steps, discrete gusts, sensor dropouts (scenario_event.hpp). Empty in every preset
  /// but hover_motor_fault().
  std::vector<ScenarioEvent> events;
  double duration = 20.0;                ///< [s] > 0, at most kMaxSteps steps
  double dt = 1e-3;                      ///< control period [s], in [kMinDt, kMaxDt]
  int substeps = 1;                      ///< RK4 steps per control period, 1 .. kMaxSubsteps
  std::uint64_t seed = 1;                ///< one seed; every component derives its own stream
  double max_position_error = 50.0;      ///< [m] a larger |p - p_ref| ends the run as diverged
  double max_tilt = 1.4;                 ///< [rad] a larger |roll| or |pitch| ends the run as diverged
  /// What the log keeps. The metrics (RMS/max errors, hover areas) are computed in the
  /// loop on every step over t >= metrics_window_start, whatever is kept.
  int log_every = 1;                     ///< keep the rows of steps k = 0, log_every, 2 log_every, ... (>= 1)
  bool log_series = true;                ///< false: metrics only, no series (memory independent of duration)
  double metrics_window_start = kDefaultMetricsStart;  ///< [s] >= 0: leaves out the start-up transient
  double max_log_megabytes = 4096.0;     ///< [MiB] > 0: a longer log is refused before it is allocated

  /// Bounds of duration, dt and substeps, and why (scenario.cpp).
  static constexpr double kMinDt = 1e-6;       ///< [s] 1 MHz: beyond any flight controller's rate
  static constexpr double kMaxDt = 0.05;       ///< [s] 20 Hz: slower than any attitude loop can fly
  static constexpr long kMaxSteps = 10'000'000'000;  ///< ~3 h of compute at 1 M steps/s
  static constexpr int kMaxSubsteps = 100;     ///< RK4 at dt/100 is converged to round-off here

  /// Rows the log will hold (0 without series) and its size in bytes.
  long log_rows() const;
  double log_bytes() const;

  /// Throws std::invalid_argument naming the first bad field (nested: "Scenario.dt",
  /// or the component's own message, e.g. "QFilterParams.bandwidth (-3) must ...").
  void validate() const;

  /// Number of control steps, round(duration / dt).
  long steps() const;
  /// The step an event applies at: the first k with k dt >= event.time (within 1e-6 dt).
  long event_step(const ScenarioEvent& event) const;

  /// Thesis section 8.2.1: hover under gusts, eq 8.1/8.2, noise, biases, 15 % mass error.
  static Scenario hover();
  /// Thesis section 8.2.2: circular helix under the same disturbances.
  static Scenario helix();
  /// Ours (not in the thesis): the hover preset flying the default figure-eight
  /// (lemniscate of Gerono, half-width 2 m, one 20 s lap) under the same disturbances.
  static Scenario figure_eight();
  /// Ours (issue 14): hover with eq 8.1 on the position channels only, its fundamental
  /// ramping 12 -> 20 rad/s over 20 s (no attitude periodic term).
  static Scenario hover_drifting();
  /// Ours (issue 14): hover with eq 8.1's harmonics on the position channels at
  /// w0 = 0.05 x the mean true rotor speed (15 rad/s at hover).
  static Scenario hover_rotor_locked();
  /// Ours (not in the thesis): the hover preset in which rotor 0 (the mixer's first; the
  /// thesis's rotor 1) loses 30 % of its thrust and drag torque at t = 8 s.
  static Scenario hover_motor_fault();
  /// Thesis section 8.1 (Tables 8.2-8.3): the helix flown by the chapter 6 stack under
  /// gusts, noise, biases and 15 % mass error (no periodic disturbance).
  static Scenario helix_af();

 private:
  /// validate()'s rules for `events` (each event's own, its time within the run, every
  /// mass change leaving a flyable plant).
  void validate_events() const;
};

/// The index of the first control step k with k dt >= time, as a double (callers clamp it
/// to their range before converting): ceil(time / dt - 1e-6), so a time within 1e-6 dt of
/// a step time is that step's (t = 8.0 at dt = 1e-3 is step 8000, not 8001 for
/// 8.0 / 1e-3 = 8000.000000000001). Where events apply and where run_until stops.
double first_step_index(double time, double dt);

/// Position-loop PID gains from a bandwidth w [rad/s]: a triple closed-loop pole at -w
/// (kp = 3 w^2, kd = 3 w, ki = w^3). Used by the presets and the regime map.
void set_position_bandwidth(PositionControllerParams& params, double bandwidth);

/// The closed loop flies a sampled yaw reference (ReferenceParams.sample_yaw) only within
/// [-pi, pi]: the attitude loop compares psi_r with the measured yaw, which is wrapped to
/// (-pi, pi], so an unwrapped reference beyond it would turn the long way at the wrap.
/// Throws std::invalid_argument naming `where`.sample_yaw[i] otherwise.
void validate_flown_yaw(const ReferenceParams& reference, const char* where);

}  // namespace quadrobust
