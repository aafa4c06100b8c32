// Python bindings of the allocation components (filled in by the issue 4 work).
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace quadrobust::bindings {
void define_allocation(py::module_& /*m*/) {}
}  // namespace quadrobust::bindings
