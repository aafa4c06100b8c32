// Bindings for cpp/include/quadrobust/sensors (filled in by the sensors work).
#include <pybind11/pybind11.h>

namespace quadrobust::bindings {
void define_sensors(pybind11::module_&) {}
}  // namespace quadrobust::bindings
