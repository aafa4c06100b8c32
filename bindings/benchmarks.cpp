// Python bindings of the timing helpers behind `quadrobust bench`.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "quadrobust/control/allocation_timing.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

void define_benchmarks(py::module_& m) {
  m.def("helix_allocation_commands", &helix_allocation_commands, py::arg("n"), py::arg("dt") = 1e-3,
        py::arg("seed") = 1,
        "(n, 3) virtual controls mu [m/s^2] along the default helix plus coloured noise: "
        "the command sequence the allocation benchmark uses.");
  m.def(
      "benchmark_allocation",
      [](const py::object& method, long calls, std::uint64_t seed, int repetitions, double dt,
         const py::object& warm_start) {
        AttitudeAllocatorParams params;
        const py::module_ core = py::module_::import("quadrobust._core");
        params.method = py::cast<AllocationMethod>(core.attr("AllocationMethod")(method));
        params.warm_start = py::cast<AllocationStart>(core.attr("AllocationStart")(warm_start));
        const RowMatrix<3> mu = helix_allocation_commands(calls, dt, seed);
        AllocationTiming t;
        {
          py::gil_scoped_release release;
          t = time_allocation(params, mu, 0.06108652381980153, dt, repetitions);
        }
        py::dict d;
        d["microseconds_per_call"] = t.microseconds_per_call;
        d["mean_iterations"] = t.mean_iterations;
        d["bound_share"] = t.bound_share;
        d["fallbacks"] = t.fallbacks;
        d["calls"] = t.calls;
        d["repetitions"] = t.repetitions;
        return d;
      },
      py::arg("method"), py::arg("calls") = 200000, py::arg("seed") = 1, py::arg("repetitions") = 3,
      py::arg("dt") = 1e-3, py::arg("warm_start") = "previous_or_closed_form",
      "Time one allocation method ('analytical', 'slsqp', 'fast', default AttitudeAllocatorParams "
      "otherwise) over helix_allocation_commands(calls) in C++, with the given warm_start "
      "('previous_or_closed_form' or 'previous'); yaw reference 3.5 deg. "
      "Returns a dict: microseconds_per_call (best repetition), mean_iterations, bound_share, "
      "fallbacks, calls, repetitions.");
}

}  // namespace quadrobust::bindings
