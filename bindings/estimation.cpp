// Python bindings of the estimation components (filled in by the issue 4 work).
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace quadrobust::bindings {
void define_estimation(py::module_& /*m*/) {}
}  // namespace quadrobust::bindings
