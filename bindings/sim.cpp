// Bindings for cpp/include/quadrobust/sim (and the observers and estimator it
// composes): Scenario, simulate, ClosedLoop, SimulationLog, metrics (references: reference.cpp).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <type_traits>

#include "enum_binding.hpp"
#include "params_binding.hpp"
#include "quadrobust/common/validation.hpp"
#include "quadrobust/estimation/pass_through_estimator.hpp"
#include "quadrobust/observers/acceleration_dob.hpp"
#include "quadrobust/observers/velocity_dob.hpp"
#include "quadrobust/sim/closed_loop.hpp"
#include "quadrobust/sim/metrics.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

const char* const kMetricKeys[6] = {"x", "y", "z", "phi", "theta", "psi"};

/// What the interrupt poll of simulate() leaves behind: the Python error a signal handler
/// raised (KeyboardInterrupt for Ctrl-C), to be raised once the run has returned.
struct SignalPoll {
  std::unique_ptr<py::error_already_set> error;
};

bool poll_python_signals(void* context) {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() == 0) return false;
  static_cast<SignalPoll*>(context)->error = std::make_unique<py::error_already_set>();
  return true;
}

/// The ident of Python's main thread (the only one whose runs take signals).
unsigned long main_thread_ident() {
  static const unsigned long ident =
      py::module_::import("threading").attr("main_thread")().attr("ident").cast<unsigned long>();
  return ident;
}

/// Runs `advance(interrupt)` (a ClosedLoop stepping call) with the GIL released and, on
/// Python's main thread, Ctrl-C polled as simulate() does; raises what a signal handler raised.
template <typename Advance>
long step_with_signals(Advance&& advance) {
  SignalPoll signals;
  InterruptPoll interrupt;
  if (PyThread_get_thread_ident() == main_thread_ident()) {
    interrupt.poll = &poll_python_signals;
    interrupt.context = &signals;
  }
  long taken = 0;
  {
    py::gil_scoped_release release;
    taken = advance(interrupt);
  }
  if (signals.error) {
    signals.error->restore();  // KeyboardInterrupt (or what the handler raised)
    throw py::error_already_set();
  }
  return taken;
}

/// The slow path: f(t, estimate dict, PositionReference) -> mu, called every step with the
/// GIL held (so Ctrl-C arrives as a KeyboardInterrupt raised inside f, which undoes that step).
long step_with_python_controller(ClosedLoop& loop, long n, const py::object& f) {
  if (!PyCallable_Check(f.ptr())) {
    throw py::type_error("ClosedLoop.step: position_controller must be callable, got " +
                         py::repr(f).cast<std::string>());
  }
  const PositionControlHook hook = [&f](const PositionControlInput& in) -> Eigen::Vector3d {
    const StateEstimate& e = *in.estimate;
    py::dict estimate;
    estimate["position"] = e.position;
    estimate["velocity"] = e.velocity;
    estimate["acceleration"] = e.acceleration;
    estimate["euler"] = e.euler;
    estimate["euler_rates"] = e.euler_rates;
    estimate["euler_accelerations"] = e.euler_accelerations;
    estimate["body_rates"] = e.body_rates;
    estimate["thrust_axis"] = e.thrust_axis;
    estimate["disturbance_estimate"] = in.disturbance_estimate;
    const py::object mu = f(in.time, estimate, *in.reference);
    try {
      return mu.cast<Eigen::Vector3d>();
    } catch (const py::cast_error&) {
      throw py::value_error("ClosedLoop.step: position_controller returned " + py::repr(mu).cast<std::string>() +
                            "; it must return mu, 3 floats [m/s^2]");
    }
  };
  return loop.step(n, hook);
}

py::dict metric_map(const std::array<double, 6>& values) {
  py::dict d;
  for (int i = 0; i < 6; ++i) d[kMetricKeys[i]] = values[static_cast<std::size_t>(i)];
  return d;
}

/// RunMetrics as plain Python values (the log's pickle state) and back.
py::dict metrics_state(const RunMetrics& m) {
  py::dict d;
  d["rms"] = metric_map(m.rms);
  d["max"] = metric_map(m.max);
  d["xy_hull_area"] = m.xy_hull_area;
  d["xy_ellipse_area"] = m.xy_ellipse_area;
  d["window_start"] = m.window_start;
  d["samples"] = m.samples;
  return d;
}

RunMetrics metrics_from_state(const py::dict& d) {
  RunMetrics m;
  for (const char* key : {"rms", "max", "xy_hull_area", "xy_ellipse_area", "window_start", "samples"}) {
    if (!d.contains(key)) {
      throw py::value_error(std::string("SimulationLog state: metrics lacks '") + key + "'");
    }
  }
  const auto rms = d["rms"].cast<py::dict>();
  const auto max = d["max"].cast<py::dict>();
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!rms.contains(kMetricKeys[i]) || !max.contains(kMetricKeys[i])) {
      throw py::value_error(std::string("SimulationLog state: metrics lacks '") + kMetricKeys[i] + "'");
    }
    m.rms[k] = rms[kMetricKeys[i]].cast<double>();
    m.max[k] = max[kMetricKeys[i]].cast<double>();
  }
  m.xy_hull_area = d["xy_hull_area"].cast<double>();
  m.xy_ellipse_area = d["xy_ellipse_area"].cast<double>();
  m.window_start = d["window_start"].cast<double>();
  m.samples = d["samples"].cast<long>();
  if (m.samples < 0) throw py::value_error("SimulationLog state: metrics.samples must be >= 0");
  return m;
}

/// Calls f(name, member pointer, docstring) for every per-step series of SimulationLog:
/// the attributes and the pickle state are generated from this one list.
template <typename F>
void for_each_log_series(F&& f) {
  f("time", &SimulationLog::time, "(N,) [s]");
  f("position", &SimulationLog::position, "(N, 3) true position [m]");
  f("reference_position", &SimulationLog::reference_position, "(N, 3) [m]");
  f("velocity", &SimulationLog::velocity, "(N, 3) true velocity [m/s]");
  f("reference_velocity", &SimulationLog::reference_velocity, "(N, 3) [m/s]");
  f("euler", &SimulationLog::euler, "(N, 3) true Euler angles [rad]");
  f("euler_reference", &SimulationLog::euler_reference, "(N, 3) filtered reference [rad]");
  f("body_rates", &SimulationLog::body_rates, "(N, 3) true body rates [rad/s]");
  f("controls", &SimulationLog::controls, "(N, 4) realised U1 [N], U2..U4 [N m]");
  f("rotor_speeds", &SimulationLog::rotor_speeds, "(N, 4) [rad/s]");
  f("rotor_thrust", &SimulationLog::rotor_thrust,
    "(N, 4) true thrust of each rotor over the step [N]: efficiency_i b omega_i^2 (a motor "
    "fault shows here)");
  f("disturbance", &SimulationLog::disturbance,
    "(N, 6) true lumped disturbance [m/s^2 x3 world, rad/s^2 x3]");
  f("disturbance_estimate", &SimulationLog::disturbance_estimate,
    "(N, 6) what the control laws fed forward");
  f("euler_accelerations", &SimulationLog::euler_accelerations, "(N, 3) true Euler accelerations [rad/s^2]");
  f("euler_estimate", &SimulationLog::euler_estimate, "(N, 3) estimated Euler angles [rad]");
  f("euler_rate_estimate", &SimulationLog::euler_rate_estimate, "(N, 3) estimated Euler rates [rad/s]");
  f("euler_acceleration_estimate", &SimulationLog::euler_acceleration_estimate,
    "(N, 3) estimated Euler accelerations [rad/s^2] (zero from the pass-through estimator)");
  f("gyro_bias_estimate", &SimulationLog::gyro_bias_estimate,
    "(N, 3) estimated gyro bias [rad/s] (NaN with the pass-through estimator)");
  f("attitude_covariance", &SimulationLog::attitude_covariance,
    "(N, 6) EKF covariance diagonal [rad^2 x3, (rad/s)^2 x3] (NaN without the EKF)");
  f("rate_covariance", &SimulationLog::rate_covariance,
    "(N, 6) rate KF covariance diagonal [(rad/s)^2 x3, (rad/s^2)^2 x3] (NaN without the KF)");
  f("attitude_command", &SimulationLog::attitude_command,
    "(N, 4) allocator output phi_r, theta_r, psi_r [rad], U1 [N], before the reference filter");
  f("fundamental_estimate", &SimulationLog::fundamental_estimate,
    "(N,) [rad/s] the position DOB's frequency estimate (position_dob.tracking; NaN without tracking)");
  f("fundamental_true", &SimulationLog::fundamental_true,
    "(N,) [rad/s] true fundamental of the periodic disturbance's first series at t_k (NaN without one)");
  f("allocation_iterations", &SimulationLog::allocation_iterations,
    "(N,) optimiser iterations (0 with the analytical allocation)");
  f("status", &SimulationLog::status,
    "(N,) bits: 1 a limit of the allocation acted (closed form: thrust/tilt; optimiser: a magnitude "
    "or rate bound), 2 a rotor clipped, 4 allocation fell back, 8 position DOB tracking trusted its "
    "frequency estimate (the retuned DOB's estimate was fed forward, not the classical fallback's)");
}

}  // namespace

void define_sim(py::module_& m) {
  auto dob_mode = bind_string_enum<DobMode>(m, "DobMode", "What feeds the -D_hat term of a control law.",
                            {{"none", DobMode::none, "no disturbance compensation"},
                             {"observer", DobMode::observer, "the disturbance observer with Q filter q"},
                             {"oracle", DobMode::oracle,
                              "the exact lumped disturbance from the true state (best possible)"}});

  auto estimator_kind = bind_string_enum<EstimatorKind>(
      m, "EstimatorKind", "Which estimator the controllers fly on.",
      {{"pass_through", EstimatorKind::pass_through,
        "attitude = truth + noise + bias, rates = gyro (chapter 7 runs)"},
       {"cascade", EstimatorKind::cascade, "EKF + rate/acceleration KF cascade of section 6.2.1"}});
  auto attitude_kind = bind_string_enum<AttitudeControllerKind>(
      m, "AttitudeControllerKind", "Which attitude controller turns reference angles into torques.",
      {{"sliding_mode", AttitudeControllerKind::sliding_mode, "eq 7.23-7.26 with the velocity DOB"},
       {"nested", AttitudeControllerKind::nested,
        "angle PID / rate PI / acceleration PI loops of eq 6.26-6.31"}});

  ParamsClass<PassThroughEstimatorParams>(
      m, "PassThroughEstimatorParams",
      "Estimator of the chapter 7 runs: attitude = truth + noise + bias, rates = gyro, "
      "position/velocity from a fixed-gain observer on the position sensor and accelerometer.")
      .field("attitude_noise_std", &PassThroughEstimatorParams::attitude_noise_std,
             "attitude white noise per sample [rad]")
      .field("attitude_bias", &PassThroughEstimatorParams::attitude_bias, "constant attitude bias [rad]")
      .field("observer_bandwidth", &PassThroughEstimatorParams::observer_bandwidth,
             "position/velocity observer bandwidth w_o [rad/s]")
      .field("gravity", &PassThroughEstimatorParams::gravity, "g of the nominal model [m/s^2]")
      .finish();

  auto tracking_mode = bind_string_enum<TrackingMode>(
      m, "TrackingMode", "Whether a DOB slot's Q filter follows the disturbance's fundamental online.",
      {{"none", TrackingMode::none, "the Q keeps q.fundamental"},
       {"signal", TrackingMode::signal,
        "SignalFrequencyEstimator on a parallel classical DOB's estimate; classical fallback while unlocked"},
       {"rotor_speed", TrackingMode::rotor_speed,
        "RotorSpeedFrequencyEstimator on the true rotor speeds x a known ratio; classical fallback "
        "while out of its limits"}});

  auto dob_settings =
      ParamsClass<DobSettings>(m, "DobSettings", "One disturbance-observer slot of a scenario.")
          .field("mode", &DobSettings::mode, "'none', 'observer' or 'oracle'")
          .field("q", &DobSettings::q, "Q filter of the observer (used when mode is 'observer')")
          .field("tracking", &DobSettings::tracking,
                 "'none', 'signal' or 'rotor_speed' (position DOB only; needs mode 'observer' and a "
                 "thesis or notch q with n_bandpass >= 1)")
          .field("signal_tracking", &DobSettings::signal_tracking,
                 "SignalFrequencyEstimatorParams for tracking 'signal' (its limits must be fundamentals "
                 "q accepts)")
          .field("rotor_speed_tracking", &DobSettings::rotor_speed_tracking,
                 "RotorSpeedFrequencyEstimatorParams for tracking 'rotor_speed' (ratio = w0 / mean rotor speed)")
          .field("retune_threshold", &DobSettings::retune_threshold,
                 "[rad/s] >= 0: retune q only when the estimate moved more than this from its tuning")
          .finish();
  enum_property(dob_settings, "mode", &DobSettings::mode, "'none', 'observer' or 'oracle'",
                dob_mode);
  enum_property(dob_settings, "tracking", &DobSettings::tracking, "'none', 'signal' or 'rotor_speed'",
                tracking_mode);


  ParamsClass<SampledDisturbanceParams> sampled(
      m, "SampledDisturbanceParams",
      "The user's six-channel disturbance series, added to the periodic one at every RK4 stage "
      "time: forces as accelerations (world, m/s^2) x3, angular accelerations (rad/s^2) x3, "
      "linear between samples, zero outside them; no samples: none.");
  sampled.field("time", &SampledDisturbanceParams::time, "sample times [s]: none, or N >= 2 strictly increasing")
      .field("values", &SampledDisturbanceParams::values, "samples (N, 6)")
      .finish();
  sampled.cls().def_property(
      "values",
      [](const SampledDisturbanceParams& p) {
        Eigen::VectorXd flat(6 * p.values.rows());
        for (Eigen::Index i = 0; i < p.values.rows(); ++i) flat.segment<6>(6 * i) = p.values.row(i).transpose();
        return flat;
      },
      [](SampledDisturbanceParams& p, const py::object& value) {
        using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
        Array a = Array::ensure(value);
        if (!a) throw py::type_error("SampledDisturbanceParams.values must be an array of numbers");
        const bool flat = a.ndim() == 1 && a.shape(0) % 6 == 0;
        const bool table = a.ndim() == 2 && a.shape(1) == 6;
        if (!flat && !table) {
          throw py::value_error("SampledDisturbanceParams.values must have shape (N, 6) or (6N,) (columns "
                                "D_X, D_Y, D_Z [m/s^2], D_phi, D_theta, D_psi [rad/s^2])");
        }
        const Eigen::Index rows = static_cast<Eigen::Index>(a.size() / 6);
        p.values.resize(rows, 6);
        std::copy(a.data(), a.data() + a.size(), p.values.data());  // both row-major
      },
      "samples [m/s^2 x3 world, rad/s^2 x3]: set (N, 6) or flat (6N,), read back flat (6N,) "
      "row-major (reshape(-1, 6)); one row per time");

  py::class_<SampledDisturbance>(m, "SampledDisturbance",
                                 "Evaluates a SampledDisturbanceParams series: linear between samples, zero "
                                 "outside them (what the closed loop adds at every RK4 stage time).")
      .def(py::init<const SampledDisturbanceParams&>(), py::arg("params"))
      .def("at", &SampledDisturbance::at, py::arg("t"), "(6,) D(t) [m/s^2 x3 world, rad/s^2 x3]")
      .def_property_readonly("params", &SampledDisturbance::params, "the samples");

  auto event_kind = bind_string_enum<EventKind>(
      m, "EventKind", "What a scheduled ScenarioEvent changes.",
      {{"rotor_efficiency", EventKind::rotor_efficiency,
        "rotor `rotor` keeps `efficiency` of its thrust and drag torque (a motor fault)"},
       {"mass_change", EventKind::mass_change, "`mass_change` kg added to the true mass (payload)"},
       {"wind_step", EventKind::wind_step, "the mean wind becomes `wind_velocity`"},
       {"discrete_gust", EventKind::discrete_gust,
        "MIL-F-8785C 1 - cosine gust of amplitude `gust_amplitude` over `gust_length`"},
       {"sensor_dropout", EventKind::sensor_dropout, "`sensor` silent for `duration` seconds"}});
  auto dropout_sensor = bind_string_enum<DropoutSensor>(
      m, "DropoutSensor", "Which sensor a sensor_dropout event silences.",
      {{"position", DropoutSensor::position,
        "the position sensor: the estimator dead-reckons on the IMU"},
       {"imu", DropoutSensor::imu, "the IMU: the estimator is not updated (its estimate held)"}});
  auto event =
      ParamsClass<ScenarioEvent>(
          m, "ScenarioEvent",
          "A timed change the loop applies at the first step k with k dt >= time: a rotor "
          "fault, a payload change, a wind step, a MIL-F-8785C discrete gust or a sensor dropout "
          "(cpp/include/quadrobust/sim/scenario_event.hpp). Fields the kind does not use must keep "
          "their defaults. Build one with the factories: ScenarioEvent.rotor_fault(time, rotor, "
          "efficiency), .mass(time, mass_change), .wind(time, wind_velocity), .gust(time, "
          "amplitude, length), .dropout(time, duration, sensor).")
          .field("kind", &ScenarioEvent::kind,
                 "'rotor_efficiency', 'mass_change', 'wind_step', 'discrete_gust' or 'sensor_dropout'")
          .field("time", &ScenarioEvent::time, "when it applies [s], >= 0 and < Scenario.duration")
          .field("rotor", &ScenarioEvent::rotor, "rotor_efficiency: 0..3 (the mixer's numbering)")
          .field("efficiency", &ScenarioEvent::efficiency,
                 "rotor_efficiency: share of thrust and drag torque kept, in (0, 1]")
          .field("mass_change", &ScenarioEvent::mass_change,
                 "mass_change: kg added to the true mass (negative: a drop); the mass stays > 0")
          .field("wind_velocity", &ScenarioEvent::wind_velocity, "wind_step: the new mean wind [m/s] (world)")
          .field("gust_amplitude", &ScenarioEvent::gust_amplitude,
                 "discrete_gust: V_m [m/s] (world), the wind the gust adds once built up")
          .field("gust_length", &ScenarioEvent::gust_length,
                 "discrete_gust: d_m [m] > 0, the distance over which it builds up (carried past at "
                 "the Dryden advection speed)")
          .field("sensor", &ScenarioEvent::sensor, "sensor_dropout: 'position' or 'imu'")
          .field("duration", &ScenarioEvent::duration, "sensor_dropout: how long it is silent [s] > 0")
          .finish()
          .def_static("rotor_fault", &ScenarioEvent::rotor_fault, py::arg("time"), py::arg("rotor"),
                      py::arg("efficiency"),
                      "Rotor `rotor` (0..3) keeps `efficiency` in (0, 1] of its thrust and drag torque from `time`.")
          .def_static("mass", &ScenarioEvent::mass, py::arg("time"), py::arg("mass_change"),
                      "`mass_change` kg added to the true mass at `time` (negative: a payload drop).")
          .def_static("wind", &ScenarioEvent::wind, py::arg("time"), py::arg("wind_velocity"),
                      "The mean wind becomes `wind_velocity` [m/s] (world) at `time`.")
          .def_static("gust", &ScenarioEvent::gust, py::arg("time"), py::arg("amplitude"), py::arg("length"),
                      "A MIL-F-8785C discrete gust from `time`: amplitude V_m [m/s] (world vector), "
                      "build-up length d_m [m].")
          .def_static("dropout", &ScenarioEvent::dropout, py::arg("time"), py::arg("duration"),
                      py::arg_v("sensor", DropoutSensor::position, "DropoutSensor.position"),
                      "`sensor` ('position' or 'imu') delivers nothing over [time, time + duration).");
  enum_property(event, "kind", &ScenarioEvent::kind,
                "'rotor_efficiency', 'mass_change', 'wind_step', 'discrete_gust' or 'sensor_dropout'",
                event_kind);
  enum_property(event, "sensor", &ScenarioEvent::sensor, "sensor_dropout: 'position' or 'imu'",
                dropout_sensor);
  m.def("discrete_gust_velocity", &discrete_gust_velocity, py::arg("gust"), py::arg("elapsed"),
        py::arg("advection_speed"),
        "The discrete gust's wind [m/s] `elapsed` seconds after it started, carried past at "
        "`advection_speed` [m/s]: V_m/2 (1 - cos(pi x / d_m)) up to x = d_m, V_m beyond (x = V t).");

  auto scenario = ParamsClass<Scenario>(m, "Scenario",
                        "Everything one closed-loop run needs. Scenario.hover() and "
                        "Scenario.helix() are the thesis's section 8.2 presets (chapter 7 stack), "
                        "Scenario.helix_af() the section 8.1 one (chapter 6 stack).")
      .field("nominal", &Scenario::nominal, "QuadrotorParams the controllers believe")
      .field("parameter_error", &Scenario::parameter_error, "plant = parameter_error.apply(nominal)")
      .field("wind", &Scenario::wind, "WindParams: mean wind + Dryden gusts")
      .field("periodic", &Scenario::periodic, "PeriodicDisturbance D(t) (eq 8.1/8.2 in the presets)")
      .field("sampled_disturbance", &Scenario::sampled_disturbance,
             "SampledDisturbanceParams: the user's own six-channel series added to D(t) (empty: none)")
      .field("imu", &Scenario::imu, "ImuParams")
      .field("position_sensor", &Scenario::position_sensor, "PositionSensorParams")
      .field("estimator_kind", &Scenario::estimator_kind, "'pass_through' or 'cascade'")
      .field("estimator", &Scenario::estimator, "PassThroughEstimatorParams (estimator_kind 'pass_through')")
      .field("cascade", &Scenario::cascade, "CascadeEstimatorParams (estimator_kind 'cascade')")
      .field("position_control", &Scenario::position_control, "PositionControllerParams")
      .field("reference_filter", &Scenario::reference_filter, "ReferenceAngleFilterParams")
      .field("allocation", &Scenario::allocation,
             "AttitudeAllocatorParams: method 'analytical' (closed form in the position controller), "
             "'slsqp' or 'fast' (chapter 5 optimisation)")
      .field("attitude_controller", &Scenario::attitude_controller, "'sliding_mode' or 'nested'")
      .field("attitude_control", &Scenario::attitude_control, "SlidingModeParams (attitude_controller 'sliding_mode')")
      .field("nested_attitude", &Scenario::nested_attitude, "NestedAttitudeParams (attitude_controller 'nested')")
      .field("position_dob", &Scenario::position_dob, "DobSettings of the acceleration-based DOB")
      .field("attitude_dob", &Scenario::attitude_dob, "DobSettings of the velocity-based DOB")
      .field("reference", &Scenario::reference, "ReferenceParams")
      .property(
          "events",
          // A tuple, not a list: pybind11 hands out a copy, so scenario.events.append(e) would
          // change nothing without a word; assign the whole sequence instead.
          [](const Scenario& s) { return py::tuple(py::cast(s.events)); },
          [](Scenario& s, const py::object& value) {
            if (py::isinstance<py::str>(value) || !py::isinstance<py::sequence>(value)) {
              throw py::type_error("Scenario.events must be a list or tuple of ScenarioEvent, not " +
                                   py::str(py::type::of(value).attr("__name__")).cast<std::string>());
            }
            std::vector<ScenarioEvent> events;
            const py::sequence items = value.cast<py::sequence>();
            for (std::size_t i = 0; i < items.size(); ++i) {
              const py::object item = items[i];
              if (!py::isinstance<ScenarioEvent>(item)) {
                throw py::type_error("Scenario.events[" + std::to_string(i) + "] must be a ScenarioEvent, not " +
                                     py::str(py::type::of(item).attr("__name__")).cast<std::string>());
              }
              events.push_back(item.cast<ScenarioEvent>());
            }
            s.events = std::move(events);
          },
          "scheduled ScenarioEvent's (a tuple; assign a list or tuple to change it): rotor faults, "
          "payload changes, wind steps, discrete gusts, sensor dropouts, applied by the loop at their step")
      .field("duration", &Scenario::duration, "run length [s]")
      .field("dt", &Scenario::dt, "control period [s]")
      .field("substeps", &Scenario::substeps, "RK4 steps per control period")
      .field("seed", &Scenario::seed, "random seed of every stochastic component")
      .field("max_position_error", &Scenario::max_position_error,
             "|p - p_ref| beyond this ends the run as diverged [m]")
      .field("max_tilt", &Scenario::max_tilt, "|roll| or |pitch| beyond this ends the run as diverged [rad]")
      .field("log_every", &Scenario::log_every,
             "keep the log rows of every log_every-th step (k = 0, log_every, ...); the metrics still "
             "use every step")
      .field("log_series", &Scenario::log_series,
             "False: keep metrics only, no series (memory independent of the duration)")
      .field("metrics_window_start", &Scenario::metrics_window_start,
             "the run's metrics (computed in the loop on every step) cover t >= this [s]")
      .field("max_log_megabytes", &Scenario::max_log_megabytes,
             "a log larger than this [MiB] is refused before the run (use log_every or log_series)")
      .finish()
      .def_static("hover", &Scenario::hover, "Thesis section 8.2.1 hover preset (README lists every number).")
      .def_static("helix", &Scenario::helix, "Thesis section 8.2.2 helix preset.")
      .def_static("figure_eight", &Scenario::figure_eight,
                  "Ours: the hover preset flying the default figure-eight (lemniscate of Gerono, "
                  "half-width 2 m, one 20 s lap) under the same disturbances.")
      .def_static("hover_drifting", &Scenario::hover_drifting,
                  "Ours: hover with eq 8.1 on the position channels only, its fundamental ramping "
                  "12 -> 20 rad/s over the 20 s run (FundamentalSchedule.ramp).")
      .def_static("hover_rotor_locked", &Scenario::hover_rotor_locked,
                  "Ours: hover with eq 8.1's harmonics on the position channels at w0 = 0.05 x the mean "
                  "true rotor speed (15 rad/s at hover; FundamentalSchedule.rotor_locked).")
      .def_static("hover_motor_fault", &Scenario::hover_motor_fault,
                  "Ours: the hover preset in which rotor 0 loses 30 % of its thrust and drag torque "
                  "at t = 8 s (Scenario.events).")
      .def_static("helix_af", &Scenario::helix_af,
                  "Thesis section 8.1 helix preset: EKF + KF cascade, SLSQP reference angles, "
                  "nested loops with acceleration feedback (Tables 8.2-8.3).")
      .def("steps", &Scenario::steps, "Number of control steps, round(duration / dt).")
      .def("log_rows", &Scenario::log_rows, "Rows the log will keep (0 with log_series False).")
      .def("log_bytes", &Scenario::log_bytes, "Bytes the log's series will take.");
  enum_property(scenario, "estimator_kind", &Scenario::estimator_kind, "'pass_through' or 'cascade'",
                estimator_kind);
  enum_property(scenario, "attitude_controller", &Scenario::attitude_controller,
                "'sliding_mode' or 'nested'", attitude_kind);
  m.def("analytical_allocation", &analytical_allocation,
        "AttitudeAllocatorParams with method 'analytical' (what the chapter 7 presets use).");

  m.def("set_position_bandwidth", &set_position_bandwidth, py::arg("params"), py::arg("bandwidth"),
        "Set PID gains for a triple closed-loop pole at -bandwidth (kp = 3 w^2, kd = 3 w, ki = w^3).");

  py::class_<RunMetrics>(m, "RunMetrics", "RMS/max tracking errors (m, deg) and the hover X-Y area.")
      .def_property_readonly("rms", [](const RunMetrics& r) { return metric_map(r.rms); },
                             "dict x, y, z [m], phi, theta, psi [deg]")
      .def_property_readonly("max", [](const RunMetrics& r) { return metric_map(r.max); },
                             "dict x, y, z [m], phi, theta, psi [deg]")
      .def_readonly("xy_hull_area", &RunMetrics::xy_hull_area, "convex hull of the X-Y track [m^2]")
      .def_readonly("xy_ellipse_area", &RunMetrics::xy_ellipse_area, "95 % covariance ellipse [m^2]")
      .def_readonly("window_start", &RunMetrics::window_start, "first time included [s]")
      .def_readonly("samples", &RunMetrics::samples, "control steps in the window")
      .def("__repr__", [](const RunMetrics& r) {
        std::string out = "RunMetrics(rms={";
        for (int i = 0; i < 6; ++i) {
          out += std::string(i ? ", " : "") + kMetricKeys[i] + ": " + format_value(r.rms[static_cast<std::size_t>(i)]);
        }
        return out + "}, xy_hull_area=" + format_value(r.xy_hull_area) + ")";
      });

  py::class_<SimulationLog> log_class(m, "SimulationLog",
                                      "Per-step record of a closed-loop run: one row per kept control step (every step, every "
                                      "log_every-th, or none in a metrics-only run); the metrics cover every step.");
  // Read-only numpy views of the log's memory (the log stays alive while a view does).
  for_each_log_series([&](const char* name, auto member, const char* doc) {
    log_class.def_property_readonly(
        name,
        [member](const SimulationLog& log) {
          using Plain = typename std::decay_t<decltype(log.*member)>::PlainObject;
          const auto& series = log.*member;
          return Eigen::Map<const Plain>(series.data(), series.rows(), series.cols());
        },
        doc);
  });
  log_class
      .def_readonly("steps", &SimulationLog::steps,
                    "control steps completed (the series may keep fewer rows: log_every)")
      .def_readonly("log_every", &SimulationLog::log_every,
                    "the rows are the steps k with k % log_every == 0")
      .def_readonly("dt", &SimulationLog::dt, "control period of the run [s]")
      .def_readonly("hover_reference", &SimulationLog::hover_reference,
                    "the reference was a hover point (the X-Y areas are defined)")
      .def_readonly("interrupted", &SimulationLog::interrupted,
                    "True if the run was stopped by an interrupt request (Ctrl-C)")
      .def_readonly("diverged", &SimulationLog::diverged, "True if the run stopped early")
      .def_readonly("divergence_time", &SimulationLog::divergence_time, "when it diverged [s]")
      .def_readonly("message", &SimulationLog::message, "'ok' or why the run stopped")
      .def_readonly("wall_seconds", &SimulationLog::wall_seconds, "time the run took [s]")
      .def_readonly("allocation_fallbacks", &SimulationLog::allocation_fallbacks,
                    "steps on which the attitude optimiser failed and the bounded analytical solution flew")
      .def(
          "metrics",
          [](const SimulationLog& log, std::optional<double> window_start) {
            if (!window_start || *window_start == log.metrics.window_start) return run_metrics(log);
            return compute_metrics(log, *window_start);
          },
          py::arg("window_start") = py::none(),
          "RunMetrics of the run: by default over its own window (Scenario.metrics_window_start, "
          "computed in the loop on every step, whatever the log keeps); another window_start [s] "
          "recomputes them from the rows, which needs a full-rate log (log_every = 1). Raises "
          "ValueError if the window holds no step.")
      .def(py::pickle(
          [](const SimulationLog& log) {
            py::dict d;
            for_each_log_series([&](const char* name, auto member, const char*) {
              using Plain = typename std::decay_t<decltype(log.*member)>::PlainObject;
              d[name] = Plain(log.*member);  // a copy: the state must not view the log
            });
            d["steps"] = log.steps;
            d["log_every"] = log.log_every;
            d["dt"] = log.dt;
            d["hover_reference"] = log.hover_reference;
            d["interrupted"] = log.interrupted;
            d["metrics"] = metrics_state(log.metrics);
            d["diverged"] = log.diverged;
            d["divergence_time"] = log.divergence_time;
            d["message"] = log.message;
            d["wall_seconds"] = log.wall_seconds;
            d["allocation_fallbacks"] = log.allocation_fallbacks;
            return d;
          },
          [](const py::dict& d) {
            SimulationLog log;
            for (const char* key : {"time", "steps", "log_every", "dt", "hover_reference", "interrupted",
                                    "metrics", "diverged", "divergence_time", "message", "wall_seconds",
                                    "allocation_fallbacks"}) {
              if (!d.contains(key)) {
                throw py::value_error(std::string("SimulationLog state: the entry '") + key +
                                      "' is missing");
              }
            }
            const long steps = d["steps"].cast<long>();
            const int log_every = d["log_every"].cast<int>();
            if (steps < 0 || log_every < 1) {
              throw py::value_error("SimulationLog state: steps (" + std::to_string(steps) +
                                    ") must be >= 0 and log_every (" + std::to_string(log_every) +
                                    ") >= 1");
            }
            // The rows: every log_every-th step, or none (a metrics-only run).
            const long rows = static_cast<long>(py::len(d["time"]));
            const long expected = (steps + log_every - 1) / log_every;
            if (rows != expected && rows != 0) {
              throw py::value_error("SimulationLog state: time has " + std::to_string(rows) +
                                    " rows; " + std::to_string(steps) + " steps kept every " +
                                    std::to_string(log_every) + " make " + std::to_string(expected) +
                                    " (or 0 without series)");
            }
            log.allocate(rows);
            log.steps = steps;
            log.log_every = log_every;
            for_each_log_series([&](const char* name, auto member, const char*) {
              using Plain = typename std::decay_t<decltype(log.*member)>::PlainObject;
              const Plain value = d[name].template cast<Plain>();
              if (value.rows() != rows) {
                throw py::value_error(std::string("SimulationLog state: every series must have ") +
                                      std::to_string(rows) + " rows, " + name + " has " +
                                      std::to_string(value.rows()));
              }
              log.*member = value;
            });
            log.dt = d["dt"].cast<double>();
            log.hover_reference = d["hover_reference"].cast<bool>();
            log.interrupted = d["interrupted"].cast<bool>();
            log.metrics = metrics_from_state(d["metrics"].cast<py::dict>());
            log.diverged = d["diverged"].cast<bool>();
            log.divergence_time = d["divergence_time"].cast<double>();
            log.message = d["message"].cast<std::string>();
            log.wall_seconds = d["wall_seconds"].cast<double>();
            log.allocation_fallbacks = d["allocation_fallbacks"].cast<long>();
            return log;
          }));

  py::class_<ClosedLoop>(
      m, "ClosedLoop",
      "A closed-loop run advanced step by step: ClosedLoop(scenario), then step(n), run_until(t), "
      "run(). simulate(scenario) is ClosedLoop(scenario).run() in C++: the same step body, so "
      "stepping in pieces gives the same log bit for bit. Between steps the setters change what a "
      "real experiment would (payload, wind, motor fault, reference). step/run_until/run release "
      "the GIL and poll Ctrl-C like simulate() (an interrupt ends the run: done, interrupted); "
      "step(n, position_controller=f) is the slow path that calls Python every step.")
      .def(py::init<const Scenario&>(), py::arg("scenario"),
           "Validate the scenario, build every component and allocate the whole run's log.")
      .def(
          "step",
          [](ClosedLoop& loop, long n, const py::object& position_controller) {
            if (position_controller.is_none()) {
              return step_with_signals([&](const InterruptPoll& poll) { return loop.step(n, poll); });
            }
            return step_with_python_controller(loop, n, position_controller);
          },
          py::arg("n") = 1, py::arg("position_controller") = py::none(),
          "Advance up to n control steps (fewer if the run ends); returns the steps taken. With "
          "position_controller=f, f(t, estimate, reference) -> mu (3 floats, the virtual "
          "acceleration [m/s^2], world) replaces the position PID for these steps (its integral is "
          "left as it is) and the allocation realises mu as usual. estimate is a dict of numpy "
          "arrays: the StateEstimate fields (position, velocity, acceleration, euler, euler_rates, "
          "euler_accelerations, body_rates, thrust_axis) and disturbance_estimate, the position "
          "slot's D_hat (DOB, oracle or zero) to use or ignore; reference is a PositionReference "
          "at t. This path calls Python every step (holding the GIL): slow. If f raises, the step "
          "it was called in is undone and the exception propagates; the loop is as before that "
          "step and can go on.")
      .def(
          "run_until",
          [](ClosedLoop& loop, double t) {
            const long n = loop.steps_until(t);
            return step_with_signals([&](const InterruptPoll& poll) { return loop.step(n, poll); });
          },
          py::arg("t"),
          "Step until time is the first step time >= t [s] (or the run ends); returns the steps taken.")
      .def(
          "run",
          [](ClosedLoop& loop) {
            const long n = loop.total_steps() - loop.steps();
            return step_with_signals([&](const InterruptPoll& poll) { return loop.step(n, poll); });
          },
          "Step to the scenario's end (or divergence, or Ctrl-C); returns the steps taken.")
      .def("log", &ClosedLoop::log,
           "The SimulationLog so far (a copy): the rows written so far, metrics over the steps so far. "
           "It copies the whole run's preallocated block (about 12 ms for a 20 s run at 1 kHz), so "
           "call it when you need the rows, not every step; the properties are cheap.")
      .def("set_parameter_error", &ClosedLoop::set_parameter_error, py::arg("parameter_error"),
           "Plant = parameter_error.apply(nominal) from the next step (a payload change); the state "
           "is kept, the controllers keep the nominal model. Validated like ParameterError.")
      .def("set_wind_mean", &ClosedLoop::set_wind_mean, py::arg("mean_velocity"),
           "Mean wind [m/s] (world) from the next step. The gusts continue with their state, frame "
           "(the scenario's mean heading) and advection speed (the scenario's mean speed).")
      .def("set_gust_intensity", &ClosedLoop::set_gust_intensity, py::arg("wind_speed_at_20ft"),
           "Gust intensity as W20 [m/s] from the next step: the gusts (linear and rotational) are "
           "scaled by W20 / the scenario's W20 (Dryden's sigmas are proportional to W20), their "
           "state kept. Needs turbulence enabled with W20 > 0 in the scenario.")
      .def("set_rotor_efficiency", &ClosedLoop::set_rotor_efficiency, py::arg("rotor"), py::arg("efficiency"),
           "Rotor 0..3 gives `efficiency` in (0, 1] of its thrust and drag torque from the next step "
           "(a motor fault); the mixer keeps the nominal model.")
      .def("set_reference", &ClosedLoop::set_reference, py::arg("reference"),
           "A new ReferenceParams, evaluated from the current time on.")
      .def_property_readonly("time", &ClosedLoop::time, "t of the next step [s] (steps * dt)")
      .def_property_readonly("steps", &ClosedLoop::steps, "control steps completed")
      .def_property_readonly("total_steps", &ClosedLoop::total_steps, "the scenario's steps")
      .def_property_readonly("done", &ClosedLoop::done, "True when the run cannot step further")
      .def_property_readonly("fundamental_estimate", &ClosedLoop::fundamental_estimate,
                             "position DOB tracking: the last step's frequency estimate [rad/s] (NaN without)")
      .def_property_readonly("tracking_locked", &ClosedLoop::tracking_locked,
                             "position DOB tracking trusted its estimate on the last step")
      .def_property_readonly("tuned_fundamental", &ClosedLoop::tuned_fundamental,
                             "the fundamental the tracked position Q is tuned to now [rad/s]")
      .def_property_readonly("position_dob_retunes", &ClosedLoop::position_dob_retunes,
                             "retunes of the position DOB's Q filters so far")
      .def_property_readonly("diverged", &ClosedLoop::diverged, "True if the run diverged")
      .def_property_readonly("interrupted", &ClosedLoop::interrupted, "True if Ctrl-C stopped the run")
      .def_property_readonly("message", &ClosedLoop::message, "'ok' or why the run stopped")
      .def_property_readonly("state", [](const ClosedLoop& l) { return QuadrotorState(l.state()); },
                             "true QuadrotorState at time (a copy)")
      .def_property_readonly("estimate", [](const ClosedLoop& l) { return StateEstimate(l.estimate()); },
                             "StateEstimate of the last step (a copy)")
      .def_property_readonly("disturbance", [](const ClosedLoop& l) { return Vector6d(l.disturbance()); },
                             "(6,) true lumped disturbance of the last step [m/s^2 x3, rad/s^2 x3]")
      .def_property_readonly("disturbance_estimate",
                             [](const ClosedLoop& l) { return Vector6d(l.disturbance_estimate()); },
                             "(6,) D_hat the control laws fed forward in the last step")
      .def_property_readonly("controls", [](const ClosedLoop& l) { return Eigen::Vector4d(l.controls()); },
                             "(4,) realised U1 [N], U2..U4 [N m] of the last step")
      .def_property_readonly("rotor_speed_command",
                             [](const ClosedLoop& l) { return Eigen::Vector4d(l.rotor_speed_command()); },
                             "(4,) rotor speeds commanded for the next step [rad/s]")
      .def_property_readonly("attitude_command",
                             [](const ClosedLoop& l) { return Eigen::Vector4d(l.attitude_command()); },
                             "(4,) phi_r, theta_r, psi_r [rad], U1 [N] of the last step")
      .def_property_readonly("reference",
                             [](const ClosedLoop& l) { return PositionReference(l.reference()); },
                             "PositionReference at time (what the next step flies to)")
      .def_property_readonly("rotor_efficiency",
                             [](const ClosedLoop& l) { return Eigen::Vector4d(l.rotor_efficiency()); },
                             "(4,) each rotor's efficiency")
      .def_property_readonly("parameter_error", [](const ClosedLoop& l) { return l.parameter_error(); },
                             "the plant's ParameterError now (a copy)")
      .def_property_readonly("wind_mean", [](const ClosedLoop& l) { return Eigen::Vector3d(l.wind_mean()); },
                             "(3,) mean wind now [m/s]")
      .def_property_readonly("gust_intensity", &ClosedLoop::gust_intensity, "W20 of the gusts now [m/s]")
      .def("periodic_fundamental", &ClosedLoop::periodic_fundamental, py::arg("series") = 0,
           "The true fundamental w0 [rad/s] of Scenario.periodic's series `series` now (what a "
           "frequency estimator tracks).")
      .def_property_readonly("events_applied", &ClosedLoop::events_applied,
                             "how many of the scenario's scheduled events (Scenario.events) have applied")
      .def_property_readonly("reference_params", [](const ClosedLoop& l) { return l.reference_params(); },
                             "the ReferenceParams flown now (a copy)")
      .def_property_readonly("scenario", [](const ClosedLoop& l) { return l.scenario(); },
                             "the Scenario it was built from (a copy)");

  m.def(
      "simulate",
      [](const Scenario& scenario) {
        // Ctrl-C: on the main thread the loop polls Python's signal handlers every few
        // thousand steps (taking the GIL for that moment only); worker threads get no
        // signals in Python, so their runs are not polled.
        SignalPoll signals;
        InterruptPoll interrupt;
        if (PyThread_get_thread_ident() == main_thread_ident()) {
          interrupt.poll = &poll_python_signals;
          interrupt.context = &signals;
        }
        SimulationLog log;
        {
          py::gil_scoped_release release;
          log = simulate(scenario, interrupt);
        }
        if (signals.error) {
          signals.error->restore();  // KeyboardInterrupt (or what the handler raised)
          throw py::error_already_set();
        }
        return log;
      },
      py::arg("scenario"),
      "Run the scenario to its end (or to divergence) entirely in C++, GIL released. Ctrl-C "
      "stops a run on the main thread within a few thousand steps (KeyboardInterrupt).");
  m.def("convex_hull_area", &convex_hull_area, py::arg("x"), py::arg("y"),
        "Area of the convex hull of the points (x_i, y_i).");

  py::class_<AccelerationDob>(m, "AccelerationDob",
                              "Acceleration-based DOB: D_hat = Q[a_meas - mu_applied] per world axis.")
      .def(py::init<const QFilterParams&, double>(), py::arg("q"), py::arg("dt"))
      .def("update", &AccelerationDob::update, py::arg("measured_acceleration"),
           py::arg("applied_virtual_control"), "New estimate [m/s^2].")
      .def("reset", &AccelerationDob::reset, py::arg("estimate") = Eigen::Vector3d::Zero(),
           "Restart in steady state with this estimate.")
      .def_property_readonly("estimate", &AccelerationDob::estimate, "Latest estimate [m/s^2].");
  py::class_<VelocityDob>(m, "VelocityDob",
                          "Velocity-based DOB: D_hat = sQ[rates] - Q[U/I_n + Gamma] per axis.")
      .def(py::init<const QFilterParams&, const Eigen::Vector3d&, double>(), py::arg("q"),
           py::arg("nominal_inertia"), py::arg("dt"))
      .def("update", &VelocityDob::update, py::arg("measured_rates"), py::arg("applied_torque"),
           py::arg("gamma"), "New estimate [rad/s^2].")
      .def("reset", &VelocityDob::reset, py::arg("rates") = Eigen::Vector3d::Zero(),
           py::arg("estimate") = Eigen::Vector3d::Zero(), "Restart in steady state.")
      .def_property_readonly("estimate", &VelocityDob::estimate, "Latest estimate [rad/s^2].");
}

}  // namespace quadrobust::bindings
