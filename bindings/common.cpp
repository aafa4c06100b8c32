// Shared Python pieces: the DivergenceError exception type and build_info(), the
// provenance of this very extension (compiler, library versions, git commit).
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <nlopt.hpp>
#include <string>

#include "quadrobust/common/divergence_error.hpp"

// What CMake measured at configure time (CMakeLists.txt, block "provenance of _core"),
// as string literals; absent when this file is built some other way.
#ifndef QUADROBUST_BUILD_COMPILER_ID
#define QUADROBUST_BUILD_COMPILER_ID ""
#endif
#ifndef QUADROBUST_BUILD_COMPILER_VERSION
#define QUADROBUST_BUILD_COMPILER_VERSION ""
#endif
#ifndef QUADROBUST_BUILD_TYPE
#define QUADROBUST_BUILD_TYPE ""
#endif
#ifndef QUADROBUST_GIT_COMMIT
#define QUADROBUST_GIT_COMMIT ""  // not built from a git checkout
#endif
#ifndef QUADROBUST_GIT_DIRTY
#define QUADROBUST_GIT_DIRTY ""  // "1": tracked files differed from the commit; "0": clean
#endif

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

#define QUADROBUST_STRINGIFY_(x) #x
#define QUADROBUST_STRINGIFY(x) QUADROBUST_STRINGIFY_(x)

/// A configure-time string, or None when CMake did not provide it.
py::object string_or_none(const char* value) {
  if (value[0] == '\0') return py::none();
  return py::str(value);
}

py::dict build_info() {
  py::dict info;
  info["compiler"] = string_or_none(QUADROBUST_BUILD_COMPILER_ID);
  info["compiler_version"] = string_or_none(QUADROBUST_BUILD_COMPILER_VERSION);
  // __cplusplus is yyyymm of the standard the compiler was asked for (201703 = C++17).
  info["cxx_standard"] = "C++" + std::to_string((__cplusplus / 100) % 100);
  info["build_type"] = string_or_none(QUADROBUST_BUILD_TYPE);
  info["eigen"] = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                  "." + std::to_string(EIGEN_MINOR_VERSION);
  int major = 0, minor = 0, bugfix = 0;
  nlopt::version(major, minor, bugfix);  // of the library linked in, not of the header
  info["nlopt"] = std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix);
  info["pybind11"] = std::to_string(PYBIND11_VERSION_MAJOR) + "." +
                     std::to_string(PYBIND11_VERSION_MINOR) + "." +
                     QUADROBUST_STRINGIFY(PYBIND11_VERSION_PATCH);
  info["git_commit"] = string_or_none(QUADROBUST_GIT_COMMIT);
  const std::string dirty = QUADROBUST_GIT_DIRTY;
  info["git_dirty"] = dirty.empty() ? py::object(py::none()) : py::object(py::bool_(dirty == "1"));
  return info;
}

}  // namespace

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
  m.def("build_info", &build_info,
        "How this extension was built, as a dict: compiler (CMake's id, e.g. 'GNU') and "
        "compiler_version, cxx_standard ('C++17'), build_type ('Release'), the eigen, nlopt "
        "(the linked library) and pybind11 versions, git_commit (HEAD of the source checkout "
        "when CMake was configured; None if it was not a git checkout) and git_dirty (True if "
        "tracked files differed from that commit then; None without a checkout).");
}

}  // namespace quadrobust::bindings
