// Python bindings of the nested attitude components (filled in by the issue 4 work).
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace quadrobust::bindings {
void define_nested_attitude(py::module_& /*m*/) {}
}  // namespace quadrobust::bindings
