#pragma once
// Enums as Python sees them: a pybind11 enum that also accepts its names as
// strings wherever it is expected (scenario.position_dob.mode = "oracle"); an
// unknown name raises ValueError listing the valid ones.

#include <pybind11/pybind11.h>

#include <initializer_list>
#include <stdexcept>
#include <string>
#include <tuple>

namespace quadrobust::bindings {

namespace py = pybind11;

template <typename E>
struct EnumValue {
  const char* name;
  E value;
  const char* doc;
};

template <typename E>
py::enum_<E> bind_string_enum(py::module_& m, const char* name, const char* doc,
                              std::initializer_list<EnumValue<E>> values) {
  py::enum_<E> e(m, name, doc);
  std::string valid;
  for (const auto& v : values) {
    e.value(v.name, v.value, v.doc);
    valid += (valid.empty() ? "" : ", ") + std::string("'") + v.name + "'";
  }
  const std::string type_name = name;
  e.def(py::init([e, type_name, valid](const std::string& text) {
          py::object members = e.attr("__members__");
          if (!members.contains(text)) {
            throw py::value_error(type_name + " ('" + text + "') must be one of " + valid);
          }
          return members[text.c_str()].cast<E>();
        }),
        py::arg("name"), "From the name as a string.");
  py::implicitly_convertible<py::str, E>();
  return e;
}

/// Re-defines an enum field of a bound struct so that assigning a string goes through
/// the enum's name lookup (ValueError listing the valid names) instead of pybind11's
/// generic TypeError. Call after ParamsClass::finish().
template <typename T, typename E>
void enum_property(py::class_<T>& cls, const char* name, E T::*member, const char* doc,
                   const py::enum_<E>& enum_type) {
  py::object type = enum_type;
  cls.def_property(
      name, [member](const T& self) { return self.*member; },
      [member, type, name](T& self, const py::object& value) {
        if (py::isinstance<py::str>(value)) {
          self.*member = type(value).template cast<E>();
        } else if (py::isinstance(value, type)) {
          self.*member = value.cast<E>();
        } else {
          // pybind11 would raise RuntimeError "Unable to cast ..." for an int or a list
          throw py::type_error(std::string(name) + " must be a " +
                               py::str(type.attr("__name__")).cast<std::string>() +
                               " or its name as a string, not " +
                               py::str(py::type::of(value).attr("__name__")).cast<std::string>());
        }
      },
      doc);
}

}  // namespace quadrobust::bindings
