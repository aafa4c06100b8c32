// quadrobust._core: the C++ core seen from Python. One define_<area>() per
// C++ area (cpp/include/quadrobust/<area>), each in bindings/<area>.cpp.

#include <pybind11/pybind11.h>

#include "instance_guard.hpp"
#include "pickle_support.hpp"

namespace py = pybind11;

namespace quadrobust::bindings {
void define_common(py::module_& m);
void define_model(py::module_& m);
void define_environment(py::module_& m);
void define_sensors(py::module_& m);
void define_filters(py::module_& m);
void define_frequency(py::module_& m);
void define_control(py::module_& m);
void define_estimation(py::module_& m);
void define_allocation(py::module_& m);
void define_nested_attitude(py::module_& m);
void define_benchmarks(py::module_& m);
void define_reference(py::module_& m);
void define_sim(py::module_& m);
void define_batch(py::module_& m);
}  // namespace quadrobust::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "quadrobust C++ core: quadrotor plant, disturbances, sensors, Q filters, observers, controllers and the closed-loop simulator (SI units, Z up).";
  using namespace quadrobust::bindings;
  define_common(m);
  define_model(m);
  define_environment(m);
  define_sensors(m);
  define_filters(m);
  define_frequency(m);
  define_control(m);
  define_estimation(m);
  define_allocation(m);
  define_nested_attitude(m);
  define_benchmarks(m);
  define_reference(m);
  define_sim(m);
  define_batch(m);
  // Over every class and function defined above, so nothing needs to opt in: pickling by
  // every protocol, then refusal of objects that were never initialised.
  support_every_pickle_protocol(m);
  guard_uninitialised_objects(m);
}
