#pragma once
// The closed-loop simulator: a Scenario run in C++, in the order of the data flow
// (ARCHITECTURE.md). Per control step k, t_k = k dt:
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
//
// ClosedLoop holds the components of one run and advances it step by step; simulate()
// is ClosedLoop(scenario, interrupt).run(). There is one step body (closed_loop.cpp),
// a template on where mu comes from: the position PID (the fast path, what simulate()
// runs) or a caller's function (PositionControlHook, the slow path the Python binding
// uses). Between steps the caller may change what a real experiment would change: the
// parameter error (a payload), the wind, a rotor's efficiency (a motor fault), the
// reference. A scheduled event (Scenario.events, scenario_event.hpp) is one of these
// changes applied by the loop itself at the top of the step it is due in; a step without
// a due event pays one comparison for them (two more for a sensor dropout's window and
// one for an active discrete gust).
//
// Frequency tracking (issue 14; Scenario.position_dob.tracking, position DOB only). With
// tracking 'signal' or 'rotor_speed' the loop runs, at step 5, beside the position DOB
// (the "tracked" DOB, a thesis or notch Q):
//   - a classical AccelerationDob, Q = g/(s+g) with the slot's q.cutoff (binomial, order 1),
//     on the same input: the fallback, and in 'signal' mode the estimator's input;
//   - a frequency estimator: 'signal' a SignalFrequencyEstimator on the classical DOB's
//     three-axis estimate (not on the tracked DOB's own estimate: a Q tuned to the wrong
//     frequency shapes its estimate around that frequency, a circle that did not lock on
//     the thesis bank, helper H14c's measurement); 'rotor_speed' a
//     RotorSpeedFrequencyEstimator on the TRUE rotor speeds at t_k, standing for ESC
//     telemetry or an RPM sensor (what a rotor-locked disturbance really follows; the
//     commanded speeds would lead it by the motor lag), noise-free.
// Each step: classical = classical DOB update; w = estimator update; trusted = the
// signal estimator's locked() (lock detector, not resting on a limit) or the rotor
// estimator's in_range(); if trusted and |w - w_tuned| > position_dob.retune_threshold
// the tracked DOB's three filters are retuned to w (QFilter::retune: in place, output
// continuous, no allocation); then the tracked DOB updates (at its new tuning) and
// the loop feeds forward the tracked estimate if trusted, the classical one otherwise.
// While not trusted the tracked filters keep running at the last trusted frequency
// (q.fundamental before the first lock): they see the same input all along, so their
// state is warm when trust returns. The switch between the two estimates is a step in
// the feed-forward of the periodic part the tracked Q captures; the lock detector's
// hysteresis keeps it from chattering.
// Guard rails: the estimator's own limits ([min_frequency, max_frequency]; the signal
// estimate never leaves them, the rotor one is saturated to them and reported out of
// range), which Scenario::validate checks are fundamentals the Q accepts at both ends
// (so a retune never throws); the lock detector with warm-up and hysteresis; the retune
// threshold (a notch N = 5 retune costs ~2-3 us against ~1 us for a whole step).
// Logged: fundamental_estimate, fundamental_true, status bit kStatusTrackingLocked.

#include <atomic>
#include <chrono>
#include <climits>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "quadrobust/control/attitude_allocator.hpp"
#include "quadrobust/control/nested_attitude_controller.hpp"
#include "quadrobust/control/sliding_mode_attitude.hpp"
#include "quadrobust/environment/periodic_sampler.hpp"
#include "quadrobust/environment/sampled_disturbance.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"
#include "quadrobust/model/quadrotor.hpp"
#include "quadrobust/observers/acceleration_dob.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"
#include "quadrobust/observers/velocity_dob.hpp"
#include "quadrobust/sim/metrics_accumulator.hpp"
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

/// What a caller's position controller sees at step k (PositionControlHook).
struct PositionControlInput {
  double time = 0.0;                      ///< t_k [s]
  const StateEstimate* estimate = nullptr;  ///< the estimator's output at t_k
  /// D_hat of the position slot [m/s^2] (world): the acceleration DOB's estimate, the
  /// oracle's, or zero (position_dob.mode 'none'); use it or ignore it.
  Eigen::Vector3d disturbance_estimate = Eigen::Vector3d::Zero();
  const PositionReference* reference = nullptr;  ///< p_ref, v_ref, a_ref at t_k
};
/// Returns the virtual acceleration mu [m/s^2] (world) that replaces the position PID's
/// for that step; the allocation (closed form or optimiser) realises it as usual.
using PositionControlHook = std::function<Eigen::Vector3d(const PositionControlInput&)>;

class ClosedLoop {
 public:
  /// Validates the scenario (std::invalid_argument naming the field), builds every
  /// component and allocates the whole run's log, once (no allocation while stepping).
  explicit ClosedLoop(const Scenario& scenario, const InterruptPoll& interrupt = {});

  ClosedLoop(const ClosedLoop&) = delete;  // components hold references into scenario_
  ClosedLoop& operator=(const ClosedLoop&) = delete;

  /// Advances up to n >= 0 control steps; fewer when the run ends (its last step,
  /// divergence or an interrupt). Returns the steps taken.
  long step(long n = 1);
  /// As step(n), each step's mu from `position_controller` instead of the position PID
  /// (whose integral then stays as it is). Calls the function every step. If it throws,
  /// the step it was called in is undone (the components it had advanced are restored)
  /// and the exception propagates: the loop is as it was before that step, at time()
  /// (the function's own state, if it keeps any, is the caller's to mind). The restore
  /// costs a copy of the sensors, estimator and acceleration DOB per step: this path is
  /// for controllers under test, not for speed; simulate() never takes it.
  long step(long n, const PositionControlHook& position_controller);
  /// Steps until time() is the first step time k dt >= t (a t within 1e-6 dt of a step
  /// time counts as that step), or the run ended; never steps back. Returns the steps taken.
  long run_until(double t);
  /// Steps to the scenario's end (or divergence, or an interrupt).
  long run();
  /// As step(n) with `interrupt` polled instead of the constructor's, for this call only
  /// (the Python binding's Ctrl-C, whose poll lives on the calling thread's stack).
  long step(long n, const InterruptPoll& interrupt);
  /// The steps run_until(t) would take from here (0 if t is not ahead).
  long steps_until(double t) const;

  /// The log so far (rows written so far, metrics over the steps so far): a copy.
  SimulationLog log() const;
  /// Ends the run's bookkeeping and hands the log over (what simulate() returns); the
  /// loop cannot step afterwards.
  SimulationLog release_log();

  /// Setters between steps, each validated like the params (std::invalid_argument
  /// naming the field; nothing changes on error). They take effect from the next step.
  /// While a step call runs (another thread, or from inside the hook) they, log() and the
  /// step calls throw std::logic_error: one caller at a time.
  /// The plant becomes parameter_error.apply(nominal); its state (position, attitude,
  /// rates, rotor speeds) is kept. The controllers keep the nominal model.
  void set_parameter_error(const ParameterError& parameter_error);
  /// The mean wind [m/s] (world). The gust generator keeps its state, its frame (the
  /// scenario's mean heading) and its advection speed (the scenario's mean speed): the
  /// gusts continue, the mean shifts.
  void set_wind_mean(const Eigen::Vector3d& mean_velocity);
  /// The gust intensity as MIL-F-8785C's W20 [m/s] in [0, speed of sound): Dryden's
  /// sigmas are proportional to W20 at a fixed altitude, so the gusts (linear and
  /// rotational) are scaled by W20 / the scenario's W20, their filter state kept. Needs
  /// a scenario with turbulence enabled and W20 > 0 (gusts cannot appear from nothing).
  void set_gust_intensity(double wind_speed_at_20ft);
  /// Rotor `rotor` (0..3) keeps `efficiency` in (0, 1] of its thrust and drag torque at
  /// a given speed (a motor fault); the mixer keeps the nominal model.
  void set_rotor_efficiency(int rotor, double efficiency);
  /// A new reference, evaluated from the current time on (the clock is not restarted).
  void set_reference(const ReferenceParams& reference);

  /// t_k [s] of the next step (steps() * dt).
  double time() const { return static_cast<double>(k_) * dt_; }
  long steps() const { return k_; }
  long total_steps() const { return n_; }
  /// True when the run cannot step further: its end, divergence, an interrupt or release_log().
  bool done() const { return done_; }
  bool diverged() const { return log_.diverged; }
  bool interrupted() const { return log_.interrupted; }
  const std::string& message() const { return log_.message; }

  const QuadrotorState& state() const { return x_; }  ///< true state at time()
  /// The estimator's output of the last step (the initial estimate before any step).
  const StateEstimate& estimate() const { return last_estimate_; }
  const Vector6d& disturbance() const { return true_disturbance_; }             ///< true D of the last step
  const Vector6d& disturbance_estimate() const { return disturbance_estimate_; }  ///< fed-forward D_hat of the last step
  const Eigen::Vector4d& controls() const { return applied_controls_; }  ///< realised U of the last step
  const Eigen::Vector4d& rotor_speed_command() const { return input_.rotor_speed_command; }  ///< [rad/s]
  const Eigen::Vector4d& attitude_command() const { return command_; }  ///< [phi_r, theta_r, psi_r, U1]
  const PositionReference& reference() const { return next_reference_; }  ///< at time()
  const Eigen::Vector4d& rotor_efficiency() const { return input_.rotor_efficiency; }
  const ParameterError& parameter_error() const { return parameter_error_; }
  const Eigen::Vector3d& wind_mean() const { return wind_mean_; }
  double gust_intensity() const { return gust_intensity_; }
  const ReferenceParams& reference_params() const { return reference_params_; }
  const Scenario& scenario() const { return scenario_; }
  /// The true fundamental w0 [rad/s] of the periodic disturbance's series `series` (in
  /// Scenario.periodic.series order) at time(): what a frequency estimator tracks.
  double periodic_fundamental(int series) const;
  /// Position DOB frequency tracking (file comment): the estimate [rad/s] of the last
  /// step (NaN without tracking), whether it was trusted, the fundamental the tracked Q is
  /// tuned to now [rad/s] (q.fundamental without tracking) and the retunes so far.
  double fundamental_estimate() const { return fundamental_estimate_; }
  bool tracking_locked() const { return tracking_trusted_; }
  double tuned_fundamental() const { return tuned_fundamental_; }
  long position_dob_retunes() const { return retunes_; }
  /// The fundamental the position DOB's filters are designed at now [rad/s] (their
  /// QFilterParams; NaN without a position observer).
  double position_dob_filter_fundamental() const {
    return position_dob_ ? position_dob_->filter(0).params().fundamental
                         : std::numeric_limits<double>::quiet_NaN();
  }
  /// Scheduled events (Scenario.events) applied so far.
  long events_applied() const { return static_cast<long>(next_event_); }

 private:
  /// The components advanced before mu is formed, saved so that a throwing hook undoes
  /// its step.
  struct PreControlState;
  struct PidSource;
  struct HookSource;

  void require_not_done(const char* what) const;
  /// psi* from `reference` at time t (its yaw samples, or the fixed yaw_reference).
  void start_yaw_reference(const ReferenceParams& reference, double t);
  template <typename MuSource>
  long advance(long n, MuSource& source, const InterruptPoll& interrupt);
  /// One control step k -> k+1; false when the run ended in it (divergence).
  template <typename MuSource>
  bool step_once(MuSource& source);
  void finish_bookkeeping();
  /// Applies the scheduled events due at step k_ (the top of the step), in their order.
  void apply_due_events();
  /// Step 5 with tracking (file comment): the fed-forward position D_hat [m/s^2].
  Eigen::Vector3d tracked_position_estimate(const Eigen::Vector3d& measured_acceleration,
                                            const Eigen::Vector3d& applied_mu);
  /// set_parameter_error without the caller check (also what a mass_change event runs).
  void apply_parameter_error(const ParameterError& parameter_error);

  std::chrono::steady_clock::time_point construction_start_;  // first: times the validation too
  Scenario scenario_;  // the components below keep references into it (PeriodicSampler)
  InterruptPoll interrupt_;
  double busy_seconds_ = 0.0;  ///< construction plus stepping (the log's wall_seconds)
  double dt_;
  long n_;
  // What the setters change.
  ParameterError parameter_error_;
  Eigen::Vector3d wind_mean_;
  double gust_intensity_;
  double gust_scale_ = 1.0;
  bool wind_modified_ = false;  ///< a setter changed mean or intensity: step 1 remaps the sample
  ReferenceParams reference_params_;
  // Components.
  Quadrotor plant_;
  Mixer mixer_;  // the controllers allocate with the nominal b, d, l
  Eigen::Vector3d nominal_inertia_;
  double nominal_mass_, gravity_;
  WindField wind_;
  Imu imu_;
  PositionSensor position_sensor_;
  // Interchangeable components: the scenario picks one of each; the per-step dispatch is
  // one predictable branch.
  bool use_cascade_;
  std::optional<PassThroughEstimator> pass_through_;
  std::optional<CascadeEstimator> cascade_;
  PositionController position_controller_;
  std::optional<AttitudeAllocator> allocator_;
  ReferenceAngleFilter reference_filter_;
  bool use_nested_;
  std::optional<SlidingModeAttitudeController> sliding_mode_;
  std::optional<NestedAttitudeController> nested_;
  std::optional<AccelerationDob> position_dob_;
  std::optional<VelocityDob> attitude_dob_;
  // Frequency tracking of the position DOB (file comment).
  TrackingMode tracking_ = TrackingMode::none;
  std::optional<AccelerationDob> classical_position_dob_;  ///< fallback; the signal estimator's input
  std::optional<SignalFrequencyEstimator> signal_tracker_;
  std::optional<RotorSpeedFrequencyEstimator> rotor_tracker_;
  double retune_threshold_ = 0.0;    ///< [rad/s]
  double tuned_fundamental_ = 0.0;   ///< [rad/s] w0 the position DOB's Q is tuned to
  double fundamental_estimate_;      ///< [rad/s] last estimate (NaN without tracking)
  bool tracking_trusted_ = false;
  long retunes_ = 0;
  PeriodicSampler periodic_;
  bool periodic_constant_;  ///< without harmonic series D(t) is its constant offset: no grid
  bool periodic_rotor_locked_;  ///< a series' fundamental follows the true rotor speeds
  std::optional<SampledDisturbance> sampled_;  ///< Scenario.sampled_disturbance, when given
  double half_stage_;       ///< RK4 stage spacing dt / (2 substeps)
  std::vector<Vector6d> stage_disturbance_;
  // What one step hands the next.
  QuadrotorState x_;
  PlantInput input_;
  Eigen::Vector4d applied_controls_;
  double applied_specific_thrust_;  ///< U1 / m_n realised over the last step [m/s^2]
  PositionReference next_reference_;
  bool flies_reference_yaw_ = false;  // a sampled reference with yaw samples
  double next_yaw_reference_ = 0.0;  // psi* of the next step [rad]
  // Scheduled events: indices into scenario_.events in the order they apply, and their steps.
  std::vector<std::size_t> event_order_;
  std::vector<long> event_steps_;
  std::size_t next_event_ = 0;
  long next_event_step_ = LONG_MAX;  ///< the step of the next due event (LONG_MAX: none)
  /// A discrete gust that has started: its event and the advection speed it is carried at.
  struct ActiveGust {
    const ScenarioEvent* event;
    double advection_speed;
  };
  std::vector<ActiveGust> active_gusts_;  ///< capacity reserved for every gust event
  long position_dropout_end_ = 0;  ///< steps k below this have no position fix
  long imu_dropout_end_ = 0;       ///< steps k below this have no IMU sample
  // The last step's outputs (properties between steps).
  StateEstimate last_estimate_;
  Vector6d true_disturbance_ = Vector6d::Zero();
  Vector6d disturbance_estimate_ = Vector6d::Zero();
  Eigen::Vector4d command_ = Eigen::Vector4d::Zero();
  // Log and metrics.
  SimulationLog log_;
  MetricsAccumulator metrics_;
  long log_every_;
  long next_logged_step_;  ///< -1: no row is ever logged
  long row_ = 0;           ///< the next row of the log
  long k_ = 0;             ///< the next step
  bool done_ = false;
  bool released_ = false;
  /// Set while a step call runs: a second call (another thread, or the hook calling back
  /// into the loop) is refused with std::logic_error instead of racing the first.
  std::atomic<bool> stepping_{false};
};

/// Runs the scenario to the end, to divergence (then the log ends there, with
/// diverged = true and the reason) or to an interrupt. Throws std::invalid_argument for
/// a bad scenario. The log keeps what Scenario.log_every / log_series say; its metrics
/// (SimulationLog::metrics) are computed over every step. ClosedLoop(scenario, interrupt).run().
SimulationLog simulate(const Scenario& scenario, const InterruptPoll& interrupt = {});

}  // namespace quadrobust
