#include "quadrobust/sim/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/rotations.hpp"
#include "quadrobust/model/state_check.hpp"

namespace quadrobust {

namespace {

constexpr const char* kOwner = "ClosedLoop";

const Scenario& validated(const Scenario& scenario) {
  scenario.validate();
  return scenario;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

// ---- where mu comes from: the two instantiations of the one step body ----

/// The fast path (simulate()): the position PID inside PositionController; nothing to
/// save, nothing called out of C++.
struct ClosedLoop::PidSource {
  static constexpr bool kExternal = false;
};

/// The components a step advances before mu is formed (sensors' and estimators' random
/// streams and filters, the acceleration DOB, the plant input's wind), copied so that a
/// throwing hook leaves the loop exactly as it was before that step.
struct ClosedLoop::PreControlState {
  WindField wind;
  Imu imu;
  PositionSensor position_sensor;
  std::optional<PassThroughEstimator> pass_through;
  std::optional<CascadeEstimator> cascade;
  std::optional<AccelerationDob> position_dob;
  std::optional<AccelerationDob> classical_position_dob;
  std::optional<SignalFrequencyEstimator> signal_tracker;
  std::optional<RotorSpeedFrequencyEstimator> rotor_tracker;
  double tuned_fundamental, fundamental_estimate;
  bool tracking_trusted;
  long retunes;
  PlantInput input;

  explicit PreControlState(const ClosedLoop& loop)
      : wind(loop.wind_), imu(loop.imu_), position_sensor(loop.position_sensor_),
        pass_through(loop.pass_through_), cascade(loop.cascade_), position_dob(loop.position_dob_),
        classical_position_dob(loop.classical_position_dob_), signal_tracker(loop.signal_tracker_),
        rotor_tracker(loop.rotor_tracker_), tuned_fundamental(loop.tuned_fundamental_),
        fundamental_estimate(loop.fundamental_estimate_), tracking_trusted(loop.tracking_trusted_),
        retunes(loop.retunes_), input(loop.input_) {}
  void restore(ClosedLoop& loop) {
    loop.wind_ = std::move(wind);
    loop.imu_ = std::move(imu);
    loop.position_sensor_ = std::move(position_sensor);
    loop.pass_through_ = std::move(pass_through);
    loop.cascade_ = std::move(cascade);
    loop.position_dob_ = std::move(position_dob);
    loop.classical_position_dob_ = std::move(classical_position_dob);
    loop.signal_tracker_ = std::move(signal_tracker);
    loop.rotor_tracker_ = std::move(rotor_tracker);
    loop.tuned_fundamental_ = tuned_fundamental;
    loop.fundamental_estimate_ = fundamental_estimate;
    loop.tracking_trusted_ = tracking_trusted;
    loop.retunes_ = retunes;
    loop.input_ = std::move(input);
  }
};

/// The slow path: the caller's function gives mu (the Python binding's controller).
struct ClosedLoop::HookSource {
  static constexpr bool kExternal = true;
  const PositionControlHook& hook;
  std::optional<PreControlState> saved;

  void save(const ClosedLoop& loop) { saved.emplace(loop); }
  Eigen::Vector3d mu(ClosedLoop& loop, const PositionControlInput& in) {
    Eigen::Vector3d value;
    try {
      value = hook(in);
    } catch (...) {
      saved->restore(loop);
      throw;
    }
    if (!value.allFinite()) {
      saved->restore(loop);
      throw std::invalid_argument(std::string(kOwner) + ".step: position_controller returned mu = [" +
                                  format_value(value.x()) + ", " + format_value(value.y()) + ", " +
                                  format_value(value.z()) + "] at t = " + format_value(in.time) +
                                  " s; it must be finite");
    }
    return value;
  }
};

// ---- construction ----

ClosedLoop::ClosedLoop(const Scenario& scenario, const InterruptPoll& interrupt)
    : construction_start_(std::chrono::steady_clock::now()),
      scenario_(validated(scenario)),
      interrupt_(interrupt),
      dt_(scenario_.dt),
      n_(scenario_.steps()),
      parameter_error_(scenario_.parameter_error),
      wind_mean_(scenario_.wind.mean_velocity),
      gust_intensity_(scenario_.wind.turbulence.wind_speed_at_20ft),
      reference_params_(scenario_.reference),
      plant_(scenario_.parameter_error.apply(scenario_.nominal)),
      mixer_(scenario_.nominal),
      nominal_inertia_(scenario_.nominal.inertia()),
      nominal_mass_(scenario_.nominal.mass),
      gravity_(scenario_.nominal.gravity),
      wind_(scenario_.wind, dt_, scenario_.seed),
      imu_(scenario_.imu, dt_, scenario_.seed),
      position_sensor_(scenario_.position_sensor, scenario_.seed),
      use_cascade_(scenario_.estimator_kind == EstimatorKind::cascade),
      position_controller_(scenario_.position_control, dt_),
      reference_filter_(scenario_.reference_filter, dt_),
      use_nested_(scenario_.attitude_controller == AttitudeControllerKind::nested),
      // D(t) on the grid of RK4 stage times, spacing h/2 = dt / (2 substeps).
      periodic_(scenario_.periodic, dt_ / (2.0 * scenario_.substeps), plant_.params().rotor_speed_max),
      periodic_constant_(scenario_.periodic.series().empty()),
      periodic_rotor_locked_(periodic_.needs_rotor_speed()),
      half_stage_(dt_ / (2.0 * scenario_.substeps)),
      stage_disturbance_(static_cast<std::size_t>(2 * scenario_.substeps + 1), periodic_.value()),
      metrics_(scenario_.metrics_window_start, scenario_.reference.kind == ReferenceKind::hover),
      log_every_(scenario_.log_every),
      next_logged_step_(scenario_.log_series ? 0 : -1) {
  const Scenario& sc = scenario_;
  if (use_cascade_) {
    cascade_.emplace(sc.cascade, dt_);
  } else {
    pass_through_.emplace(sc.estimator, dt_, sc.seed);
    // The chapter 7 estimator reads neither the magnetometer nor the compass: the IMU
    // skips them (their own noise streams, so accel and gyro are bit-identical).
    imu_.set_magnetic_outputs(false);
  }
  if (!sc.sampled_disturbance.empty()) sampled_.emplace(sc.sampled_disturbance);
  if (sc.allocation.method != AllocationMethod::analytical) allocator_.emplace(sc.allocation, dt_);
  if (use_nested_) {
    nested_.emplace(sc.nested_attitude, dt_);
  } else {
    sliding_mode_.emplace(sc.attitude_control, dt_);
  }
  if (sc.position_dob.mode == DobMode::observer) position_dob_.emplace(sc.position_dob.q, dt_);
  fundamental_estimate_ = std::numeric_limits<double>::quiet_NaN();
  tuned_fundamental_ = sc.position_dob.q.fundamental;
  tracking_ = position_dob_ ? sc.position_dob.tracking : TrackingMode::none;
  if (tracking_ != TrackingMode::none) {
    // The fallback: the classical DOB g/(s+g) at the slot's cut-off.
    QFilterParams classical;
    classical.kind = QFilterKind::binomial;
    classical.order = 1;
    classical.cutoff = sc.position_dob.q.cutoff;
    classical_position_dob_.emplace(classical, dt_);
    retune_threshold_ = sc.position_dob.retune_threshold;
    if (tracking_ == TrackingMode::signal) {
      signal_tracker_.emplace(sc.position_dob.signal_tracking, dt_);
    } else {
      rotor_tracker_.emplace(sc.position_dob.rotor_speed_tracking, dt_);
    }
  }
  if (sc.attitude_dob.mode == DobMode::observer) {
    attitude_dob_.emplace(sc.attitude_dob.q, nominal_inertia_, dt_);
  }

  // Start on the reference, level, at the reference yaw, with the nominal hover command.
  const PositionReference ref0 = evaluate_reference(sc.reference, 0.0);
  start_yaw_reference(sc.reference, 0.0);
  const double yaw0 = next_yaw_reference_;
  x_ = plant_.hover_state(ref0.position, yaw0);
  x_.velocity() = ref0.velocity;
  if (use_cascade_) {
    // The EKF starts at the true (level) attitude and a zero gyro-bias estimate: the
    // biases are what it has to find.
    cascade_->reset(ref0.position, ref0.velocity, Eigen::Vector3d(0.0, 0.0, yaw0));
    last_estimate_ = cascade_->estimate();
  } else {
    pass_through_->reset(ref0.position, ref0.velocity, sc.seed);
    last_estimate_ = pass_through_->estimate();
  }
  reference_filter_.reset(Eigen::Vector3d(0.0, 0.0, yaw0));
  applied_controls_ = Eigen::Vector4d(nominal_mass_ * gravity_, 0.0, 0.0, 0.0);
  if (allocator_) allocator_->reset(Eigen::Vector4d(0.0, 0.0, yaw0, nominal_mass_ * gravity_));
  applied_specific_thrust_ = gravity_;
  input_.rotor_speed_command = mixer_.allocate(applied_controls_).rotor_speeds;
  next_reference_ = ref0;
  command_ << 0.0, 0.0, yaw0, nominal_mass_ * gravity_;

  // The event schedule: by step, then by position in Scenario.events (validate() checked
  // each against the run). Everything a gust or dropout needs is reserved here.
  event_order_.resize(sc.events.size());
  for (std::size_t i = 0; i < sc.events.size(); ++i) event_order_[i] = i;
  std::stable_sort(event_order_.begin(), event_order_.end(), [&](std::size_t a, std::size_t b) {
    return sc.event_step(sc.events[a]) < sc.event_step(sc.events[b]);
  });
  event_steps_.reserve(sc.events.size());
  std::size_t gusts = 0;
  for (std::size_t i : event_order_) {
    event_steps_.push_back(sc.event_step(sc.events[i]));
    if (sc.events[i].kind == EventKind::discrete_gust) ++gusts;
  }
  active_gusts_.reserve(gusts);
  if (!event_steps_.empty()) next_event_step_ = event_steps_.front();

  // The whole run's log, once: stepping never allocates.
  log_.allocate(sc.log_rows());
  log_.log_every = sc.log_every;
  log_.dt = dt_;
  log_.hover_reference = sc.reference.kind == ReferenceKind::hover;
  done_ = n_ == 0;
  busy_seconds_ = seconds_since(construction_start_);
}

// ---- the step body ----

template <typename MuSource>
bool ClosedLoop::step_once(MuSource& source) {
  if constexpr (MuSource::kExternal) source.save(*this);
  const Scenario& sc = scenario_;
  const long k = k_;
  const double t = static_cast<double>(k) * dt_;
  // 1-2. environment and sensors at t_k
  input_.wind_velocity = wind_.step();
  // Dryden rotational gusts reach the plant through the drag at its rotor hubs.
  input_.hub_drag = wind_.rotational();
  input_.wind_angular_velocity = wind_.angular_velocity();
  if (wind_modified_) {
    // set_wind_mean / set_gust_intensity: the generator's sample, re-centred and rescaled.
    input_.wind_velocity = wind_mean_ + gust_scale_ * (input_.wind_velocity - sc.wind.mean_velocity);
    input_.wind_angular_velocity *= gust_scale_;
  }
  for (const ActiveGust& gust : active_gusts_) {
    input_.wind_velocity += discrete_gust_velocity(*gust.event, t - gust.event->time, gust.advection_speed);
  }
  Vector6d periodic_now = periodic_.value();  // grid point 2 S k
  if (sampled_) periodic_now += sampled_->at(t);  // the user's series joins D(t)
  const EulerTrig true_trig(x_.euler());  // shared by the derivative, IMU and truth terms
  const StateVector dx = plant_.derivative(x_.x, true_trig, input_, periodic_now);
  const ImuMeasurement imu_sample = imu_.sample(x_, dx, true_trig.rotation());
  Eigen::Vector3d measured_position = position_sensor_.sample(x_);
  // 3. estimate (a scheduled sensor dropout: the sensors keep sampling, so their streams
  // stay aligned; the estimator gets its own position, or no update at all)
  if (k < position_dropout_end_) {
    measured_position = use_cascade_ ? cascade_->estimate().position : pass_through_->estimate().position;
  }
  const StateEstimate& est =
      k < imu_dropout_end_ ? (use_cascade_ ? cascade_->estimate() : pass_through_->estimate())
      : use_cascade_       ? cascade_->update(imu_sample, measured_position)
                           : pass_through_->update(x_, imu_sample, measured_position);
  // 4. reference and the true lumped disturbances
  const PositionReference ref = next_reference_;
  const double yaw_reference = next_yaw_reference_;
  if (flies_reference_yaw_) position_controller_.set_yaw_reference(yaw_reference);
  const Eigen::Vector3d true_euler_rates = dx.segment<3>(6);  // T(Theta) omega, from the derivative
  const Eigen::Vector3d true_euler_accelerations =
      true_trig.euler_accelerations(x_.body_rates(), dx.segment<3>(9), true_euler_rates);
  Vector6d true_disturbance;
  // The thrust realised over the last step acts along the body z axis of the attitude
  // the vehicle actually has, so that is where the nominal model puts it: the lumped
  // disturbance is then external forces and parameter error, not attitude-tracking lag.
  Eigen::Vector3d nominal_acceleration_true = true_trig.body_z() * applied_specific_thrust_;
  nominal_acceleration_true.z() -= gravity_;
  true_disturbance.head<3>() = dx.segment<3>(3) - nominal_acceleration_true;
  true_disturbance.tail<3>() = true_euler_accelerations -
                               applied_controls_.tail<3>().cwiseQuotient(nominal_inertia_) -
                               attitude_coupling(true_euler_rates, nominal_inertia_);
  // 5-6. position loop
  Vector6d estimate = Vector6d::Zero();
  if (position_dob_) {
    Eigen::Vector3d applied_mu = est.thrust_axis * applied_specific_thrust_;
    applied_mu.z() -= gravity_;
    estimate.head<3>() = tracking_ == TrackingMode::none ? position_dob_->update(est.acceleration, applied_mu)
                                                         : tracked_position_estimate(est.acceleration, applied_mu);
  } else if (sc.position_dob.mode == DobMode::oracle) {
    estimate.head<3>() = true_disturbance.head<3>();
  }
  // 6b. reference angles and thrust: the closed form inside the position controller, or
  // the chapter 5 optimiser on the same mu. Either way the position integral's
  // anti-windup compares mu with what the chosen allocation realises (B(z)). A caller's
  // controller (the hook) replaces the PID's mu; the PID's integral is then left alone.
  Eigen::Vector4d command;
  bool position_saturated = false;
  int allocation_iterations = 0;
  bool allocation_fell_back = false;
  if constexpr (MuSource::kExternal) {
    PositionControlInput in;
    in.time = t;
    in.estimate = &est;
    in.disturbance_estimate = estimate.head<3>();
    in.reference = &ref;
    const Eigen::Vector3d mu = source.mu(*this, in);
    if (allocator_) {
      const AllocationResult a = allocator_->allocate(mu, yaw_reference);
      command = a.z;
      position_saturated = a.bound_active;
      allocation_iterations = a.iterations;
      allocation_fell_back = a.fell_back;
    } else {
      const PositionControlOutput pos = position_controller_.allocate(mu);
      command << pos.attitude_reference, pos.thrust;
      position_saturated = pos.saturated;
    }
  } else if (allocator_) {
    const Eigen::Vector3d mu =
        position_controller_.virtual_control(ref, est.position, est.velocity, estimate.head<3>());
    const AllocationResult a = allocator_->allocate(mu, yaw_reference);
    position_controller_.integrate(ref, est.position, mu, a.mu_applied);
    command = a.z;
    position_saturated = a.bound_active;
    allocation_iterations = a.iterations;
    allocation_fell_back = a.fell_back;
  } else {
    const PositionControlOutput pos =
        position_controller_.update(ref, est.position, est.velocity, estimate.head<3>());
    command << pos.attitude_reference, pos.thrust;
    position_saturated = pos.saturated;
  }
  const AttitudeReference att_ref = reference_filter_.update(command.head<3>());
  // 7-8. attitude loop
  if (attitude_dob_) {
    estimate.tail<3>() = attitude_dob_->update(est.euler_rates, applied_controls_.tail<3>(),
                                               attitude_coupling(est.euler_rates, nominal_inertia_));
  } else if (sc.attitude_dob.mode == DobMode::oracle) {
    estimate.tail<3>() = true_disturbance.tail<3>();
  }
  const Eigen::Vector3d torque =
      use_nested_ ? nested_->update(att_ref, est.euler, est.euler_rates, est.euler_accelerations).torque
                  : sliding_mode_->update(att_ref, est.euler, est.euler_rates, estimate.tail<3>()).torque;
  // 9. allocation to the rotors; the realised command goes back to the observers
  const Eigen::Vector4d requested(command(3), torque.x(), torque.y(), torque.z());
  const MixerOutput mix = mixer_.allocate_prioritized(requested);
  applied_controls_ = mix.realised_controls;
  if (use_nested_) {
    nested_->apply_realised_torque(applied_controls_.tail<3>());
  } else {
    sliding_mode_->apply_realised_torque(applied_controls_.tail<3>());
  }
  applied_specific_thrust_ = applied_controls_(0) / nominal_mass_;
  input_.rotor_speed_command = mix.rotor_speeds;

  if (periodic_rotor_locked_) {
    // w0 = ratio x the mean true rotor speed at t_k, held over the step's stages (step
    // 10); set here so that the log's fundamental_true is the w0 of this step
    periodic_.set_rotor_speed(x_.rotor_speeds().mean());
  }
  // the run's metrics on every step; the log's row only on the steps it keeps
  metrics_.add(t, x_.position(), ref.position, x_.euler(), att_ref.angle);
  if (k == next_logged_step_) {
    next_logged_step_ += log_every_;
    const long k_log = row_++;
    SimulationLog& log = log_;
    log.time(k_log) = t;
    log.position.row(k_log) = x_.position().transpose();
    log.reference_position.row(k_log) = ref.position.transpose();
    log.velocity.row(k_log) = x_.velocity().transpose();
    log.reference_velocity.row(k_log) = ref.velocity.transpose();
    log.euler.row(k_log) = x_.euler().transpose();
    log.euler_reference.row(k_log) = att_ref.angle.transpose();
    log.body_rates.row(k_log) = x_.body_rates().transpose();
    log.controls.row(k_log) = applied_controls_.transpose();
    log.rotor_speeds.row(k_log) = mix.rotor_speeds.transpose();
    log.rotor_thrust.row(k_log) =
        (plant_.params().thrust_factor * x_.rotor_speeds().cwiseAbs2().cwiseProduct(input_.rotor_efficiency))
            .transpose();
    log.disturbance.row(k_log) = true_disturbance.transpose();
    log.disturbance_estimate.row(k_log) = estimate.transpose();
    log.euler_accelerations.row(k_log) = true_euler_accelerations.transpose();
    log.euler_estimate.row(k_log) = est.euler.transpose();
    log.euler_rate_estimate.row(k_log) = est.euler_rates.transpose();
    log.euler_acceleration_estimate.row(k_log) = est.euler_accelerations.transpose();
    if (use_cascade_) {
      log.gyro_bias_estimate.row(k_log) = cascade_->gyro_bias().transpose();
      log.attitude_covariance.row(k_log) = cascade_->ekf_covariance_diagonal().transpose();
      log.rate_covariance.row(k_log) = cascade_->rate_covariance_diagonal().transpose();
    } else {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      log.gyro_bias_estimate.row(k_log).setConstant(nan);
      log.attitude_covariance.row(k_log).setConstant(nan);
      log.rate_covariance.row(k_log).setConstant(nan);
    }
    log.attitude_command.row(k_log) = command.transpose();
    log.fundamental_estimate(k_log) = fundamental_estimate_;
    log.fundamental_true(k_log) =
        periodic_constant_ ? std::numeric_limits<double>::quiet_NaN() : periodic_.fundamental(0);
    log.allocation_iterations(k_log) = allocation_iterations;
    log.status(k_log) = (position_saturated ? kStatusPositionSaturated : 0) |
                        (mix.saturated() ? kStatusRotorClipped : 0) |
                        (allocation_fell_back ? kStatusAllocationFallback : 0) |
                        (tracking_trusted_ ? kStatusTrackingLocked : 0);
  }
  if (allocation_fell_back) ++log_.allocation_fallbacks;
  log_.steps = k + 1;
  // What the properties show between steps (cheap copies of fixed-size vectors).
  last_estimate_ = est;
  true_disturbance_ = true_disturbance;
  disturbance_estimate_ = estimate;
  command_ = command;

  // 10. plant over [t_k, t_k+1]
  // D(t) at this step's RK4 stage times t + j h/2 (j = 0..2S) from the grid sampler;
  // the trigonometry of x is true_trig's.
  const double t_next = t + dt_;
  const int substeps = sc.substeps;
  if (!periodic_constant_) {
    stage_disturbance_[0] = periodic_now;
    for (int j = 1; j <= 2 * substeps; ++j) {
      stage_disturbance_[static_cast<std::size_t>(j)] = periodic_.advance();
    }
  }
  if (sampled_) {
    stage_disturbance_[0] = periodic_now;
    for (int j = 1; j <= 2 * substeps; ++j) {
      Vector6d& stage = stage_disturbance_[static_cast<std::size_t>(j)];
      if (periodic_constant_) stage = periodic_.value();
      stage += sampled_->at(t + j * half_stage_);
    }
  }
  const double half_stage = half_stage_;
  const Vector6d* const stages = stage_disturbance_.data();
  x_ = plant_.step(
      x_, input_, t, dt_, substeps,
      [&](double time) -> const Vector6d& {
        // Stage times are t + j h/2 up to rounding: j = nearest integer (>= 0 here).
        const long j = static_cast<long>((time - t) / half_stage + 0.5);
        return stages[std::clamp(j, 0L, 2L * substeps)];
      },
      &true_trig);
  k_ = k + 1;
  std::string problem = state_problem(x_);
  if (problem.empty()) {
    next_reference_ = evaluate_reference(reference_params_, t_next);  // also the next step's
    if (flies_reference_yaw_) next_yaw_reference_ = *evaluate_reference_yaw(reference_params_, t_next);
    const double error = (x_.position() - next_reference_.position).norm();
    if (error > sc.max_position_error) {
      problem = "position error " + format_value(error) + " m exceeds Scenario.max_position_error (" +
                format_value(sc.max_position_error) + " m)";
    } else if (std::abs(x_.euler().x()) > sc.max_tilt || std::abs(x_.euler().y()) > sc.max_tilt) {
      problem = "tilt (roll " + format_value(x_.euler().x()) + ", pitch " + format_value(x_.euler().y()) +
                " rad) exceeds Scenario.max_tilt (" + format_value(sc.max_tilt) + " rad)";
    }
  }
  if (!problem.empty()) {
    log_.diverged = true;
    log_.divergence_time = t_next;
    log_.message = "diverged at t = " + format_value(t_next) + " s (step " + std::to_string(k + 1) +
                   "): " + problem;
    return false;
  }
  return true;
}

Eigen::Vector3d ClosedLoop::tracked_position_estimate(const Eigen::Vector3d& measured_acceleration,
                                                      const Eigen::Vector3d& applied_mu) {
  const Eigen::Vector3d classical = classical_position_dob_->update(measured_acceleration, applied_mu);
  if (tracking_ == TrackingMode::signal) {
    fundamental_estimate_ = signal_tracker_->update(classical);
    tracking_trusted_ = signal_tracker_->locked();
  } else {
    // The true rotor speeds at t_k: the telemetry stand-in (file comment).
    fundamental_estimate_ = rotor_tracker_->update(x_.rotor_speeds());
    tracking_trusted_ = rotor_tracker_->in_range();
  }
  // Only trusted estimates move the Q, and only when they moved by more than the
  // threshold: a retune costs microseconds, a whole step about one (bench_tracking: on
  // the 12 -> 20 rad/s ramp 0.05 rad/s leaves ~550 retunes in 20 000 steps).
  if (tracking_trusted_ && std::abs(fundamental_estimate_ - tuned_fundamental_) > retune_threshold_) {
    position_dob_->retune(fundamental_estimate_);
    tuned_fundamental_ = fundamental_estimate_;
    ++retunes_;
  }
  const Eigen::Vector3d tracked = position_dob_->update(measured_acceleration, applied_mu);
  return tracking_trusted_ ? tracked : classical;
}

namespace {

/// Holds ClosedLoop::stepping_ for one step call; refuses a second, concurrent one.
class SteppingGuard {
 public:
  explicit SteppingGuard(std::atomic<bool>& flag) : flag_(flag) {
    if (flag_.exchange(true)) {
      throw std::logic_error(std::string(kOwner) +
                             ": a step call is already running on this loop (another thread, or the "
                             "position_controller calling back into it); one caller at a time");
    }
  }
  ~SteppingGuard() { flag_.store(false); }
  SteppingGuard(const SteppingGuard&) = delete;
  SteppingGuard& operator=(const SteppingGuard&) = delete;

 private:
  std::atomic<bool>& flag_;
};

}  // namespace

template <typename MuSource>
long ClosedLoop::advance(long n, MuSource& source, const InterruptPoll& interrupt) {
  require_not_done("step");
  if (n < 0) throw_invalid_field(kOwner, "n", static_cast<double>(n), "be >= 0");
  const SteppingGuard guard(stepping_);
  const auto start = std::chrono::steady_clock::now();
  const long first = k_;
  const long end = done_ ? k_ : k_ + std::min(n, n_ - k_);
  while (k_ < end) {
    // A scheduled event applies at the top of the step it is due in (one comparison per
    // step when none is due).
    if (k_ == next_event_step_) apply_due_events();
    if (!step_once(source)) {
      done_ = true;
      break;
    }
    // A request to stop (Ctrl-C in Python) is polled every few thousand steps, between
    // steps, so the log stays consistent: it ends at the last completed step.
    if (interrupt.poll != nullptr && k_ % kInterruptPollSteps == 0 && interrupt.poll(interrupt.context)) {
      log_.interrupted = true;
      log_.message = "interrupted at t = " + format_value(time()) + " s (step " + std::to_string(k_) +
                     " of " + std::to_string(n_) + ")";
      done_ = true;
      break;
    }
  }
  if (k_ == n_) done_ = true;
  busy_seconds_ += seconds_since(start);
  return k_ - first;
}

// ---- the public stepping ----

long ClosedLoop::step(long n) {
  PidSource source;
  return advance(n, source, interrupt_);
}

long ClosedLoop::step(long n, const InterruptPoll& interrupt) {
  PidSource source;
  return advance(n, source, interrupt);
}

long ClosedLoop::step(long n, const PositionControlHook& position_controller) {
  if (!position_controller) {
    throw std::invalid_argument(std::string(kOwner) + ".step: position_controller is empty; it must be callable");
  }
  HookSource source{position_controller, std::nullopt};
  const auto start = std::chrono::steady_clock::now();
  try {
    return advance(n, source, interrupt_);
  } catch (...) {
    busy_seconds_ += seconds_since(start);  // advance's own accounting was skipped
    throw;
  }
}

long ClosedLoop::run_until(double t) { return step(steps_until(t)); }

long ClosedLoop::steps_until(double t) const {
  if (!std::isfinite(t)) throw_invalid_field(kOwner, "t", t, "be finite");
  const double target = first_step_index(t, dt_);
  const long k_target = target <= 0.0 ? 0 : (target >= static_cast<double>(n_) ? n_ : static_cast<long>(target));
  return std::max(0L, k_target - k_);
}

long ClosedLoop::run() { return step(n_ - k_); }

// ---- the log ----

void ClosedLoop::finish_bookkeeping() {
  log_.metrics = metrics_.result();
  log_.steps = k_;
}

SimulationLog ClosedLoop::log() const {
  require_not_done("log");
  SimulationLog copy = SimulationLog::head(log_, row_);  // only the rows written so far
  copy.metrics = metrics_.result();
  copy.steps = k_;
  copy.wall_seconds = busy_seconds_;
  return copy;
}

SimulationLog ClosedLoop::release_log() {
  require_not_done("release_log");
  log_.truncate(row_);
  finish_bookkeeping();
  log_.wall_seconds = busy_seconds_;
  released_ = true;
  done_ = true;
  return std::move(log_);
}

// ---- setters between steps ----

void ClosedLoop::require_not_done(const char* what) const {
  if (released_) {
    throw std::logic_error(std::string(kOwner) + "." + what + ": the log was released (release_log)");
  }
  if (stepping_.load()) {
    throw std::logic_error(std::string(kOwner) + "." + what +
                           ": a step call is running on this loop (another thread, or the "
                           "position_controller calling back into it); call it between steps");
  }
}

void ClosedLoop::set_parameter_error(const ParameterError& parameter_error) {
  require_not_done("set_parameter_error");
  apply_parameter_error(parameter_error);
}

void ClosedLoop::apply_parameter_error(const ParameterError& parameter_error) {
  parameter_error.validate();
  const QuadrotorParams truth = parameter_error.apply(scenario_.nominal);
  truth.validate();
  // The plant's integration step must stay stable for the new inertia/motor (as at construction).
  truth.validate_integration_step(dt_ / scenario_.substeps);
  plant_ = Quadrotor(truth);
  parameter_error_ = parameter_error;
}

void ClosedLoop::set_wind_mean(const Eigen::Vector3d& mean_velocity) {
  require_not_done("set_wind_mean");
  WindParams check = scenario_.wind;
  check.mean_velocity = mean_velocity;
  check.validate();  // finite, below the speed of sound; names WindParams.mean_velocity
  wind_mean_ = mean_velocity;
  wind_modified_ = true;
}

void ClosedLoop::set_gust_intensity(double wind_speed_at_20ft) {
  require_not_done("set_gust_intensity");
  WindParams check = scenario_.wind;
  check.turbulence.wind_speed_at_20ft = wind_speed_at_20ft;
  check.validate();  // names DrydenParams.wind_speed_at_20ft and its range
  const double base = scenario_.wind.turbulence.wind_speed_at_20ft;
  if (!scenario_.wind.turbulence_enabled || !(base > 0.0)) {
    throw std::invalid_argument(std::string(kOwner) +
                                ".set_gust_intensity: wind_speed_at_20ft can only be changed in a scenario "
                                "with WindParams.turbulence_enabled and wind_speed_at_20ft > 0 (the gusts "
                                "are rescaled, they cannot appear from none); this one has turbulence_enabled = " +
                                std::string(scenario_.wind.turbulence_enabled ? "true" : "false") +
                                ", wind_speed_at_20ft = " + format_value(base));
  }
  gust_intensity_ = wind_speed_at_20ft;
  gust_scale_ = wind_speed_at_20ft / base;
  wind_modified_ = true;
}

void ClosedLoop::set_rotor_efficiency(int rotor, double efficiency) {
  require_not_done("set_rotor_efficiency");
  if (rotor < 0 || rotor > 3) throw_invalid_field(kOwner, "rotor", static_cast<double>(rotor), "be 0, 1, 2 or 3");
  if (!std::isfinite(efficiency) || !(efficiency > 0.0) || efficiency > 1.0) {
    throw_invalid_field(kOwner, "efficiency", efficiency, "be within (0, 1]");
  }
  input_.rotor_efficiency(rotor) = efficiency;
}

double ClosedLoop::periodic_fundamental(int series) const {
  if (series < 0 || series >= static_cast<int>(scenario_.periodic.series().size())) {
    throw_invalid_field(kOwner, "series", series,
                        "be a series index of Scenario.periodic (0.." +
                            std::to_string(static_cast<int>(scenario_.periodic.series().size()) - 1) + ")");
  }
  return periodic_.fundamental(series);
}

void ClosedLoop::apply_due_events() {
  const Scenario& sc = scenario_;
  while (next_event_ < event_order_.size() && event_steps_[next_event_] <= k_) {
    const std::size_t index = event_order_[next_event_];
    const ScenarioEvent& e = sc.events[index];
    switch (e.kind) {
      case EventKind::rotor_efficiency:
        input_.rotor_efficiency(e.rotor) = e.efficiency;
        break;
      case EventKind::mass_change: {
        // Relative to the mass flying now (a setter may have changed it since validate()
        // checked the schedule): a mass that is no longer flyable stops the step call with
        // the event named, and the event stays due.
        ParameterError error = parameter_error_;
        error.mass_scale = (error.mass_scale * nominal_mass_ + e.mass_change) / nominal_mass_;
        try {
          if (!(error.mass_scale > 0.0)) {
            throw_invalid_field("ParameterError", "mass_scale", error.mass_scale, "be > 0");
          }
          apply_parameter_error(error);
        } catch (const std::invalid_argument& problem) {
          throw std::invalid_argument(std::string(kOwner) + ": Scenario.events[" + std::to_string(index) +
                                      "] (mass_change " + format_value(e.mass_change) + " kg at t = " +
                                      format_value(e.time) + " s) cannot apply: " + problem.what());
        }
        break;
      }
      case EventKind::wind_step:
        wind_mean_ = e.wind_velocity;
        wind_modified_ = true;
        break;
      case EventKind::discrete_gust: {
        // Frozen in the air and carried past at the Dryden advection speed of the mean wind
        // blowing now (floored for calm air, as the gust model's).
        const Eigen::Vector2d horizontal = wind_mean_.head<2>();
        active_gusts_.push_back({&e, sc.wind.turbulence.advection_speed(horizontal.norm())});
        break;
      }
      case EventKind::sensor_dropout: {
        const double end = first_step_index(e.time + e.duration, dt_);
        const long end_step = end >= static_cast<double>(n_) ? n_ : static_cast<long>(end);
        long& until = e.sensor == DropoutSensor::imu ? imu_dropout_end_ : position_dropout_end_;
        until = std::max(until, end_step);
        break;
      }
    }
    ++next_event_;
  }
  next_event_step_ = next_event_ < event_steps_.size() ? event_steps_[next_event_] : LONG_MAX;
}

void ClosedLoop::start_yaw_reference(const ReferenceParams& reference, double t) {
  // A sampled reference with yaw samples turns psi*; otherwise it is the position
  // controller's fixed one.
  const std::optional<double> yaw = evaluate_reference_yaw(reference, t);
  flies_reference_yaw_ = yaw.has_value();
  next_yaw_reference_ = yaw.value_or(scenario_.position_control.yaw_reference);
}

void ClosedLoop::set_reference(const ReferenceParams& reference) {
  require_not_done("set_reference");
  reference.validate();
  validate_flown_yaw(reference, "set_reference(reference)");
  reference_params_ = reference;
  next_reference_ = evaluate_reference(reference_params_, time());
  start_yaw_reference(reference, time());
}

// ---- simulate() ----

SimulationLog simulate(const Scenario& scenario, const InterruptPoll& interrupt) {
  ClosedLoop loop(scenario, interrupt);
  loop.run();
  return loop.release_log();
}

}  // namespace quadrobust
