// Bindings for cpp/include/quadrobust/sim (and the observers and estimator it
// composes): Scenario, simulate, SimulationLog, metrics, references.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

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

py::dict metric_map(const std::array<double, 6>& values) {
  py::dict d;
  for (int i = 0; i < 6; ++i) d[kMetricKeys[i]] = values[static_cast<std::size_t>(i)];
  return d;
}

}  // namespace

void define_sim(py::module_& m) {
  auto dob_mode = bind_string_enum<DobMode>(m, "DobMode", "What feeds the -D_hat term of a control law.",
                            {{"none", DobMode::none, "no disturbance compensation"},
                             {"observer", DobMode::observer, "the disturbance observer with Q filter q"},
                             {"oracle", DobMode::oracle,
                              "the exact lumped disturbance from the true state (best possible)"}});
  auto reference_kind = bind_string_enum<ReferenceKind>(m, "ReferenceKind", "Kind of position reference.",
                                  {{"hover", ReferenceKind::hover, "hold a point"},
                                   {"helix", ReferenceKind::helix, "circular helix about a vertical axis"}});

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

  auto dob_settings =
      ParamsClass<DobSettings>(m, "DobSettings", "One disturbance-observer slot of a scenario.")
          .field("mode", &DobSettings::mode, "'none', 'observer' or 'oracle'")
          .field("q", &DobSettings::q, "Q filter of the observer (used when mode is 'observer')")
          .finish();
  enum_property(dob_settings, "mode", &DobSettings::mode, "'none', 'observer' or 'oracle'",
                dob_mode);

  auto reference = ParamsClass<ReferenceParams>(m, "ReferenceParams", "Position reference: hover point or helix.")
      .field("kind", &ReferenceParams::kind, "'hover' or 'helix'")
      .field("center", &ReferenceParams::center, "hover point / helix axis point at t = 0 [m]")
      .field("radius", &ReferenceParams::radius, "helix radius [m]")
      .field("angular_rate", &ReferenceParams::angular_rate, "helix angular rate [rad/s]")
      .field("climb_rate", &ReferenceParams::climb_rate, "helix climb rate [m/s]")
      .finish()
      .def(
          "evaluate",
          [](const ReferenceParams& r, double t) {
            const PositionReference p = evaluate_reference(r, t);
            return py::make_tuple(p.position, p.velocity, p.acceleration);
          },
          py::arg("t"), "(position, velocity, acceleration) of the reference at time t [s].");
  enum_property(reference, "kind", &ReferenceParams::kind, "'hover' or 'helix'", reference_kind);

  ParamsClass<Scenario>(m, "Scenario",
                        "Everything one closed-loop run needs. Scenario.hover() and "
                        "Scenario.helix() are the thesis's section 8.2 presets.")
      .field("nominal", &Scenario::nominal, "QuadrotorParams the controllers believe")
      .field("parameter_error", &Scenario::parameter_error, "plant = parameter_error.apply(nominal)")
      .field("wind", &Scenario::wind, "WindParams: mean wind + Dryden gusts")
      .field("periodic", &Scenario::periodic, "PeriodicDisturbance D(t) (eq 8.1/8.2 in the presets)")
      .field("imu", &Scenario::imu, "ImuParams")
      .field("position_sensor", &Scenario::position_sensor, "PositionSensorParams")
      .field("estimator", &Scenario::estimator, "PassThroughEstimatorParams")
      .field("position_control", &Scenario::position_control, "PositionControllerParams")
      .field("reference_filter", &Scenario::reference_filter, "ReferenceAngleFilterParams")
      .field("attitude_control", &Scenario::attitude_control, "SlidingModeParams")
      .field("position_dob", &Scenario::position_dob, "DobSettings of the acceleration-based DOB")
      .field("attitude_dob", &Scenario::attitude_dob, "DobSettings of the velocity-based DOB")
      .field("reference", &Scenario::reference, "ReferenceParams")
      .field("duration", &Scenario::duration, "run length [s]")
      .field("dt", &Scenario::dt, "control period [s]")
      .field("substeps", &Scenario::substeps, "RK4 steps per control period")
      .field("seed", &Scenario::seed, "random seed of every stochastic component")
      .field("max_position_error", &Scenario::max_position_error,
             "|p - p_ref| beyond this ends the run as diverged [m]")
      .field("max_tilt", &Scenario::max_tilt, "|roll| or |pitch| beyond this ends the run as diverged [rad]")
      .finish()
      .def_static("hover", &Scenario::hover, "Thesis section 8.2.1 hover preset (README lists every number).")
      .def_static("helix", &Scenario::helix, "Thesis section 8.2.2 helix preset.")
      .def("steps", &Scenario::steps, "Number of control steps, round(duration / dt).");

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
      .def_readonly("samples", &RunMetrics::samples, "rows in the window")
      .def("__repr__", [](const RunMetrics& r) {
        std::string out = "RunMetrics(rms={";
        for (int i = 0; i < 6; ++i) {
          out += std::string(i ? ", " : "") + kMetricKeys[i] + ": " + format_value(r.rms[static_cast<std::size_t>(i)]);
        }
        return out + "}, xy_hull_area=" + format_value(r.xy_hull_area) + ")";
      });

  py::class_<SimulationLog>(m, "SimulationLog",
                            "Per-step record of a closed-loop run (one row per control step).")
      .def_readonly("time", &SimulationLog::time, "(N,) [s]")
      .def_readonly("position", &SimulationLog::position, "(N, 3) true position [m]")
      .def_readonly("reference_position", &SimulationLog::reference_position, "(N, 3) [m]")
      .def_readonly("velocity", &SimulationLog::velocity, "(N, 3) true velocity [m/s]")
      .def_readonly("reference_velocity", &SimulationLog::reference_velocity, "(N, 3) [m/s]")
      .def_readonly("euler", &SimulationLog::euler, "(N, 3) true Euler angles [rad]")
      .def_readonly("euler_reference", &SimulationLog::euler_reference, "(N, 3) filtered reference [rad]")
      .def_readonly("body_rates", &SimulationLog::body_rates, "(N, 3) true body rates [rad/s]")
      .def_readonly("controls", &SimulationLog::controls, "(N, 4) realised U1 [N], U2..U4 [N m]")
      .def_readonly("rotor_speeds", &SimulationLog::rotor_speeds, "(N, 4) [rad/s]")
      .def_readonly("disturbance", &SimulationLog::disturbance,
                    "(N, 6) true lumped disturbance [m/s^2 x3 world, rad/s^2 x3]")
      .def_readonly("disturbance_estimate", &SimulationLog::disturbance_estimate,
                    "(N, 6) what the control laws fed forward")
      .def_readonly("status", &SimulationLog::status,
                    "(N,) bits: 1 position controller saturated, 2 a rotor clipped")
      .def_readonly("steps", &SimulationLog::steps, "steps completed")
      .def_readonly("diverged", &SimulationLog::diverged, "True if the run stopped early")
      .def_readonly("divergence_time", &SimulationLog::divergence_time, "when it diverged [s]")
      .def_readonly("message", &SimulationLog::message, "'ok' or why the run stopped")
      .def_readonly("wall_seconds", &SimulationLog::wall_seconds, "time the run took [s]")
      .def("metrics", &compute_metrics, py::arg("window_start") = kDefaultMetricsStart,
           "RunMetrics over t >= window_start (default 5 s: leaves out the start-up transient).")
      .def(py::pickle(
          [](const SimulationLog& log) {
            py::dict d;
            d["time"] = log.time;
            d["position"] = log.position;
            d["reference_position"] = log.reference_position;
            d["velocity"] = log.velocity;
            d["reference_velocity"] = log.reference_velocity;
            d["euler"] = log.euler;
            d["euler_reference"] = log.euler_reference;
            d["body_rates"] = log.body_rates;
            d["controls"] = log.controls;
            d["rotor_speeds"] = log.rotor_speeds;
            d["disturbance"] = log.disturbance;
            d["disturbance_estimate"] = log.disturbance_estimate;
            d["status"] = log.status;
            d["steps"] = log.steps;
            d["diverged"] = log.diverged;
            d["divergence_time"] = log.divergence_time;
            d["message"] = log.message;
            d["wall_seconds"] = log.wall_seconds;
            return d;
          },
          [](const py::dict& d) {
            SimulationLog log;
            log.steps = d["steps"].cast<long>();
            log.time = d["time"].cast<Eigen::VectorXd>();
            log.position = d["position"].cast<RowMatrix<3>>();
            log.reference_position = d["reference_position"].cast<RowMatrix<3>>();
            log.velocity = d["velocity"].cast<RowMatrix<3>>();
            log.reference_velocity = d["reference_velocity"].cast<RowMatrix<3>>();
            log.euler = d["euler"].cast<RowMatrix<3>>();
            log.euler_reference = d["euler_reference"].cast<RowMatrix<3>>();
            log.body_rates = d["body_rates"].cast<RowMatrix<3>>();
            log.controls = d["controls"].cast<RowMatrix<4>>();
            log.rotor_speeds = d["rotor_speeds"].cast<RowMatrix<4>>();
            log.disturbance = d["disturbance"].cast<RowMatrix<6>>();
            log.disturbance_estimate = d["disturbance_estimate"].cast<RowMatrix<6>>();
            log.status = d["status"].cast<Eigen::VectorXi>();
            log.diverged = d["diverged"].cast<bool>();
            log.divergence_time = d["divergence_time"].cast<double>();
            log.message = d["message"].cast<std::string>();
            log.wall_seconds = d["wall_seconds"].cast<double>();
            for (Eigen::Index rows : {log.time.size(), log.position.rows(), log.controls.rows(),
                                      log.disturbance.rows(), log.status.size()}) {
              if (rows != log.steps) {
                throw py::value_error("SimulationLog state: every series must have steps (" +
                                      std::to_string(log.steps) + ") rows, one has " +
                                      std::to_string(rows));
              }
            }
            return log;
          }));

  m.def("simulate", &simulate, py::arg("scenario"), py::call_guard<py::gil_scoped_release>(),
        "Run the scenario to its end (or to divergence) entirely in C++, GIL released.");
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
