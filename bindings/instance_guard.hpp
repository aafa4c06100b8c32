#pragma once
// Objects that were never initialised.
//
// `Cls.__new__(Cls)` (what pickle and RunResult.load do before __setstate__) makes a
// Python object whose C++ value is raw, unconstructed memory. pybind11 hands that memory
// to any bound function that receives the object: reads return garbage, and a member
// with a pointer inside (an Eigen matrix, a std::vector) crashes the interpreter.
//
// guard_uninitialised_objects(m) makes every function of the module (methods, property
// getters and setters, operators, static and free functions, every overload) refuse such
// an object with a TypeError naming its class. The check sits at the one place every call
// passes: each overload's dispatch function (pybind11's function_record::impl), which the
// sweep wraps once at import. So no method needs a check of its own, and classes added
// later are covered without doing anything. Cost: a hash lookup and a type check per
// argument per call.
//
// The same sweep gives __setstate__ the meaning Python users expect on a live object
// (pybind11 alone silently ignores it there): see define_live_setstate.

#include <pybind11/pybind11.h>

#include <functional>

namespace quadrobust::bindings {

namespace py = pybind11;

/// True if `obj` is an object of a bound class whose C++ value was never constructed: made
/// by Cls.__new__ and given neither __init__ nor __setstate__.
bool is_uninitialised(py::handle obj);

/// Applies `state` to an initialised object (see define_live_setstate).
using LiveSetstate = std::function<void(py::handle self, const py::object& state)>;

/// Replaces the class's pybind11 __setstate__ (from py::pickle: it builds a fresh object
/// from the state, and silently does nothing on a live one) by one that
///   - on an object made by Cls.__new__ (pickle's contract) restores it as before;
///   - on a live object calls `live(self, state)`, or, if `live` is empty, raises TypeError
///     saying that __setstate__ only restores fresh objects.
/// Call after .def(py::pickle(...)).
void define_live_setstate(py::handle cls, LiveSetstate live, const char* doc);

/// The sweep described at the top of this file, over every function and bound class of
/// `m`. Classes whose __setstate__ is still pybind11's get the refusing live meaning.
/// Call once, at the end of the module definition.
void guard_uninitialised_objects(py::module_& m);

}  // namespace quadrobust::bindings
