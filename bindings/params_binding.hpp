#pragma once
// One way to expose every plain Params/value struct to Python:
//   - keyword construction:  QuadrotorParams(mass=1.3, arm_length=0.2)
//     (unknown keywords raise TypeError listing the valid ones; the result is
//     validated, so a bad value raises ValueError naming the field)
//   - attribute access per field with its docstring
//   - readable __repr__ that eval() in the quadrobust namespace turns back into an equal
//     object (enums as DobMode.observer, nested params as their own reprs)
//   - __eq__, copy, pickling, to_dict(), and __setstate__ on a live object (it sets the
//     given fields, validated; pybind11 alone would ignore it)
// Field names and docstrings are declared once with .field(...).

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "binding_helpers.hpp"
#include "instance_guard.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

template <typename T, typename = void>
struct has_validate : std::false_type {};
template <typename T>
struct has_validate<T, std::void_t<decltype(std::declval<const T&>().validate())>>
    : std::true_type {};

template <typename T>
class ParamsClass {
 public:
  ParamsClass(py::module_& m, const char* name, const char* doc)
      : cls_(m, name, doc), name_(name), fields_(std::make_shared<std::vector<std::string>>()) {}

  template <typename Member>
  ParamsClass& field(const char* name, Member T::*member, const char* doc) {
    if constexpr (std::is_same_v<Member, bool>) {
      // pybind11's bool conversion takes anything with __bool__ (nan, 2.0 and None became
      // True/False without a word): a flag takes True or False (or a NumPy bool) only.
      const std::string owner = name_;
      const std::string field_name = name;
      cls_.def_property(
          name, [member](const T& self) { return self.*member; },
          [member, owner, field_name](T& self, const py::object& value) {
            const bool numpy_bool = py::hasattr(value, "dtype") && py::hasattr(value, "item") &&
                                    py::isinstance<py::bool_>(value.attr("item")());
            if (!py::isinstance<py::bool_>(value) && !numpy_bool) {
              throw py::type_error(owner + "." + field_name + " (" + py::repr(value).cast<std::string>() +
                                   ") must be True or False");
            }
            self.*member = value.cast<bool>();
          },
          doc);
    } else {
      cls_.def_readwrite(name, member, doc);
    }
    fields_->emplace_back(name);
    return *this;
  }

  /// A field whose Python form is not the member's own (a getter and a setter), listed
  /// with the others (keywords, repr, to_dict, equality, pickling).
  template <typename Getter, typename Setter>
  ParamsClass& property(const char* name, Getter&& getter, Setter&& setter, const char* doc) {
    cls_.def_property(name, std::forward<Getter>(getter), std::forward<Setter>(setter), doc);
    fields_->emplace_back(name);
    return *this;
  }

  /// Adds __init__(**kwargs), __repr__, __eq__, pickling and helpers; returns the class
  /// so callers can add methods.
  py::class_<T>& finish() {
    auto fields = fields_;
    const std::string name = name_;
    cls_.def(py::init([fields, name](const py::kwargs& kwargs) {
               T value{};
               assign(value, kwargs, *fields, name);
               if constexpr (has_validate<T>::value) value.validate();
               return value;
             }),
             ("Keyword construction; omitted fields keep their defaults. Valid keywords: " +
              join(*fields) + ".")
                 .c_str());
    cls_.def("__repr__", [fields, name](const T& self) {
      py::object obj = py::cast(self);
      std::string out = name + "(";
      for (std::size_t i = 0; i < fields->size(); ++i) {
        if (i) out += ", ";
        out += (*fields)[i] + "=" + eval_repr(plain(obj.attr((*fields)[i].c_str())));
      }
      return out + ")";
    });
    cls_.def("to_dict", [fields](const T& self) { return to_dict(self, *fields); },
             "The fields as a dict of plain Python values (lists for vectors).");
    // A plain class attribute (a tuple of the field names in declaration order): a
    // static property would lose its docstring in pybind11.
    cls_.attr("field_names") = py::tuple(py::cast(*fields));
    cls_.def(
        "__eq__",
        [fields](const T& a, const py::object& other) {
          if (!py::isinstance<T>(other)) return false;
          return to_dict(a, *fields).equal(to_dict(other.cast<const T&>(), *fields));
        },
        py::is_operator());
    cls_.attr("__hash__") = py::none();
    cls_.def("__copy__", [](const T& self) { return T(self); });
    cls_.def("__deepcopy__", [](const T& self, const py::dict&) { return T(self); }, py::arg("memo"));
    cls_.def(py::pickle([fields](const T& self) { return to_dict(self, *fields); },
                        [fields, name](const py::dict& state) {
                          T value{};
                          assign(value, state, *fields, name);
                          return value;
                        }));
    define_live_setstate(
        cls_,
        [fields, name](py::handle self, const py::object& state) {
          if (!py::isinstance<py::dict>(state)) {
            throw py::type_error(name + ".__setstate__: the state must be a dict of fields (" +
                                 join(*fields) + "), not " +
                                 py::str(py::type::handle_of(state).attr("__name__")).cast<std::string>());
          }
          T& live = self.cast<T&>();
          T updated = live;  // all or nothing: a rejected value leaves the object as it was
          assign(updated, py::reinterpret_borrow<py::dict>(state), *fields, name);
          if constexpr (has_validate<T>::value) updated.validate();
          live = updated;
        },
        "Set the fields in `state` (a dict; what __getstate__ returns). On an object made by "
        "__new__ (what pickle does) it restores the state as saved; on a live object it sets "
        "the given fields, keeps the others and validates, leaving the object unchanged if a "
        "value is rejected (unknown field: TypeError; bad value: ValueError).");
    if constexpr (has_validate<T>::value) {
      cls_.def("validate", &T::validate,
               "Raise ValueError naming the first field that is non-finite or out of range.");
    }
    return cls_;
  }

  py::class_<T>& cls() { return cls_; }

 private:
  static std::string join(const std::vector<std::string>& names) {
    std::string out;
    for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
    return out;
  }
  static py::object plain(const py::object& value) {
    return py::hasattr(value, "tolist") ? value.attr("tolist")() : value;
  }
  static py::dict to_dict(const T& self, const std::vector<std::string>& fields) {
    py::object obj = py::cast(self);
    py::dict d;
    for (const auto& f : fields) d[f.c_str()] = plain(obj.attr(f.c_str()));
    return d;
  }
  static void assign(T& value, const py::dict& kwargs, const std::vector<std::string>& fields,
                     const std::string& name) {
    py::object obj = py::cast(&value, py::return_value_policy::reference);
    for (const auto& item : kwargs) {
      const auto key = item.first.cast<std::string>();
      bool known = false;
      for (const auto& f : fields) known = known || f == key;
      if (!known) {
        throw py::type_error(name + "() got an unexpected keyword '" + key +
                             "'; valid keywords: " + join(fields));
      }
      obj.attr(key.c_str()) = item.second;
    }
  }

  py::class_<T> cls_;
  std::string name_;
  std::shared_ptr<std::vector<std::string>> fields_;
};

}  // namespace quadrobust::bindings
