// Bindings for cpp/include/quadrobust/environment (filled in by the environment work).
#include <pybind11/pybind11.h>

namespace quadrobust::bindings {
void define_environment(pybind11::module_&) {}
}  // namespace quadrobust::bindings
