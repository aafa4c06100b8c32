#include "quadrobust/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/sim/simulation_log.hpp"

namespace quadrobust {

namespace {

constexpr const char* kOwner = "Scenario";
constexpr double kDeg = M_PI / 180.0;

void require_same(const char* field, double value, const char* source, double expected) {
  if (value != expected) {
    throw_invalid_field(kOwner, field, value,
                        std::string("equal ") + source + " (" + format_value(expected) +
                            "): every component must use the same nominal model");
  }
}

const char* tracking_name(TrackingMode mode) {
  switch (mode) {
    case TrackingMode::none: return "none";
    case TrackingMode::signal: return "signal";
    case TrackingMode::rotor_speed: return "rotor_speed";
  }
  return "?";
}

/// The tracking rules of a DOB slot (DobSettings.tracking): the loop's retune can never
/// meet a frequency the Q refuses, because both ends of the estimator's limits are
/// checked here (every rule of a thesis or notch Q on w0 is a lower bound, sigma < w0 or
/// i w0 - sigma > 0, or an upper one, N w0 + sigma below Nyquist).
void validate_tracking(const std::string& slot, const DobSettings& dob, double dt, bool tracking_supported) {
  if (dob.tracking == TrackingMode::none) return;
  const std::string prefix = std::string(kOwner) + "." + slot;
  const std::string name = tracking_name(dob.tracking);
  if (!tracking_supported) {
    throw std::invalid_argument(prefix + ".tracking ('" + name +
                                "') must be 'none': frequency tracking is implemented for the position DOB only");
  }
  if (dob.mode != DobMode::observer) {
    throw std::invalid_argument(prefix + ".tracking ('" + name + "') needs " + slot +
                                ".mode 'observer' (tracking retunes the observer's Q filter)");
  }
  if (dob.q.kind != QFilterKind::thesis && dob.q.kind != QFilterKind::notch) {
    throw std::invalid_argument(prefix + ".tracking ('" + name + "') needs " + slot + ".q.kind 'thesis' or " +
                                "'notch' (the kinds QFilter.retune moves); it is '" +
                                std::string(to_string(dob.q.kind)) + "'");
  }
  if (dob.q.n_bandpass < 1) {
    throw std::invalid_argument(prefix + ".tracking ('" + name + "') needs " + slot +
                                ".q.n_bandpass >= 1 (with 0 there is no band to move); it is " +
                                std::to_string(dob.q.n_bandpass));
  }
  if (!std::isfinite(dob.retune_threshold) || dob.retune_threshold < 0.0) {
    throw_invalid_field(kOwner, slot + ".retune_threshold", dob.retune_threshold, "be finite and >= 0 [rad/s]");
  }
  const bool signal = dob.tracking == TrackingMode::signal;
  const std::string est_field = slot + (signal ? ".signal_tracking" : ".rotor_speed_tracking");
  double low = 0.0, high = 0.0;
  try {
    if (signal) {
      dob.signal_tracking.validate_sampling(dt);
      low = dob.signal_tracking.min_frequency;
      high = dob.signal_tracking.max_frequency;
    } else {
      dob.rotor_speed_tracking.validate_sampling(dt);
      low = dob.rotor_speed_tracking.min_frequency;
      high = dob.rotor_speed_tracking.max_frequency;
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(kOwner) + "." + est_field + ": " + e.what());
  }
  for (const double w0 : {low, high}) {
    QFilterParams at = dob.q;
    at.fundamental = w0;
    try {
      at.validate_sampling(dt);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(kOwner) + "." + est_field + "." +
                                  (w0 == low ? "min_frequency" : "max_frequency") + " (" + format_value(w0) +
                                  " rad/s) is a fundamental " + slot + ".q cannot be retuned to: " + e.what());
    }
  }
}

void validate_dob(const char* field, const DobSettings& dob, double dt, bool tracking_supported) {
  if (dob.mode == DobMode::observer) {
    try {
      QFilter(dob.q, dt);  // the filter's own checks, including the ones that need dt
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(kOwner) + "." + field + ": " + e.what());
    }
  }
  validate_tracking(field, dob, dt, tracking_supported);
}

/// Runs a component's rule, prefixing its message with the scenario field it belongs to.
template <typename Rule>
void nested_rule(const char* field, Rule&& rule) {
  try {
    rule();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(kOwner) + "." + field + ": " + e.what());
  }
}

}  // namespace

AttitudeAllocatorParams analytical_allocation() {
  AttitudeAllocatorParams p;
  p.method = AllocationMethod::analytical;
  return p;
}

void set_position_bandwidth(PositionControllerParams& params, double bandwidth) {
  require_positive("set_position_bandwidth", "bandwidth", bandwidth);
  params.kp.setConstant(3.0 * bandwidth * bandwidth);
  params.kd.setConstant(3.0 * bandwidth);
  params.ki.setConstant(bandwidth * bandwidth * bandwidth);
}

long Scenario::steps() const {
  const double n = std::round(duration / dt);
  // Outside the validated range (validate() refuses it) the count is not representable.
  return n >= 0.0 && n <= static_cast<double>(kMaxSteps) ? static_cast<long>(n) : -1;
}

long Scenario::log_rows() const {
  const long n = steps();
  if (!log_series || n <= 0 || log_every < 1) return 0;
  return (n + log_every - 1) / log_every;  // k = 0, log_every, ... < n
}

double Scenario::log_bytes() const {
  return static_cast<double>(log_rows()) * static_cast<double>(SimulationLog::row_bytes());
}

void validate_flown_yaw(const ReferenceParams& reference, const char* where) {
  if (reference.kind != ReferenceKind::sampled) return;
  constexpr double kPi = 3.14159265358979323846;
  for (Eigen::Index i = 0; i < reference.sample_yaw.size(); ++i) {
    const double yaw = reference.sample_yaw(i);
    if (!(std::abs(yaw) <= kPi)) {
      throw_invalid_field(where, "sample_yaw[" + std::to_string(i) + "]", yaw,
                          "be within [-pi, pi] for the closed loop: the attitude loop compares "
                          "psi_r with the measured yaw, wrapped to (-pi, pi], so a reference "
                          "beyond it would turn the long way at the wrap");
    }
  }
}

void Scenario::validate() const {
  require_positive(kOwner, "duration", duration);
  // A control period outside [1 us, 50 ms] is no quadrotor's: at 1 MHz a second of flight
  // is a million steps of nothing new, and below 20 Hz the attitude loops (tens of rad/s)
  // cannot be sampled at all.
  require_in_range(kOwner, "dt", dt, kMinDt, kMaxDt);
  if (!(duration >= dt)) {
    throw_invalid_field(kOwner, "duration", duration, "be >= dt (" + format_value(dt) + " s)");
  }
  if (!(duration / dt <= static_cast<double>(kMaxSteps))) {
    throw_invalid_field(kOwner, "duration", duration,
                        "be at most " + format_value(static_cast<double>(kMaxSteps)) +
                            " steps of dt (" + format_value(dt) + " s), i.e. " +
                            format_value(static_cast<double>(kMaxSteps) * dt) +
                            " s: longer runs take hours of compute (split them)");
  }
  // RK4's error falls as h^4: at h = dt/100 (10 us at 1 kHz) it is far below round-off for
  // this plant, so more substeps only cost time (and 2 substeps + 1 stage samples a step).
  if (substeps < 1 || substeps > kMaxSubsteps) {
    throw_invalid_field(kOwner, "substeps", substeps,
                        "be within [1, " + std::to_string(kMaxSubsteps) + "]");
  }
  if (log_every < 1) throw_invalid_field(kOwner, "log_every", log_every, "be >= 1");
  require_nonnegative(kOwner, "metrics_window_start", metrics_window_start);
  require_positive(kOwner, "max_log_megabytes", max_log_megabytes);
  const double megabytes = log_bytes() / (1024.0 * 1024.0);
  if (megabytes > max_log_megabytes) {
    throw std::invalid_argument(
        std::string(kOwner) + ": the log of " + format_value(static_cast<double>(log_rows())) +
        " rows (duration " + format_value(duration) + " s / dt " + format_value(dt) +
        " s, every " + std::to_string(log_every) + " step(s)) needs " + format_value(megabytes) +
        " MiB, more than Scenario.max_log_megabytes (" + format_value(max_log_megabytes) +
        " MiB): keep every k-th step (Scenario.log_every = k), keep metrics only "
        "(Scenario.log_series = False), or raise the limit");
  }
  require_positive(kOwner, "max_position_error", max_position_error);
  if (!(max_tilt > 0.0 && max_tilt < 0.5 * M_PI)) {
    throw_invalid_field(kOwner, "max_tilt", max_tilt, "be within (0, pi/2)");
  }
  nominal.validate();
  parameter_error.validate();
  wind.validate();
  imu.validate();
  position_sensor.validate();
  estimator.validate();
  cascade.validate();
  position_control.validate();
  allocation.validate();
  reference_filter.validate();
  attitude_control.validate();
  nested_attitude.validate();
  reference.validate();
  require_same("imu.gravity", imu.gravity, "nominal.gravity", nominal.gravity);
  require_same("estimator.gravity", estimator.gravity, "nominal.gravity", nominal.gravity);
  require_same("cascade.gravity", cascade.gravity, "nominal.gravity", nominal.gravity);
  require_same("cascade.ekf.gravity", cascade.ekf.gravity, "nominal.gravity", nominal.gravity);
  require_same("allocation.gravity", allocation.gravity, "nominal.gravity", nominal.gravity);
  require_same("allocation.nominal_mass", allocation.nominal_mass, "nominal.mass", nominal.mass);
  require_same("position_control.gravity", position_control.gravity, "nominal.gravity",
               nominal.gravity);
  require_same("position_control.nominal_mass", position_control.nominal_mass, "nominal.mass",
               nominal.mass);
  const Eigen::Vector3d inertia = nominal.inertia();
  const char* inertia_fields[] = {"attitude_control.nominal_inertia[0]",
                                  "attitude_control.nominal_inertia[1]",
                                  "attitude_control.nominal_inertia[2]"};
  const char* nested_inertia_fields[] = {"nested_attitude.nominal_inertia[0]",
                                         "nested_attitude.nominal_inertia[1]",
                                         "nested_attitude.nominal_inertia[2]"};
  for (int i = 0; i < 3; ++i) {
    require_same(inertia_fields[i], attitude_control.nominal_inertia(i), "nominal.inertia()",
                 inertia(i));
    require_same(nested_inertia_fields[i], nested_attitude.nominal_inertia(i), "nominal.inertia()",
                 inertia(i));
  }
  // The rules that need the control period, for the components this scenario flies (so
  // validate() refuses what simulate() would, with the field's path).
  nested_rule("nominal", [&] { nominal.validate_integration_step(dt / substeps); });
  nested_rule("plant (parameter_error.apply(nominal))", [&] {
    const QuadrotorParams plant = parameter_error.apply(nominal);
    plant.validate();
    plant.validate_integration_step(dt / substeps);
  });
  // A rotor-locked fundamental is checked at the plant's top rotor speed.
  nested_rule("periodic", [&] {
    periodic.validate_sampling(dt / (2.0 * substeps), parameter_error.apply(nominal).rotor_speed_max);
  });
  nested_rule("sampled_disturbance", [&] { sampled_disturbance.validate(); });
  nested_rule("position_control", [&] { position_control.validate_sampling(dt); });
  nested_rule("reference_filter", [&] { reference_filter.validate_sampling(dt); });
  if (estimator_kind == EstimatorKind::cascade) {
    nested_rule("cascade", [&] { cascade.validate_sampling(dt); });
  } else {
    nested_rule("estimator", [&] { estimator.validate_sampling(dt); });
  }
  if (attitude_controller == AttitudeControllerKind::nested) {
    nested_rule("nested_attitude", [&] { nested_attitude.validate_sampling(dt); });
  } else {
    nested_rule("attitude_control", [&] { attitude_control.validate_sampling(dt); });
  }
  validate_dob("position_dob", position_dob, dt, true);
  validate_dob("attitude_dob", attitude_dob, dt, false);
  validate_flown_yaw(reference, "Scenario.reference");
  validate_events();
  if (attitude_controller != AttitudeControllerKind::nested && reference_filter.pass_through) {
    throw std::invalid_argument(
        "Scenario.reference_filter.pass_through must be False with the sliding-mode attitude "
        "controller: its law (eq 7.24-7.26) needs the reference's rate and acceleration, which "
        "only the filter gives");
  }
  if (attitude_controller == AttitudeControllerKind::nested) {
    // The nested loops of eq 6.26-6.31 reject attitude disturbances by acceleration
    // feedback; they have no input for a velocity-DOB estimate (chapter 6 has none).
    if (attitude_dob.mode != DobMode::none) {
      throw std::invalid_argument(
          "Scenario.attitude_dob.mode must be 'none' when Scenario.attitude_controller is 'nested' "
          "(the nested loops use acceleration feedback instead of the velocity DOB)");
    }
    if (reference_filter.pass_through && nested_attitude.feedforward) {
      throw std::invalid_argument(
          "Scenario.nested_attitude.feedforward must be False when "
          "Scenario.reference_filter.pass_through is True: an unfiltered reference has no rate "
          "or acceleration to feed forward (the pass-through gives zeros)");
    }
    if (nested_attitude.k_lambda > 0.0 && estimator_kind != EstimatorKind::cascade) {
      throw std::invalid_argument(
          "Scenario.estimator_kind must be 'cascade' when Scenario.nested_attitude.k_lambda (" +
          format_value(nested_attitude.k_lambda) +
          ") > 0: acceleration feedback needs the estimated Euler accelerations of the KF");
    }
  }
}

// ---- Presets: every number the thesis leaves open, chosen once ---------------------
//
// Vehicle: Table 8.1 (QuadrotorParams defaults) with the drag acting 5 cm above the
// centre of mass, so gusts also disturb the attitude (thesis Fig 8.2/8.23).
// Plant: 15 % heavier than the nominal model (thesis section 8: 15 % mass uncertainty).
// Wind: MIL-F-8785C light turbulence at 10 m (W20 = 15 kn = 7.7 m/s) advected by a
//   mean wind of the same speed along world +X.
// Periodic: eq 8.1 on X, Y, Z and eq 8.2 on phi, theta, psi.
// Sensors: PX4-SITL-like IMU noise (ImuParams defaults) with constant biases
//   accel [0.05, -0.04, 0.08] m/s^2, gyro [0.01, -0.008, 0.005] rad/s; position sensor
//   0.01 m per sample; attitude 0.002 rad per sample with bias [0.003, -0.002, 0] rad.
// Position loop: triple pole at -2 rad/s (kp 12, kd 6, ki 8), psi* = 3.5 deg, tilt <= 30 deg.
// Reference-angle filter: 10 rad/s (5x the position loop), critically damped.
// Estimator: position/velocity observer bandwidth 10 rad/s (5x the position loop).
// Attitude SMC: see sliding_mode_attitude.hpp defaults.
// DOBs: position Q cut-off 10 rad/s, attitude Q cut-off 30 rad/s; the band-pass bank at
//   the harmonics of eq 8.1 (w0 = 15 rad/s) and eq 8.2 (w0 = 30 pi rad/s), N = 5,
//   2 sigma = 30 rad/s; band 1 of the position bank would start at 15 - 15 = 0 rad/s, so
//   its lower corner is floored at 1 rad/s (QFilterParams.lower_corner_floor).
// Run: 20 s at 1 kHz, RK4 with one sub-step.
Scenario Scenario::hover() {
  Scenario s;
  s.nominal = QuadrotorParams{};
  s.nominal.center_of_pressure_height = 0.05;
  s.parameter_error.mass_scale = 1.15;

  s.wind.turbulence_enabled = true;
  s.wind.turbulence = DrydenParams::light(10.0);
  s.wind.mean_velocity = Eigen::Vector3d(s.wind.turbulence.wind_speed_at_20ft, 0.0, 0.0);
  s.periodic = PeriodicDisturbance::thesis();

  s.imu.gravity = s.nominal.gravity;
  s.imu.accel_bias = Eigen::Vector3d(0.05, -0.04, 0.08);
  s.imu.gyro_bias = Eigen::Vector3d(0.01, -0.008, 0.005);
  s.position_sensor.noise_std = Eigen::Vector3d::Constant(0.01);
  s.estimator.attitude_noise_std = 0.002;
  s.estimator.attitude_bias = Eigen::Vector3d(0.003, -0.002, 0.0);
  s.estimator.gravity = s.nominal.gravity;
  s.estimator.observer_bandwidth = 10.0;
  // The chapter 6 cascade, used when a run switches estimator_kind to 'cascade' (helix_af
  // does): same observer bandwidth, and the settings below (cascade_estimator.hpp).
  s.cascade.observer_bandwidth = s.estimator.observer_bandwidth;
  s.cascade.gravity = s.nominal.gravity;
  s.cascade.ekf.gravity = s.nominal.gravity;
  s.cascade.acceleration_aiding_bandwidth = 20.0;  // 10x the position loop; see cascade_estimator.hpp
  // The run starts level and at rest (a ground alignment): P0 of the angles 0.01 rad.
  // Accelerometer noise 2 m/s^2 covers what the aiding cannot remove (its lag in gusts
  // and manoeuvres); with the EKF default 0.5 the closed loop oscillated and diverged on
  // the helix (README, "Chapter 6 estimator in closed loop", lists the scan).
  s.cascade.ekf.initial_angle_std = 0.01;
  s.cascade.ekf.accel_noise_std = 2.0;

  s.position_control.nominal_mass = s.nominal.mass;
  s.position_control.gravity = s.nominal.gravity;
  s.position_control.yaw_reference = 3.5 * kDeg;
  s.position_control.max_tilt = 30.0 * kDeg;
  s.position_control.max_thrust =
      0.8 * 4.0 * s.nominal.thrust_factor * s.nominal.rotor_speed_max * s.nominal.rotor_speed_max;
  set_position_bandwidth(s.position_control, 2.0);
  s.reference_filter.natural_frequency = 10.0;
  s.reference_filter.damping = 1.0;
  s.attitude_control.nominal_inertia = s.nominal.inertia();
  s.nested_attitude.nominal_inertia = s.nominal.inertia();

  s.position_dob.mode = DobMode::observer;
  s.position_dob.q.kind = QFilterKind::thesis;
  s.position_dob.q.cutoff = 10.0;
  s.position_dob.q.fundamental = 15.0;
  s.position_dob.q.n_bandpass = 5;
  s.position_dob.q.bandwidth = 30.0;
  s.position_dob.q.lower_corner_floor = 1.0;
  s.attitude_dob.mode = DobMode::observer;
  s.attitude_dob.q.kind = QFilterKind::thesis;
  s.attitude_dob.q.cutoff = 30.0;
  s.attitude_dob.q.fundamental = 2.0 * M_PI * 15.0;
  s.attitude_dob.q.n_bandpass = 5;
  s.attitude_dob.q.bandwidth = 30.0;
  s.attitude_dob.q.lower_corner_floor = 1.0;

  s.reference.kind = ReferenceKind::hover;
  s.reference.center = Eigen::Vector3d(0.0, 0.0, 10.0);
  s.duration = 20.0;
  s.dt = 1e-3;
  s.substeps = 1;
  s.seed = 1;
  return s;
}

// Helix: the hover preset flying a circle of 2 m radius at 0.5 rad/s (1 m/s along the
// path) while climbing 0.2 m/s, about the hover point; the thesis gives no size.
Scenario Scenario::helix() {
  Scenario s = hover();
  s.reference.kind = ReferenceKind::helix;
  s.reference.radius = 2.0;
  s.reference.angular_rate = 0.5;
  s.reference.climb_rate = 0.2;
  return s;
}

// Figure-eight (ours): the hover preset flying the default lemniscate of Gerono about the
// hover point, one 20 s lap (peak 0.89 m/s, 0.42 m/s^2; reference_trajectory.hpp).
void Scenario::validate_events() const {
  const double speed_of_sound = DrydenParams::kSpeedOfSound;
  // The order the loop applies them in: by step, then by position in the list.
  std::vector<std::size_t> order(events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    const ScenarioEvent& e = events[i];
    const std::string where = "events[" + std::to_string(i) + "]";
    nested_rule(where.c_str(), [&] { e.validate(); });
    if (!(e.time < duration)) {
      throw std::invalid_argument(std::string(kOwner) + "." + where + ".time (" + format_value(e.time) +
                                  ") must be < Scenario.duration (" + format_value(duration) +
                                  " s): an event after the run's end never happens");
    }
    if (e.kind == EventKind::wind_step) {
      nested_rule(where.c_str(), [&] {
        WindParams check = wind;
        check.mean_velocity = e.wind_velocity;
        check.validate();
      });
    }
    if (e.kind == EventKind::discrete_gust && !(e.gust_amplitude.norm() < speed_of_sound)) {
      throw std::invalid_argument(std::string(kOwner) + "." + where + ".gust_amplitude (|V_m| = " +
                                  format_value(e.gust_amplitude.norm()) +
                                  " m/s) must be below the speed of sound (" + format_value(speed_of_sound) +
                                  " m/s)");
    }
    order[i] = i;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return event_step(events[a]) < event_step(events[b]); });
  // Each mass change must leave a plant the loop can fly (positive mass within
  // ParameterError's scale range, an integration step that stays stable).
  ParameterError error = parameter_error;
  for (std::size_t i : order) {
    const ScenarioEvent& e = events[i];
    if (e.kind != EventKind::mass_change) continue;
    const std::string where = "events[" + std::to_string(i) + "].mass_change";
    const double mass = error.mass_scale * nominal.mass + e.mass_change;
    if (!(mass > 0.0)) {
      throw std::invalid_argument(std::string(kOwner) + "." + where + " (" + format_value(e.mass_change) +
                                  " kg) leaves a true mass of " + format_value(mass) +
                                  " kg at t = " + format_value(e.time) + " s; it must stay > 0");
    }
    error.mass_scale = mass / nominal.mass;
    nested_rule(where.c_str(), [&] {
      error.validate();
      const QuadrotorParams plant = error.apply(nominal);
      plant.validate();
      plant.validate_integration_step(dt / substeps);
    });
  }
}

double first_step_index(double time, double dt) { return std::ceil(time / dt - 1e-6); }

long Scenario::event_step(const ScenarioEvent& event) const {
  const double k = first_step_index(event.time, dt);  // validate(): time < duration, no overflow
  return k <= 0.0 ? 0L : static_cast<long>(k);
}

// Ours: the hover preset with a motor fault (issue 13): 30 % of rotor 0's thrust and drag
// torque lost at 8 s, after the metrics window's start-up transient (5 s), with 12 s left
// to recover. The README's fault table reports how each DOB variant rides it out.
Scenario Scenario::hover_motor_fault() {
  Scenario s = hover();
  s.events.push_back(ScenarioEvent::rotor_fault(8.0, 0, 0.7));
  return s;
}

namespace {

/// The hover preset with one harmonic series (eq 8.1's ten unit harmonics) on the position
/// channels only, in place of eq 8.1/8.2.
Scenario hover_with_position_series(const HarmonicSeries& series) {
  Scenario s = Scenario::hover();
  Vector6d position_channels;
  position_channels << 1.0, 1.0, 1.0, 0.0, 0.0, 0.0;
  s.periodic = PeriodicDisturbance{};
  s.periodic.add_series(series, position_channels);
  return s;
}

}  // namespace

// Ours (issue 14): eq 8.1 on the position channels only, its fundamental ramping from
// 12 to 20 rad/s over the 20 s run (w0 = 15 rad/s is passed at 7.5 s); the attitude
// channels' eq 8.2 term is left out so that the drifting one is what the DOBs face.
Scenario Scenario::hover_drifting() {
  return hover_with_position_series(
      HarmonicSeries{12.0, std::vector<double>(10, 1.0), {}, FundamentalSchedule::ramp(20.0, 0.0, 20.0)});
}

// Ours (issue 14): eq 8.1's harmonics on the position channels at w0 = 0.05 x the mean
// true rotor speed (15.0 rad/s at this vehicle's hover speed of 300 rad/s): a stand-in
// for propeller and motor imbalance, whose frequency follows the rotors through a fault,
// a payload or a manoeuvre.
Scenario Scenario::hover_rotor_locked() {
  return hover_with_position_series(
      HarmonicSeries{1.0, std::vector<double>(10, 1.0), {}, FundamentalSchedule::rotor_locked(0.05)});
}

Scenario Scenario::figure_eight() {
  Scenario s = hover();
  s.reference.kind = ReferenceKind::lemniscate;
  return s;
}

// Chapter 6 helix (thesis section 8.1, Tables 8.2-8.3): the same vehicle, helix, gusts,
// sensors and mass error as helix(), without the eq 8.1/8.2 periodic terms (section 8.1
// names only the Dryden disturbances). Flown by the chapter 6 stack:
//  - estimator: the EKF + KF cascade as configured in hover() (noise levels from the
//    ImuParams above; see cascade_estimator.hpp), position observer as before, tilt
//    aided by a position-only acceleration estimate (w_a = 20 rad/s, 10x the position
//    loop): without it the thesis's accelerometer model lets the closed loop oscillate
//    and diverge (cascade_estimator.hpp explains why);
//  - reference angles: SLSQP on eq 5.1-5.7 (AttitudeAllocatorParams defaults: bounds and
//    rate limits documented in attitude_allocator.hpp), yaw held at psi* by its weight;
//  - attitude: nested loops with acceleration feedback (NestedAttitudeParams defaults);
//  - position: the same PID with the classical acceleration DOB, Q = g/(s + g), g = 10 rad/s.
Scenario Scenario::helix_af() {
  Scenario s = helix();
  s.periodic = PeriodicDisturbance{};
  s.estimator_kind = EstimatorKind::cascade;
  s.allocation = AttitudeAllocatorParams{};
  s.allocation.method = AllocationMethod::slsqp;
  s.allocation.nominal_mass = s.nominal.mass;
  s.allocation.gravity = s.nominal.gravity;
  s.attitude_controller = AttitudeControllerKind::nested;
  s.position_dob.mode = DobMode::observer;
  s.position_dob.q.kind = QFilterKind::thesis;
  s.position_dob.q.n_bandpass = 0;
  s.attitude_dob.mode = DobMode::none;
  return s;
}

}  // namespace quadrobust
