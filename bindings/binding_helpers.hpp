#pragma once
// Small helpers shared by the binding files: checked array arguments and reprs.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <initializer_list>
#include <stdexcept>
#include <string>

namespace quadrobust::bindings {

namespace py = pybind11;

/// Any array-like of doubles (lists, any order or stride; converted on the way in).
using ArrayLike = py::array_t<double, py::array::forcecast>;

/// A 3-vector from any array-like with 3 entries: (3,), (3, 1), (1, 3), lists, any
/// order or stride. Anything else raises ValueError naming the argument.
inline Eigen::Vector3d vec3(const ArrayLike& a, const char* where) {
  const py::ssize_t nd = a.ndim();
  const bool ok = a.size() == 3 && (nd == 1 || (nd == 2 && (a.shape(0) == 1 || a.shape(1) == 1)));
  if (!ok) {
    std::string shape;
    for (py::ssize_t i = 0; i < nd; ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
    if (nd == 1) shape += ",";
    throw std::invalid_argument(std::string(where) + " (shape (" + shape +
                                ")) must have 3 entries: shape (3,), (3, 1) or (1, 3)");
  }
  const auto flat = a.attr("reshape")(-1).cast<ArrayLike>();
  const auto view = flat.unchecked<1>();
  return {view(0), view(1), view(2)};
}

/// "Name(a=[...], b=...)" from the named attributes of a bound object.
inline std::string repr_fields(const py::object& obj, const char* name,
                               std::initializer_list<const char*> fields) {
  std::string out = std::string(name) + "(";
  bool first = true;
  for (const char* f : fields) {
    py::object v = obj.attr(f);
    if (py::hasattr(v, "tolist")) v = v.attr("tolist")();
    out += (first ? "" : ", ") + std::string(f) + "=" + py::repr(v).cast<std::string>();
    first = false;
  }
  return out + ")";
}

}  // namespace quadrobust::bindings
