// pickle_support.hpp's __reduce_ex__ / __reduce__ (the reasoning is in the header).
#include "pickle_support.hpp"

#include <string>

namespace quadrobust::bindings {

namespace {

/// True if the class or one of its bound bases defines __setstate__ (py::pickle).
bool has_pickle_support(py::handle cls) {
  for (py::handle base : cls.attr("__mro__")) {
    if (base.ptr() == reinterpret_cast<PyObject*>(&PyBaseObject_Type)) continue;
    if (py::dict(base.attr("__dict__")).contains("__setstate__")) return true;
  }
  return false;
}

py::tuple reduce(py::handle self, bool picklable) {
  const py::handle cls = py::type::handle_of(self);
  if (!picklable) {
    throw py::type_error("cannot pickle '" + py::str(cls.attr("__qualname__")).cast<std::string>() +
                         "' object: it has no pickled form (pickle the parameters it was built "
                         "from instead)");
  }
  return py::make_tuple(py::module_::import("copyreg").attr("__newobj__"), py::make_tuple(cls),
                        self.attr("__getstate__")());
}

bool is_bound_class(py::handle value) {
  auto* base = reinterpret_cast<PyTypeObject*>(py::detail::get_internals().instance_base);
  return PyType_Check(value.ptr()) &&
         PyType_IsSubtype(reinterpret_cast<PyTypeObject*>(value.ptr()), base);
}

}  // namespace

void support_every_pickle_protocol(py::module_& m) {
  for (auto item : py::dict(m.attr("__dict__"))) {
    const py::handle cls = item.second;
    if (!is_bound_class(cls)) continue;
    const bool picklable = has_pickle_support(cls);
    const char* doc = picklable ? "Pickle support for every protocol: (copyreg.__newobj__, (cls,), "
                                  "self.__getstate__())."
                                : "Raises TypeError: this class has no pickled form.";
    py::setattr(cls, "__reduce_ex__",
                py::cpp_function([picklable](py::handle self, int) { return reduce(self, picklable); },
                                 py::name("__reduce_ex__"), py::is_method(cls), py::arg("protocol"), doc));
    py::setattr(cls, "__reduce__",
                py::cpp_function([picklable](py::handle self) { return reduce(self, picklable); },
                                 py::name("__reduce__"), py::is_method(cls), doc));
  }
}

}  // namespace quadrobust::bindings
