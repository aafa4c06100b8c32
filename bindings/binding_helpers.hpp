#pragma once
// Small helpers shared by the binding files: checked array arguments and reprs.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <cmath>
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

/// repr(value), written so that eval() in the quadrobust namespace gives the value back:
/// enum members as `Type.member` (Python's own enum repr, `<Type.member: 1>`, is not
/// code), non-finite floats as float('inf') / float('nan'), numpy floats as plain floats,
/// lists and tuples item by item. Anything else is its own repr, so a nested params
/// object prints its own eval-able repr.
inline std::string eval_repr(py::handle value) {
  if (PyFloat_Check(value.ptr())) {
    const double x = PyFloat_AsDouble(value.ptr());
    if (std::isnan(x)) return "float('nan')";
    if (std::isinf(x)) return x > 0 ? "float('inf')" : "-float('inf')";
    return py::repr(py::float_(x)).cast<std::string>();
  }
  const py::handle type = py::type::handle_of(value);
  if (py::hasattr(type, "__members__") && py::hasattr(value, "name")) {
    return py::str(type.attr("__qualname__")).cast<std::string>() + "." +
           py::str(value.attr("name")).cast<std::string>();
  }
  const bool is_list = PyList_Check(value.ptr());
  if (is_list || PyTuple_Check(value.ptr())) {
    std::string out = is_list ? "[" : "(";
    std::size_t n = 0;
    for (py::handle item : value) out += (n++ ? ", " : "") + eval_repr(item);
    return out + (is_list ? "]" : n == 1 ? ",)" : ")");
  }
  return py::repr(value).cast<std::string>();
}

/// "Name(a=[...], b=...)" from the named attributes of a bound object.
inline std::string repr_fields(const py::object& obj, const char* name,
                               std::initializer_list<const char*> fields) {
  std::string out = std::string(name) + "(";
  bool first = true;
  for (const char* f : fields) {
    py::object v = obj.attr(f);
    if (py::hasattr(v, "tolist")) v = v.attr("tolist")();
    out += (first ? "" : ", ") + std::string(f) + "=" + eval_repr(v);
    first = false;
  }
  return out + ")";
}

}  // namespace quadrobust::bindings
