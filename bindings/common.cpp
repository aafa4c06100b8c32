// Shared Python pieces: the DivergenceError exception type.
#include <pybind11/pybind11.h>

#include "quadrobust/common/divergence_error.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

void define_common(py::module_& m) {
  static py::exception<DivergenceError> divergence(m, "DivergenceError", PyExc_RuntimeError);
  divergence.doc() =
      "A simulation left the region where its numbers mean anything; the message says "
      "when (time and step) and why.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const DivergenceError& e) {
      py::set_error(divergence, e.what());
    }
  });
}

}  // namespace quadrobust::bindings
