// instance_guard.hpp's sweep and __setstate__ (the reasoning is in the header).
#include "instance_guard.hpp"

#include <cstring>
#include <string>
#include <unordered_map>
#include <unordered_set>

// Reads pybind11's function records and instance flags (pybind11/detail); their layout is
// that of pybind11 3.x.
static_assert(PYBIND11_VERSION_MAJOR >= 3, "bindings/instance_guard.cpp needs pybind11 >= 3.0");

namespace quadrobust::bindings {

namespace {

using Dispatch = py::handle (*)(py::detail::function_call&);

/// What the guard keeps of each overload it wraps: the dispatch function it had, the first
/// argument to check, and the Python name to quote in the error ("QFilter.update";
/// property functions have no name of their own).
struct Guarded {
  Dispatch original;
  std::size_t first_checked;
  std::string where;
};

/// Keyed by function record: records live as long as the module, so their addresses are
/// stable. Filled once at import (GIL held), only read afterwards.
std::unordered_map<const py::detail::function_record*, Guarded>& guarded_overloads() {
  static std::unordered_map<const py::detail::function_record*, Guarded> table;
  return table;
}

std::string qualname(py::handle cls) { return py::str(cls.attr("__qualname__")).cast<std::string>(); }

[[noreturn]] void refuse(PyObject* obj, const std::string& where) {
  const std::string name = qualname(py::type::handle_of(obj));
  throw py::type_error(name + " object was not initialised (it was made by " + name +
                       ".__new__ and given neither __init__ nor __setstate__), so " + where +
                       " cannot use it");
}

/// Raises TypeError if `arg` (or, one level down, an item of a tuple or list it is) was
/// never initialised. `where` names the function that was called. This runs for every
/// argument of every call, so the usual answers come from type flags: bound classes are
/// heap types, while floats, ints, strings and numpy arrays are not.
void refuse_uninitialised(PyObject* arg, const std::string& where) {
  PyTypeObject* const type = Py_TYPE(arg);
  if (PyType_HasFeature(type, Py_TPFLAGS_HEAPTYPE)) {
    if (is_uninitialised(arg)) refuse(arg, where);
  } else if (PyType_HasFeature(type, Py_TPFLAGS_TUPLE_SUBCLASS | Py_TPFLAGS_LIST_SUBCLASS)) {
    // A list or tuple converts to std::vector<T> item by item, and *args arrive as a
    // tuple. (Dicts are left alone: **kwargs of the params classes go through the guarded
    // field setters, and deepcopy's memo may hold an object it is about to restore.)
    PyObject* const* items = PySequence_Fast_ITEMS(arg);
    for (Py_ssize_t i = 0; i < PySequence_Fast_GET_SIZE(arg); ++i) {
      if (is_uninitialised(items[i])) refuse(items[i], where);
    }
  }
}

/// What every guarded overload runs: refuse uninitialised arguments, then the original.
py::handle guarded_dispatch(py::detail::function_call& call) {
  const Guarded& guarded = guarded_overloads().at(&call.func);
  for (std::size_t i = guarded.first_checked; i < call.args.size(); ++i) {
    if (call.args[i]) refuse_uninitialised(call.args[i].ptr(), guarded.where);
  }
  return guarded.original(call);
}

/// The function record behind a pybind11 function (unwrapping instance methods), or null
/// for anything else (Python functions, builtins, None).
py::detail::function_record* record_of(py::handle callable) {
  const py::handle fn = py::detail::get_function(callable);
  if (!fn || !PyCFunction_Check(fn.ptr())) return nullptr;
  PyObject* self = PyCFunction_GET_SELF(fn.ptr());
  return self ? py::detail::function_record_ptr_from_PyObject(self) : nullptr;
}

void guard_function(py::handle callable, const std::string& where) {
  for (auto* rec = record_of(callable); rec != nullptr; rec = rec->next) {
    if (rec->impl == &guarded_dispatch) continue;  // reached twice (an alias of a function)
    // A constructor's first argument is pybind11's pointer to the object being built (not a
    // Python object); __setstate__'s first is the fresh object it is there to restore.
    const bool fresh_self = rec->is_constructor || std::strcmp(rec->name, "__setstate__") == 0;
    guarded_overloads()[rec] = Guarded{rec->impl, fresh_self ? 1U : 0U, where};
    rec->impl = &guarded_dispatch;
  }
}

/// A class or module attribute called `where`: a function, an instance method, a static or
/// class method or a property (its getter, setter and deleter).
void guard_attribute(py::handle value, const std::string& where) {
  if (PyObject_TypeCheck(value.ptr(), &PyProperty_Type)) {
    guard_function(value.attr("fget"), where);
    guard_function(value.attr("fset"), "setting " + where);
    guard_function(value.attr("fdel"), "deleting " + where);
  } else if (PyObject_TypeCheck(value.ptr(), &PyStaticMethod_Type) ||
             PyObject_TypeCheck(value.ptr(), &PyClassMethod_Type)) {
    guard_function(value.attr("__func__"), where);
  } else {
    guard_function(value, where);
  }
}

/// pybind11's common base of every bound class (pybind11_object).
PyTypeObject* instance_base() {
  return reinterpret_cast<PyTypeObject*>(py::detail::get_internals().instance_base);
}

bool is_bound_class(py::handle value) {
  return PyType_Check(value.ptr()) &&
         PyType_IsSubtype(reinterpret_cast<PyTypeObject*>(value.ptr()), instance_base());
}

/// The class's (or module's) own attributes: a copy, as guarding may replace some.
py::dict own_attributes(py::handle owner) { return py::dict(owner.attr("__dict__")); }

void guard_class(py::handle cls, std::unordered_set<PyObject*>& seen) {
  if (!seen.insert(cls.ptr()).second) return;
  const py::dict attributes = own_attributes(cls);
  if (attributes.contains("__setstate__")) {
    const auto* rec = record_of(attributes["__setstate__"]);
    if (rec != nullptr && rec->is_constructor) {
      define_live_setstate(cls, nullptr,
                           "Restore an object made by __new__ (what pickle does); on an "
                           "initialised object it raises TypeError.");
    }
  }
  const std::string prefix = qualname(cls) + ".";
  for (auto item : own_attributes(cls)) {
    if (is_bound_class(item.second)) {
      guard_class(item.second, seen);
    } else {
      guard_attribute(item.second, prefix + py::str(item.first).cast<std::string>());
    }
  }
}

}  // namespace

// pybind11 registers every value it constructs or wraps (owned, copied or referenced), so
// "not registered" is exactly "never initialised".
bool is_uninitialised(py::handle obj) {
  static PyTypeObject* const base = instance_base();
  if (!obj) return false;
  // Bound classes are heap types that inherit pybind11's __new__: two cheap tests answer
  // for most objects before the walk through the MRO.
  PyTypeObject* const type = Py_TYPE(obj.ptr());
  if (!PyType_HasFeature(type, Py_TPFLAGS_HEAPTYPE)) return false;
  if (type->tp_new != base->tp_new && !PyType_IsSubtype(type, base)) return false;
  auto* inst = reinterpret_cast<py::detail::instance*>(obj.ptr());
  if (inst->simple_layout) return !inst->simple_instance_registered;
  for (const auto& v_h : py::detail::values_and_holders(inst)) {
    if (!v_h.instance_registered()) return true;
  }
  return false;
}

void define_live_setstate(py::handle cls, LiveSetstate live, const char* doc) {
  const py::object restore = own_attributes(cls)["__setstate__"];
  const std::string name = qualname(cls);
  py::cpp_function setstate(
      [restore, live, name](py::handle self, const py::object& state) {
        if (is_uninitialised(self)) {
          restore(self, state);
        } else if (live) {
          live(self, state);
        } else {
          throw py::type_error(name + ".__setstate__: this " + name +
                               " is already initialised; __setstate__ only restores an "
                               "object made by " + name + ".__new__ (as pickle does). Build "
                               "a new " + name + " instead.");
        }
      },
      py::name("__setstate__"), py::is_method(cls), py::arg("state"), doc);
  // pybind11 treats every function named __setstate__ as a constructor and skips it on a
  // live object; this one decides for itself, so it dispatches as an ordinary method.
  record_of(setstate)->is_constructor = false;
  py::setattr(cls, "__setstate__", setstate);
}

void guard_uninitialised_objects(py::module_& m) {
  std::unordered_set<PyObject*> seen;
  for (auto item : own_attributes(m)) {
    if (is_bound_class(item.second)) {
      guard_class(item.second, seen);
    } else {
      guard_attribute(item.second, py::str(item.first).cast<std::string>());
    }
  }
}

}  // namespace quadrobust::bindings
