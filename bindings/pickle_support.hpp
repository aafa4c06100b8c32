#pragma once
// Every pickle protocol, for every bound class.
//
// pybind11's py::pickle defines __getstate__/__setstate__, which pickle uses from
// protocol 2 on. Protocols 0 and 1 (and a bare obj.__reduce__()) go through
// copyreg._reduce_ex instead, which calls pybind11's base class as a constructor; that
// throws a C++ exception through CPython and aborts the interpreter (SIGABRT), for any
// bound class, picklable or not.
//
// support_every_pickle_protocol(m) gives each bound class of `m` its own __reduce_ex__
// and __reduce__, used by every protocol:
//   - a class with pickle support reduces to (copyreg.__newobj__, (cls,), __getstate__()),
//     exactly what protocol 2+ did before: unpickling calls cls.__new__(cls) and then
//     __setstate__(state), and protocol 2+ pickles are the same bytes as before;
//   - any other class raises TypeError("cannot pickle 'X' object"), as protocol 2+
//     already did.

#include <pybind11/pybind11.h>

namespace quadrobust::bindings {

namespace py = pybind11;

/// Call at the end of the module definition, before guard_uninitialised_objects (which then
/// also guards these functions).
void support_every_pickle_protocol(py::module_& m);

}  // namespace quadrobust::bindings
