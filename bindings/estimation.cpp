// Bindings for cpp/include/quadrobust/estimation: the chapter 6 cascade (attitude +
// gyro-bias EKF, rate / angular-acceleration KF, CascadeEstimator), the estimate it
// fills, and the one-call replay of a recorded flight log.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <stdexcept>
#include <string>

#include "enum_binding.hpp"
#include "params_binding.hpp"
#include "quadrobust/estimation/attitude_ekf.hpp"
#include "quadrobust/estimation/bias_augmented_ekf.hpp"
#include "quadrobust/estimation/cascade_estimator.hpp"
#include "quadrobust/estimation/flight_log_replay.hpp"
#include "quadrobust/estimation/pass_through_estimator.hpp"
#include "quadrobust/estimation/rate_kalman_filter.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_of(const Doubles& a) {
  std::string shape = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
  if (a.ndim() == 1) shape += ",";
  return shape + ")";
}

/// A 1-D series: (N,), (N, 1) or (1, N), viewed without a copy (C order).
Eigen::Map<const Eigen::VectorXd> series(const char* name, const Doubles& a) {
  const bool ok = a.ndim() == 1 || (a.ndim() == 2 && (a.shape(0) == 1 || a.shape(1) == 1));
  if (!ok) {
    throw std::invalid_argument(std::string(name) + " has shape " + shape_of(a) +
                                "; it must be 1-D (N,) (or (N, 1) / (1, N))");
  }
  return {a.data(), static_cast<Eigen::Index>(a.size())};
}

/// (N, 3) rows viewed without a copy; an empty (0,) array is taken as (0, 3).
Eigen::Map<const RowMatrix<3>> rows3(const char* name, const Doubles& a) {
  if (a.ndim() == 1 && a.size() == 0) return {a.data(), 0, 3};
  if (a.ndim() != 2 || a.shape(1) != 3) {
    throw std::invalid_argument(std::string(name) + " has shape " + shape_of(a) +
                                "; it must be (N, 3), one 3-vector per row");
  }
  return {a.data(), static_cast<Eigen::Index>(a.shape(0)), 3};
}

}  // namespace

void define_estimation(py::module_& m) {
  auto gate_mode = bind_string_enum<AccelGateMode>(
      m, "AccelGateMode", "What the EKF does with an accelerometer sample whose norm is too far from g.",
      {{"skip", AccelGateMode::skip, "no update"},
       {"inflate", AccelGateMode::inflate,
        "update with the noise variance scaled by (| |f| - g | / (gate g))^2"}});

  auto ekf_params =
      ParamsClass<AttitudeEkfParams>(
          m, "AttitudeEkfParams",
          "Attitude + gyro-bias EKF of thesis eq 6.15-6.18 (state phi, theta, psi, b_w). Defaults "
          "for the simulator's IMU (ImuParams defaults, 1 kHz): gyro noise / bias walk densities of "
          "ImuParams, accel noise 0.5 m/s^2 (covers unmodelled vehicle acceleration), yaw 0.01 rad.")
          .field("gyro_noise_density", &AttitudeEkfParams::gyro_noise_density,
                 "N_g, gyro white noise [rad/s/sqrt(Hz)], > 0 (default 1.8665e-4)")
          .field("gyro_bias_random_walk", &AttitudeEkfParams::gyro_bias_random_walk,
                 "N_b, gyro bias random walk [rad/s^2/sqrt(Hz)], > 0 (default 3.8785e-5)")
          .field("accel_noise_std", &AttitudeEkfParams::accel_noise_std,
                 "accelerometer noise per sample and axis [m/s^2], > 0 (default 0.5)")
          .field("yaw_noise_std", &AttitudeEkfParams::yaw_noise_std,
                 "compass heading noise per sample [rad], > 0 (default 0.01)")
          .field("initial_angle_std", &AttitudeEkfParams::initial_angle_std,
                 "initial std of phi, theta, psi [rad], > 0 (default 0.35)")
          .field("initial_bias_std", &AttitudeEkfParams::initial_bias_std,
                 "initial std of the gyro bias [rad/s], > 0 (default 0.02)")
          .field("gravity", &AttitudeEkfParams::gravity, "g [m/s^2], > 0 (default 9.8)")
          .field("accel_gate", &AttitudeEkfParams::accel_gate,
                 "gate on | |f| - g | / g [-], >= 0; 0 = off (default 0.1)")
          .field("accel_gate_mode", &AttitudeEkfParams::accel_gate_mode, "'skip' or 'inflate'")
          .field("accel_lowpass_cutoff", &AttitudeEkfParams::accel_lowpass_cutoff,
                 "first-order low-pass on the accelerometer before the update [Hz], >= 0; 0 = off")
          .field("use_magnetometer", &AttitudeEkfParams::use_magnetometer,
                 "fuse the compass / magnetometer heading (default True)")
          .field("mag_norm_gate", &AttitudeEkfParams::mag_norm_gate,
                 "reject a field whose norm is off the reference by more than this fraction, >= 0; 0 = off")
          .field("mag_dip_gate", &AttitudeEkfParams::mag_dip_gate,
                 "reject a field whose inclination is off the reference by more than this [rad]; 0 = off")
          .field("mag_norm_reference", &AttitudeEkfParams::mag_norm_reference,
                 "reference field norm [gauss]; 0 = learn norm and dip from the first samples")
          .field("mag_dip_reference", &AttitudeEkfParams::mag_dip_reference,
                 "reference inclination [rad] in [-pi/2, pi/2], used when mag_norm_reference > 0")
          .field("mag_reference_samples", &AttitudeEkfParams::mag_reference_samples,
                 "samples the references are learnt from (fused ungated), >= 1 (default 10)")
          .field("mag_declination", &AttitudeEkfParams::mag_declination,
                 "magnetic north from world +X about +Z [rad], for headings computed from the field")
          .finish();
  enum_property(ekf_params, "accel_gate_mode", &AttitudeEkfParams::accel_gate_mode, "'skip' or 'inflate'",
                gate_mode);

  ParamsClass<RateKalmanFilterParams>(
      m, "RateKalmanFilterParams",
      "Rate / angular-acceleration KF of thesis eq 6.19-6.20, per axis [Omega, alpha] with white "
      "jerk. Defaults for the simulator at 1 kHz: gyro noise 5.9e-3 rad/s per sample, jerk density "
      "3 rad/s^3/sqrt(Hz) (natural frequency about 127 rad/s).")
      .field("jerk_noise_density", &RateKalmanFilterParams::jerk_noise_density,
             "S, angular-jerk white-noise density [rad/s^3/sqrt(Hz)], > 0 (default 3)")
      .field("measurement_noise_std", &RateKalmanFilterParams::measurement_noise_std,
             "bias-compensated gyro noise per sample [rad/s], > 0 (default 5.9e-3)")
      .field("initial_rate_std", &RateKalmanFilterParams::initial_rate_std, "initial std of Omega [rad/s], > 0")
      .field("initial_acceleration_std", &RateKalmanFilterParams::initial_acceleration_std,
             "initial std of alpha [rad/s^2], > 0")
      .field("steady_state_gain", &RateKalmanFilterParams::steady_state_gain,
             "use the precomputed stationary gain (fixed dt only) instead of the full recursion")
      .finish();

  ParamsClass<CascadeEstimatorParams>(
      m, "CascadeEstimatorParams",
      "EKF + KF cascade of thesis section 6.2.1 plus the position/velocity observer.")
      .field("ekf", &CascadeEstimatorParams::ekf, "AttitudeEkfParams")
      .field("rate", &CascadeEstimatorParams::rate, "RateKalmanFilterParams")
      .field("observer_bandwidth", &CascadeEstimatorParams::observer_bandwidth,
             "position/velocity observer bandwidth w_o [rad/s], > 0 (default 30)")
      .field("acceleration_aiding_bandwidth", &CascadeEstimatorParams::acceleration_aiding_bandwidth,
             "w_a [rad/s] of the position-only acceleration filter that removes the kinematic "
             "acceleration from the accelerometer before the tilt update; 0 = off (eq 6.17 as printed)")
      .field("gravity", &CascadeEstimatorParams::gravity, "g [m/s^2], > 0, equal to ekf.gravity")
      .finish();

  ParamsClass<BiasAugmentedEkfParams>(
      m, "BiasAugmentedEkfParams",
      "Aided inertial error-state EKF with gyro- and accelerometer-bias states (attitude, velocity, "
      "position, b_g, b_a; bias_augmented_ekf.hpp). The accelerometer bias is observable only with "
      "velocity/position aiding and attitude changes; unaided, the filter falls back to the "
      "accelerometer as gravity reference and holds the bias. Defaults: a 1 kHz IMU like the "
      "simulator's with 0.1 m / 0.1 m/s aiding; flight_data.px4_extended_params derives a PX4 log's.")
      .field("gyro_noise_density", &BiasAugmentedEkfParams::gyro_noise_density, "N_g, gyro white noise [rad/s/sqrt(Hz)], > 0")
      .field("gyro_bias_random_walk", &BiasAugmentedEkfParams::gyro_bias_random_walk, "N_bg, gyro bias random walk [rad/s^2/sqrt(Hz)], > 0")
      .field("accel_noise_density", &BiasAugmentedEkfParams::accel_noise_density, "N_a, accelerometer white noise [m/s^2/sqrt(Hz)], > 0")
      .field("accel_bias_random_walk", &BiasAugmentedEkfParams::accel_bias_random_walk, "N_ba, accelerometer bias random walk [m/s^3/sqrt(Hz)], > 0")
      .field("velocity_noise_std", &BiasAugmentedEkfParams::velocity_noise_std, "aiding velocity noise per sample and axis [m/s], > 0")
      .field("position_noise_std", &BiasAugmentedEkfParams::position_noise_std, "aiding position noise per sample and axis [m], > 0")
      .field("velocity_gate", &BiasAugmentedEkfParams::velocity_gate, "velocity innovation gate [sigma], >= 0; 0 = none")
      .field("position_gate", &BiasAugmentedEkfParams::position_gate, "position innovation gate [sigma], >= 0; 0 = none")
      .field("aiding_timeout", &BiasAugmentedEkfParams::aiding_timeout, "unaided after this long without an accepted aiding sample [s], > 0")
      .field("unaided_position_std", &BiasAugmentedEkfParams::unaided_position_std, "fake-position std per sample while unaided [m], > 0")
      .field("gravity_noise_std", &BiasAugmentedEkfParams::gravity_noise_std, "accelerometer-as-gravity-reference noise per sample (unaided only) [m/s^2], > 0")
      .field("accel_gate", &BiasAugmentedEkfParams::accel_gate, "gravity reference norm gate | |f| - g | / g [-], >= 0; 0 = none")
      .field("accel_lowpass_cutoff", &BiasAugmentedEkfParams::accel_lowpass_cutoff, "low-pass of the gravity reference [Hz], >= 0; 0 = none")
      .field("yaw_noise_std", &BiasAugmentedEkfParams::yaw_noise_std, "heading measurement noise [rad], > 0")
      .field("use_magnetometer", &BiasAugmentedEkfParams::use_magnetometer, "fuse update_magnetometer() samples")
      .field("mag_norm_gate", &BiasAugmentedEkfParams::mag_norm_gate, "reject a field whose norm is off the reference by more than this fraction, >= 0; 0 = off")
      .field("mag_dip_gate", &BiasAugmentedEkfParams::mag_dip_gate, "reject a field whose inclination is off the reference by more than this [rad]; 0 = off")
      .field("mag_reference_samples", &BiasAugmentedEkfParams::mag_reference_samples, "first samples that set the gate references (fused ungated), >= 1")
      .field("mag_declination", &BiasAugmentedEkfParams::mag_declination, "magnetic north from world +X about +Z [rad]")
      .field("bias_learning_accel_limit", &BiasAugmentedEkfParams::bias_learning_accel_limit, "hold the accelerometer bias while |f| exceeds this [m/s^2], > 0")
      .field("bias_learning_gyro_limit", &BiasAugmentedEkfParams::bias_learning_gyro_limit, "hold the accelerometer bias while |w| exceeds this [rad/s], > 0")
      .field("accel_bias_limit", &BiasAugmentedEkfParams::accel_bias_limit, "limit of each accelerometer-bias component [m/s^2], > 0")
      .field("initial_tilt_std", &BiasAugmentedEkfParams::initial_tilt_std, "initial roll/pitch error std [rad], > 0")
      .field("initial_yaw_std", &BiasAugmentedEkfParams::initial_yaw_std, "initial heading error std [rad], > 0")
      .field("initial_velocity_std", &BiasAugmentedEkfParams::initial_velocity_std, "initial velocity std [m/s], > 0")
      .field("initial_position_std", &BiasAugmentedEkfParams::initial_position_std, "initial position std [m], > 0")
      .field("initial_gyro_bias_std", &BiasAugmentedEkfParams::initial_gyro_bias_std, "initial gyro-bias std, also its variance cap [rad/s], > 0")
      .field("initial_accel_bias_std", &BiasAugmentedEkfParams::initial_accel_bias_std, "initial accelerometer-bias std, also its variance cap [m/s^2], > 0")
      .field("gravity", &BiasAugmentedEkfParams::gravity, "g [m/s^2], > 0")
      .finish();

  py::class_<BiasAugmentedEkf>(m, "BiasAugmentedEkf",
                               "Aided inertial EKF with accelerometer-bias states (bias_augmented_ekf.hpp). "
                               "Our frames: body z up, world Z up.")
      .def(py::init<const BiasAugmentedEkfParams&>(), py::arg("params"))
      .def("reset", &BiasAugmentedEkf::reset, py::arg("euler"), py::arg("velocity"), py::arg("position"),
           py::arg("gyro_bias") = Eigen::Vector3d::Zero(), py::arg("accel_bias") = Eigen::Vector3d::Zero(),
           "Nominal state from ZYX Euler angles [rad], velocity [m/s], position [m], biases; P initial; unaided.")
      .def("couple_tilt_to_accel_bias", &BiasAugmentedEkf::couple_tilt_to_accel_bias,
           "P0 for a start whose roll/pitch were read from the accelerometer at rest: the tilt error "
           "is the accelerometer bias's image (plus initial_tilt_std). Call right after reset().")
      .def("predict", &BiasAugmentedEkf::predict, py::arg("gyro"), py::arg("specific_force"), py::arg("dt"),
           "Time update over dt [s] with the gyro [rad/s] and specific force [m/s^2] (body); when "
           "unaided also the gravity-reference and fake-position updates.")
      .def("update_velocity", &BiasAugmentedEkf::update_velocity, py::arg("velocity_world"),
           "Aiding velocity [m/s] (non-finite components skipped); returns the axes fused.")
      .def("update_position", &BiasAugmentedEkf::update_position, py::arg("position_world"),
           "Aiding position [m] (non-finite components skipped); returns the axes fused.")
      .def("update_heading", &BiasAugmentedEkf::update_heading, py::arg("yaw"), "Heading measurement [rad].")
      .def("update_magnetometer", &BiasAugmentedEkf::update_magnetometer, py::arg("mag_body"),
           "Heading from the body field [gauss], norm/dip gated; True if fused.")
      .def_property_readonly("params", &BiasAugmentedEkf::params)
      .def_property_readonly("euler", &BiasAugmentedEkf::euler, "ZYX roll, pitch, yaw [rad]")
      .def_property_readonly("quaternion", [](const BiasAugmentedEkf& e) {
        const auto& q = e.attitude();
        return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
      }, "attitude (w, x, y, z), body to world")
      .def_property_readonly("velocity", &BiasAugmentedEkf::velocity, "[m/s] world")
      .def_property_readonly("position", &BiasAugmentedEkf::position, "[m] world")
      .def_property_readonly("gyro_bias", &BiasAugmentedEkf::gyro_bias, "[rad/s] body")
      .def_property_readonly("accel_bias", &BiasAugmentedEkf::accel_bias, "[m/s^2] body")
      .def_property_readonly("covariance", &BiasAugmentedEkf::covariance,
                             "15x15 error-state P [dtheta (world), dv, dp, db_g, db_a]")
      .def_property_readonly("aided", &BiasAugmentedEkf::aided)
      .def_property_readonly("accel_bias_learning", &BiasAugmentedEkf::accel_bias_learning)
      .def_property_readonly("velocity_updates_used", &BiasAugmentedEkf::velocity_updates_used)
      .def_property_readonly("velocity_updates_rejected", &BiasAugmentedEkf::velocity_updates_rejected)
      .def_property_readonly("position_updates_used", &BiasAugmentedEkf::position_updates_used)
      .def_property_readonly("position_updates_rejected", &BiasAugmentedEkf::position_updates_rejected)
      .def_property_readonly("gravity_updates_used", &BiasAugmentedEkf::gravity_updates_used)
      .def_property_readonly("gravity_updates_skipped", &BiasAugmentedEkf::gravity_updates_skipped)
      .def_property_readonly("mag_updates_used", &BiasAugmentedEkf::mag_updates_used)
      .def_property_readonly("mag_updates_rejected", &BiasAugmentedEkf::mag_updates_rejected)
      .def_property_readonly("unaided_steps", &BiasAugmentedEkf::unaided_steps)
      .def_property_readonly("accel_bias_limited", &BiasAugmentedEkf::accel_bias_limited);

  py::class_<StateEstimate>(m, "StateEstimate", "What an estimator gives the controllers (SI, world Z up).")
      .def(py::init<>(), "A zero estimate (level, at rest).")
      .def_readonly("position", &StateEstimate::position, "[m] world")
      .def_readonly("velocity", &StateEstimate::velocity, "[m/s] world")
      .def_readonly("acceleration", &StateEstimate::acceleration, "[m/s^2] world, gravity removed")
      .def_readonly("euler", &StateEstimate::euler, "[phi, theta, psi] [rad]")
      .def_readonly("euler_rates", &StateEstimate::euler_rates, "[rad/s]")
      .def_readonly("euler_accelerations", &StateEstimate::euler_accelerations, "[rad/s^2]")
      .def_readonly("body_rates", &StateEstimate::body_rates, "[p, q, r] [rad/s]")
      .def_readonly("thrust_axis", &StateEstimate::thrust_axis, "body z axis in the world, R(euler) e_z");

  m.def("euler_from_gravity", &euler_from_gravity, py::arg("specific_force"),
        "Roll and pitch [rad] (yaw 0) of a vehicle at rest from its specific force f [m/s^2] "
        "(body, Z up: f = g [-s_theta, s_phi c_theta, c_phi c_theta]).");
  m.def("heading_from_magnetometer", &heading_from_magnetometer, py::arg("mag_body"), py::arg("roll"),
        py::arg("pitch"), py::arg("declination") = 0.0,
        "Tilt-compensated heading psi [rad] in (-pi, pi] from the body field: "
        "atan2(-m_h.y, m_h.x) + declination with m_h = Ry(pitch) Rx(roll) mag_body.");
  m.def("magnetic_dip", &magnetic_dip, py::arg("mag_body"), py::arg("roll"), py::arg("pitch"),
        "Inclination of the body field [rad], positive below the horizon (Z up).");

  py::class_<AttitudeEkf>(m, "AttitudeEkf",
                          "Attitude + gyro-bias EKF (eq 6.15-6.18): gyro as input, accelerometer "
                          "(gravity model) and compass heading as measurements; Joseph-form updates.")
      .def(py::init<const AttitudeEkfParams&>(), py::arg("params"), "Validates params.")
      .def("reset", &AttitudeEkf::reset, py::arg("euler"), py::arg("gyro_bias") = Eigen::Vector3d::Zero(),
           "Set the state, P to its initial value; clear the low-pass, counters and learnt references.")
      .def("predict", &AttitudeEkf::predict, py::arg("gyro"), py::arg("dt"),
           "Time update over dt [s] with the gyro reading [rad/s].")
      .def(
          "update_accelerometer",
          [](AttitudeEkf& ekf, const Eigen::Vector3d& f, const std::optional<Eigen::Vector3d>& v) {
            return v ? ekf.update_accelerometer(f, *v) : ekf.update_accelerometer(f);
          },
          py::arg("specific_force"), py::arg("body_velocity") = py::none(),
          "Accelerometer update [m/s^2] (optionally with the body velocity [m/s] in the model); "
          "True if fused, False if the gate skipped it.")
      .def("update_yaw", &AttitudeEkf::update_yaw, py::arg("yaw_measured"),
           "Ungated heading update [rad]; the innovation is wrapped to (-pi, pi].")
      .def("update_compass", &AttitudeEkf::update_compass, py::arg("yaw_measured"), py::arg("mag_body"),
           "Heading update [rad] gated on the field [gauss] it came from; True if fused.")
      .def("update_magnetometer", &AttitudeEkf::update_magnetometer, py::arg("mag_body"),
           "Heading from the tilt-compensated field [gauss], gated; True if fused.")
      .def_property_readonly("params", [](const AttitudeEkf& e) { return e.params(); }, "A copy of the params.")
      .def_property_readonly("state", [](const AttitudeEkf& e) -> Vector6d { return e.state(); },
                             "[phi, theta, psi, b_x, b_y, b_z] (rad, rad/s).")
      .def_property_readonly("euler", &AttitudeEkf::euler, "[phi, theta, psi] [rad].")
      .def_property_readonly("gyro_bias", &AttitudeEkf::gyro_bias, "Estimated gyro bias [rad/s].")
      .def_property_readonly("covariance",
                             [](const AttitudeEkf& e) -> Eigen::Matrix<double, 6, 6> { return e.covariance(); },
                             "P (6 x 6).")
      .def_property_readonly("covariance_diagonal", &AttitudeEkf::covariance_diagonal, "diag(P).")
      .def_property_readonly("accel_updates_used", &AttitudeEkf::accel_updates_used,
                             "Accelerometer samples fused (including down-weighted ones).")
      .def_property_readonly("accel_updates_skipped", &AttitudeEkf::accel_updates_skipped,
                             "Accelerometer samples the gate skipped.")
      .def_property_readonly("accel_updates_downweighted", &AttitudeEkf::accel_updates_downweighted,
                             "Accelerometer samples fused with an inflated variance.")
      .def_property_readonly("mag_updates_used", &AttitudeEkf::mag_updates_used, "Heading samples fused.")
      .def_property_readonly("mag_updates_rejected", &AttitudeEkf::mag_updates_rejected,
                             "Heading samples the magnetometer gate rejected.")
      .def_property_readonly("mag_norm_reference", &AttitudeEkf::mag_norm_reference,
                             "Reference field norm of the gate [gauss] (0 until learnt).")
      .def_property_readonly("mag_dip_reference", &AttitudeEkf::mag_dip_reference,
                             "Reference inclination of the gate [rad].")
      .def_static(
          "propagate",
          [](const Vector6d& x, const Eigen::Vector3d& gyro, double dt) { return AttitudeEkf::propagate(x, gyro, dt); },
          py::arg("x"), py::arg("gyro"), py::arg("dt"), "The discrete process map (midpoint rule).")
      .def_static(
          "propagation_jacobian",
          [](const Vector6d& x, const Eigen::Vector3d& gyro, double dt) -> Eigen::Matrix<double, 6, 6> {
            return AttitudeEkf::propagation_jacobian(x, gyro, dt);
          },
          py::arg("x"), py::arg("gyro"), py::arg("dt"), "d propagate / d x (6 x 6).");

  py::class_<RateKalmanFilter>(m, "RateKalmanFilter",
                               "Per-axis [Omega, alpha] KF with white jerk (eq 6.19-6.20), measuring "
                               "the bias-compensated gyro.")
      .def(py::init<const RateKalmanFilterParams&, double>(), py::arg("params"), py::arg("dt"),
           "Validates params; dt [s] is the nominal sample period.")
      .def("reset", &RateKalmanFilter::reset, py::arg("rate") = Eigen::Vector3d::Zero(),
           py::arg("acceleration") = Eigen::Vector3d::Zero(), "State and P to their initial values.")
      .def(
          "update",
          [](RateKalmanFilter& kf, const Eigen::Vector3d& z, std::optional<double> dt) {
            if (dt) kf.update(z, *dt); else kf.update(z);
          },
          py::arg("measured_rate"), py::arg("dt") = py::none(),
          "Predict + update with z = gyro - b_hat [rad/s] over dt [s] (default: the nominal dt).")
      .def_property_readonly("rate", [](const RateKalmanFilter& k) -> Eigen::Vector3d { return k.rate(); },
                             "Omega_hat [rad/s].")
      .def_property_readonly("acceleration",
                             [](const RateKalmanFilter& k) -> Eigen::Vector3d { return k.acceleration(); },
                             "alpha_hat [rad/s^2].")
      .def_property_readonly("covariance_diagonal", &RateKalmanFilter::covariance_diagonal,
                             "[P_OO x3, P_aa x3].")
      .def_property_readonly("gain", [](const RateKalmanFilter& k) -> Eigen::Vector2d { return k.gain(); },
                             "[K_Omega, K_alpha] of the last update.")
      .def_property_readonly("steady_state_gain",
                             [](const RateKalmanFilter& k) -> Eigen::Vector2d { return k.steady_state_gain(); },
                             "Stationary [K_Omega, K_alpha] for the nominal dt.")
      .def_property_readonly("natural_frequency", &RateKalmanFilter::natural_frequency,
                             "sqrt(S / (sigma_z sqrt(dt))) [rad/s], the continuous-limit bandwidth.");

  py::class_<CascadeEstimator>(m, "CascadeEstimator",
                               "EKF (attitude, gyro bias) cascaded with the rate/acceleration KF, "
                               "plus the position/velocity observer: the chapter 6 estimator.")
      .def(py::init<const CascadeEstimatorParams&, double>(), py::arg("params"), py::arg("dt"),
           "Validates params; dt [s] is the sample period of update().")
      .def("reset", &CascadeEstimator::reset, py::arg("position"), py::arg("velocity"), py::arg("euler"),
           py::arg("gyro_bias") = Eigen::Vector3d::Zero(), "Restart both filters and the observer.")
      .def("update", &CascadeEstimator::update, py::arg("imu"), py::arg("measured_position"),
           py::return_value_policy::copy, "One estimate from an ImuMeasurement and a position [m]; a copy.")
      .def("update_attitude", &CascadeEstimator::update_attitude, py::arg("gyro"), py::arg("accel"),
           py::arg("dt"), py::return_value_policy::copy,
           "Attitude-only update over dt [s] (recorded data; no compass, no position); a copy.")
      .def("update_magnetometer", &CascadeEstimator::update_magnetometer, py::arg("mag_body"),
           "Fuse the heading of a body field vector [gauss], gated; True if fused.")
      .def_property_readonly("estimate", [](const CascadeEstimator& c) { return c.estimate(); },
                             "The latest StateEstimate (a copy).")
      .def_property_readonly("ekf_covariance_diagonal", &CascadeEstimator::ekf_covariance_diagonal,
                             "EKF diag(P): phi, theta, psi [rad^2], bias [(rad/s)^2].")
      .def_property_readonly("rate_covariance_diagonal", &CascadeEstimator::rate_covariance_diagonal,
                             "KF diag(P): Omega x3 [(rad/s)^2], alpha x3 [(rad/s^2)^2].")
      .def_property_readonly("gyro_bias", &CascadeEstimator::gyro_bias, "Estimated gyro bias [rad/s].")
      .def_property_readonly("body_angular_acceleration", &CascadeEstimator::body_angular_acceleration,
                             "alpha_hat [rad/s^2] (body).")
      .def_property_readonly("accel_updates_used", &CascadeEstimator::accel_updates_used,
                             "Accelerometer samples fused.")
      .def_property_readonly("accel_updates_skipped", &CascadeEstimator::accel_updates_skipped,
                             "Accelerometer samples skipped by the gate.")
      .def_property_readonly("accel_updates_downweighted", &CascadeEstimator::accel_updates_downweighted,
                             "Accelerometer samples fused with an inflated variance.")
      .def_property_readonly("mag_updates_used", &CascadeEstimator::mag_updates_used, "Heading samples fused.")
      .def_property_readonly("mag_updates_rejected", &CascadeEstimator::mag_updates_rejected,
                             "Heading samples rejected by the magnetometer gate.")
      .def_property_readonly("update_count", &CascadeEstimator::update_count, "Updates since reset.");

  m.def(
      "replay_flight_log",
      [](const CascadeEstimatorParams& params, const Doubles& t, const Doubles& gyro, const Doubles& accel,
         const Doubles& t_mag, const Doubles& mag, const std::optional<Eigen::Vector3d>& initial_euler,
         const std::optional<Eigen::Vector3d>& initial_gyro_bias) {
        const auto tv = series("t", t);
        const auto g = rows3("gyro", gyro);
        const auto a = rows3("accel", accel);
        const auto tm = series("t_mag", t_mag);
        const auto mg = rows3("mag", mag);
        FlightLogReplayResult r;
        {
          py::gil_scoped_release release;
          r = replay_flight_log(params, tv, g, a, tm, mg, initial_euler, initial_gyro_bias);
        }
        py::dict out;
        out["time"] = std::move(r.time);
        out["euler"] = std::move(r.euler);
        out["gyro_bias"] = std::move(r.gyro_bias);
        out["body_rates"] = std::move(r.body_rates);
        out["body_angular_acceleration"] = std::move(r.body_angular_acceleration);
        out["euler_rates"] = std::move(r.euler_rates);
        out["euler_accelerations"] = std::move(r.euler_accelerations);
        out["ekf_covariance_diagonal"] = std::move(r.ekf_covariance_diagonal);
        out["rate_covariance_diagonal"] = std::move(r.rate_covariance_diagonal);
        out["mag_used"] = std::move(r.mag_used);
        out["initial_euler"] = r.initial_euler;
        out["initial_gyro_bias"] = r.initial_gyro_bias;
        out["accel_updates_used"] = r.accel_updates_used;
        out["accel_updates_skipped"] = r.accel_updates_skipped;
        out["accel_updates_downweighted"] = r.accel_updates_downweighted;
        out["mag_updates_used"] = r.mag_updates_used;
        out["mag_updates_rejected"] = r.mag_updates_rejected;
        out["mag_norm_reference"] = r.mag_norm_reference;
        out["mag_dip_reference"] = r.mag_dip_reference;
        return out;
      },
      py::arg("params"), py::arg("t"), py::arg("gyro"), py::arg("accel"), py::arg("t_mag"), py::arg("mag"),
      py::arg("initial_euler") = py::none(), py::arg("initial_gyro_bias") = py::none(),
      "Replay a recorded IMU log through the CascadeEstimator in one C++ call (GIL released).\n\n"
      "Inputs in our frames (body FLU, world Z up): t (N,) [s] strictly increasing, gyro and accel "
      "(N, 3), t_mag (M,), mag (M, 3) [gauss]. Each sample is integrated over its own interval; "
      "mag samples are fused at the first IMU sample at or after their time. Without "
      "initial_euler, roll/pitch come from the first accel sample and yaw from the first mag "
      "sample; without initial_gyro_bias the bias starts at zero. Returns a dict of numpy arrays "
      "(time, euler, gyro_bias, body_rates, body_angular_acceleration, euler_rates, "
      "euler_accelerations (N, 3), ekf/rate_covariance_diagonal (N, 6), mag_used (M,)) and the "
      "counters.");

  m.def(
      "replay_flight_log_aided",
      [](const BiasAugmentedEkfParams& params, const Doubles& t, const Doubles& gyro, const Doubles& accel,
         const Doubles& t_mag, const Doubles& mag, const Doubles& t_aid, const Doubles& aid_position,
         const Doubles& aid_velocity, const std::optional<Eigen::Vector3d>& initial_euler,
         const std::optional<Eigen::Vector3d>& initial_gyro_bias,
         const std::optional<Eigen::Vector3d>& initial_accel_bias, bool tilt_from_accelerometer) {
        const auto tv = series("t", t);
        const auto g = rows3("gyro", gyro);
        const auto a = rows3("accel", accel);
        const auto tm = series("t_mag", t_mag);
        const auto mg = rows3("mag", mag);
        const auto ta = series("t_aid", t_aid);
        const auto ap = rows3("aid_position", aid_position);
        const auto av = rows3("aid_velocity", aid_velocity);
        AidedReplayResult r;
        {
          py::gil_scoped_release release;
          r = replay_flight_log_aided(params, tv, g, a, tm, mg, ta, ap, av, initial_euler, initial_gyro_bias,
                                      initial_accel_bias, tilt_from_accelerometer);
        }
        py::dict out;
        out["time"] = std::move(r.time);
        out["euler"] = std::move(r.euler);
        out["gyro_bias"] = std::move(r.gyro_bias);
        out["accel_bias"] = std::move(r.accel_bias);
        out["velocity"] = std::move(r.velocity);
        out["position"] = std::move(r.position);
        out["covariance_diagonal"] = std::move(r.covariance_diagonal);
        out["aided"] = std::move(r.aided);
        out["bias_learning"] = std::move(r.bias_learning);
        out["initial_euler"] = r.initial_euler;
        out["initial_gyro_bias"] = r.initial_gyro_bias;
        out["initial_accel_bias"] = r.initial_accel_bias;
        out["velocity_updates_used"] = r.velocity_updates_used;
        out["velocity_updates_rejected"] = r.velocity_updates_rejected;
        out["position_updates_used"] = r.position_updates_used;
        out["position_updates_rejected"] = r.position_updates_rejected;
        out["gravity_updates_used"] = r.gravity_updates_used;
        out["gravity_updates_skipped"] = r.gravity_updates_skipped;
        out["mag_updates_used"] = r.mag_updates_used;
        out["mag_updates_rejected"] = r.mag_updates_rejected;
        out["unaided_steps"] = r.unaided_steps;
        out["accel_bias_limited"] = r.accel_bias_limited;
        return out;
      },
      py::arg("params"), py::arg("t"), py::arg("gyro"), py::arg("accel"), py::arg("t_mag"), py::arg("mag"),
      py::arg("t_aid"), py::arg("aid_position"), py::arg("aid_velocity"),
      py::arg("initial_euler") = py::none(), py::arg("initial_gyro_bias") = py::none(),
      py::arg("initial_accel_bias") = py::none(), py::arg("tilt_from_accelerometer") = true,
      "Replay a recorded log through the BiasAugmentedEkf (one C++ call, GIL released).\n\n"
      "As replay_flight_log, plus aiding: t_aid (K,) [s] non-decreasing, aid_position and "
      "aid_velocity (K, 3) world Z up (NaN = not measured on that axis), fused at the first IMU "
      "sample at or after their time. tilt_from_accelerometer: the start's roll/pitch were read "
      "from the accelerometer at rest, so P0 couples them to the accelerometer bias. Returns a dict of arrays (time, euler, gyro_bias, "
      "accel_bias, velocity, position (N, 3), covariance_diagonal (N, 15), aided, "
      "bias_learning (N,)) and the counters.");
}

}  // namespace quadrobust::bindings
