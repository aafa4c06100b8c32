// Bindings for cpp/include/quadrobust/control/nested_attitude_controller.hpp: the nested
// angle / rate / acceleration attitude loops with acceleration feedback (eq 6.24-6.31).
// AttitudeReference is bound in bindings/control.cpp (define_control runs first).
#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "binding_helpers.hpp"
#include "params_binding.hpp"
#include "quadrobust/control/nested_attitude_controller.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

void define_nested_attitude(py::module_& m) {
  using P = NestedAttitudeParams;
  ParamsClass<P>(
      m, "NestedAttitudeParams",
      "Nested angle PID / rate PI / acceleration PI attitude loops with acceleration feedback "
      "(eq 6.24-6.31), per channel phi, theta, psi. Defaults: k_lambda = 1, accel_kp = I_n/2, "
      "accel_ki = 10 I_n (5 I_n yaw), rate_kp = 120 (60), angle_kp = 10 (5), other gains 0; "
      "poles -9.66, -38.5 +- 13.2j with AF, -8.93, -25.5 +- 26.3j without (roll/pitch).")
      .field("angle_kp", &P::angle_kp, "Kp of eq 6.26-6.28 [1/s], > 0")
      .field("angle_ki", &P::angle_ki, "Ki of eq 6.26-6.28 [1/s^2], >= 0")
      .field("angle_kd", &P::angle_kd, "Kd of eq 6.26-6.28 [-], >= 0")
      .field("rate_kp", &P::rate_kp, "Kp_Omega of eq 6.30 [1/s], > 0")
      .field("rate_ki", &P::rate_ki, "Ki_Omega of eq 6.30 [1/s^2], >= 0")
      .field("accel_kp", &P::accel_kp, "Kp_Lambda of eq 6.31 [N m/(rad/s^2)], >= 0")
      .field("accel_ki", &P::accel_ki,
             "Ki_Lambda of eq 6.31 [N m/(rad/s^2)/s], >= 0 (> 0 where accel_kp is 0)")
      .field("k_lambda", &P::k_lambda,
             "acceleration-feedback gain k_Lambda [-], >= 0 and < nominal_inertia / accel_kp on "
             "every axis (sampled-loop stability); 0 switches acceleration feedback off")
      .field("feedforward", &P::feedforward,
             "True: feed the reference rate and acceleration forward (rate reference, "
             "acceleration error and I_n Lambda_ref torque); False: eq 6.26-6.31 as printed")
      .field("max_rate_reference", &P::max_rate_reference, "limit of |Theta_r'| [rad/s], > 0")
      .field("nominal_inertia", &P::nominal_inertia, "I_n = [Ixx, Iyy, Izz] [kg m^2], > 0")
      .finish();

  py::class_<NestedAttitudeOutput>(m, "NestedAttitudeOutput", "Result of NestedAttitudeController.update.")
      .def_readonly("torque", &NestedAttitudeOutput::torque, "[U2, U3, U4] [N m]")
      .def_readonly("rate_reference", &NestedAttitudeOutput::rate_reference,
                    "Theta_r' of eq 6.26-6.28 after the rate limit [rad/s]")
      .def_readonly("acceleration_reference", &NestedAttitudeOutput::acceleration_reference,
                    "Lambda_r of eq 6.30 [rad/s^2]")
      .def_readonly("acceleration_error", &NestedAttitudeOutput::acceleration_error,
                    "e_Lambda of eq 6.31 [rad/s^2]")
      .def_readonly("error", &NestedAttitudeOutput::error, "e = Theta_r - Theta, yaw wrapped [rad]")
      .def_readonly("saturated", &NestedAttitudeOutput::saturated,
                    "True when the rate-reference limit acted on some axis")
      .def("__repr__", [](const NestedAttitudeOutput& o) {
        return repr_fields(py::cast(o), "NestedAttitudeOutput",
                       {"torque", "rate_reference", "acceleration_reference", "acceleration_error",
                        "error", "saturated"});
      });

  using C = NestedAttitudeController;
  py::class_<C>(m, "NestedAttitudeController",
                "Nested angle / rate / acceleration attitude controller of eq 6.24-6.31 with "
                "acceleration feedback, optional reference feedforward, rate limit and "
                "conditional-integration anti-windup. Interchangeable with "
                "SlidingModeAttitudeController (plus the estimated Euler accelerations).")
      .def(py::init<const P&, double>(), py::arg("params"), py::arg("dt"),
           "params: NestedAttitudeParams; dt [s] > 0: the control period.")
      .def(
          "update",
          [](C& c, const AttitudeReference& reference, const ArrayLike& euler, const ArrayLike& euler_rates,
             const ArrayLike& euler_accelerations) {
            return c.update(reference, vec3(euler, "NestedAttitudeController.update.euler"),
                            vec3(euler_rates, "NestedAttitudeController.update.euler_rates"),
                            vec3(euler_accelerations, "NestedAttitudeController.update.euler_accelerations"));
          },
          py::arg("reference"), py::arg("euler"), py::arg("euler_rates"), py::arg("euler_accelerations"),
          "One control step from the AttitudeReference and the estimated Euler angles [rad], "
          "rates [rad/s] and accelerations [rad/s^2]; returns a NestedAttitudeOutput.")
      .def(
          "apply_realised_torque",
          [](C& c, const ArrayLike& realised) {
            c.apply_realised_torque(vec3(realised, "NestedAttitudeController.apply_realised_torque.realised"));
          },
          py::arg("realised"),
          "Anti-windup: the torque [N m] the mixer realised for the last update; integrator "
          "increments that pushed further into a shortfall are undone.")
      .def("reset", &C::reset, "Clear the integrals.")
      .def_property_readonly(
          "params", [](const C& c) { return c.params(); }, "The parameters (a copy).")
      .def_property_readonly("dt", &C::dt, "Control period [s].")
      .def_property_readonly("angle_integral", &C::angle_integral, "int e dt per channel [rad s] (a copy)")
      .def_property_readonly("rate_integral", &C::rate_integral, "int e_Omega dt per channel [rad] (a copy)")
      .def_property_readonly("acceleration_integral", &C::acceleration_integral,
                             "int e_Lambda dt per channel [rad/s] (a copy)")
      .def("dynamic_stiffness",
           py::vectorize([](C& c, int axis, double omega) { return c.dynamic_stiffness(axis, omega); }),
           py::arg("axis"), py::arg("omega"),
           "I_n + k_lambda C(j omega) [N m/(rad/s^2)] of the nominal continuous loop; axis 0-2, "
           "omega [rad/s] > 0; elementwise over arrays.")
      .def("disturbance_response",
           py::vectorize([](C& c, int axis, double omega) { return c.disturbance_response(axis, omega); }),
           py::arg("axis"), py::arg("omega"),
           "Theta / d = 1 / D(j omega) [rad/(N m)] for a torque disturbance on the nominal "
           "continuous loop; omega [rad/s] >= 0; elementwise over arrays.")
      .def("reference_response",
           py::vectorize([](C& c, int axis, double omega) { return c.reference_response(axis, omega); }),
           py::arg("axis"), py::arg("omega"),
           "Theta / Theta_ref of the nominal continuous loop (1 with feedforward); omega [rad/s] "
           ">= 0; elementwise over arrays.")
      .def("characteristic_polynomial", &C::characteristic_polynomial, py::arg("axis"),
           "Ascending coefficients of s^3 D(s), the closed-loop characteristic polynomial of the "
           "nominal continuous loop (a zero integral gain adds a cancelled root at 0).")
      .def_static(
          "nyquist_loop_gain",
          [](const P& params, double dt) { return nyquist_loop_gain(params, dt); }, py::arg("params"),
          py::arg("dt"),
          "g_N per axis: the sampled loop's gain at the Nyquist frequency with exact measurements, "
          "(accel_kp + accel_ki dt/2)(k_lambda + (1 + k_lambda)(1 + angle_kd)(rate_kp + rate_ki dt/2) "
          "dt/2) / nominal_inertia; the loop has a root beyond z = -1 when it reaches 1 (the "
          "constructor refuses).")
      .def("__repr__", [](const C& c) {
        return "NestedAttitudeController(params=" + py::repr(py::cast(c.params())).cast<std::string>() +
               ", dt=" + py::repr(py::float_(c.dt())).cast<std::string>() + ")";
      });
}

}  // namespace quadrobust::bindings
