// Bindings for cpp/include/quadrobust/sim/batch.hpp: simulate_batch (many scenarios in one
// C++ call, GIL released, metrics only) and its per-run BatchRunResult.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <memory>
#include <string>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/sim/batch.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

/// The Python error a signal handler raised during the batch (KeyboardInterrupt for Ctrl-C).
struct BatchSignals {
  std::unique_ptr<py::error_already_set> error;
};

bool poll_signals(void* context) {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() == 0) return false;
  static_cast<BatchSignals*>(context)->error = std::make_unique<py::error_already_set>();
  return true;
}

bool on_main_thread() {
  static const unsigned long ident =
      py::module_::import("threading").attr("main_thread")().attr("ident").cast<unsigned long>();
  return PyThread_get_thread_ident() == ident;
}

BatchRunStatus status_from_name(const std::string& name) {
  for (BatchRunStatus s : {BatchRunStatus::completed, BatchRunStatus::diverged, BatchRunStatus::interrupted,
                           BatchRunStatus::invalid, BatchRunStatus::not_run}) {
    if (to_string(s) == name) return s;
  }
  throw py::value_error("BatchRunResult state: unknown status '" + name + "'");
}

py::tuple metric_array(const std::array<double, 6>& v) {
  return py::make_tuple(v[0], v[1], v[2], v[3], v[4], v[5]);
}

std::array<double, 6> metric_array_from(const py::handle& h) {
  const auto t = h.cast<py::tuple>();
  if (t.size() != 6) throw py::value_error("BatchRunResult state: a metric needs 6 values");
  std::array<double, 6> v{};
  for (std::size_t i = 0; i < 6; ++i) v[i] = t[i].cast<double>();
  return v;
}

}  // namespace

void define_batch(py::module_& m) {
  py::class_<BatchRunResult>(
      m, "BatchRunResult",
      "One run of simulate_batch: a SimulationLog without series (status, metrics, message, "
      "steps, wall time).")
      .def_property_readonly(
          "status", [](const BatchRunResult& r) { return std::string(to_string(r.status)); },
          "'completed', 'diverged', 'interrupted', 'invalid' (not flown: message names the "
          "index and the field) or 'not_run' (the batch was interrupted before it)")
      .def_readonly("metrics", &BatchRunResult::metrics,
                    "RunMetrics over the scenario's metrics window (samples 0 if no step fell in it)")
      .def_readonly("message", &BatchRunResult::message,
                    "'ok', why the run stopped, or 'scenarios[i]: <validation error>'")
      .def_readonly("divergence_time", &BatchRunResult::divergence_time, "when it diverged [s]")
      .def_readonly("steps", &BatchRunResult::steps, "control steps completed")
      .def_readonly("wall_seconds", &BatchRunResult::wall_seconds,
                    "the run's construction and stepping [s]")
      .def_readonly("allocation_fallbacks", &BatchRunResult::allocation_fallbacks,
                    "steps on which the attitude optimiser fell back to the analytical solution")
      .def_readonly("hover_reference", &BatchRunResult::hover_reference,
                    "the reference was a hover point (X-Y areas defined)")
      .def_property_readonly(
          "diverged", [](const BatchRunResult& r) { return r.status == BatchRunStatus::diverged; },
          "True if the divergence check stopped the run")
      .def("__repr__",
           [](const BatchRunResult& r) {
             return "BatchRunResult(status='" + std::string(to_string(r.status)) + "', steps=" +
                    std::to_string(r.steps) + ", message=" + py::repr(py::str(r.message)).cast<std::string>() + ")";
           })
      .def(py::pickle(
          [](const BatchRunResult& r) {
            const RunMetrics& mt = r.metrics;
            return py::make_tuple(std::string(to_string(r.status)), r.message, r.divergence_time, r.steps,
                                  r.wall_seconds, r.allocation_fallbacks, r.hover_reference,
                                  metric_array(mt.rms), metric_array(mt.max), mt.xy_hull_area,
                                  mt.xy_ellipse_area, mt.window_start, mt.samples);
          },
          [](const py::tuple& t) {
            if (t.size() != 13) throw py::value_error("BatchRunResult state: expected 13 entries");
            BatchRunResult r;
            r.status = status_from_name(t[0].cast<std::string>());
            r.message = t[1].cast<std::string>();
            r.divergence_time = t[2].cast<double>();
            r.steps = t[3].cast<long>();
            r.wall_seconds = t[4].cast<double>();
            r.allocation_fallbacks = t[5].cast<long>();
            r.hover_reference = t[6].cast<bool>();
            r.metrics.rms = metric_array_from(t[7]);
            r.metrics.max = metric_array_from(t[8]);
            r.metrics.xy_hull_area = t[9].cast<double>();
            r.metrics.xy_ellipse_area = t[10].cast<double>();
            r.metrics.window_start = t[11].cast<double>();
            r.metrics.samples = t[12].cast<long>();
            return r;
          }));

  m.def(
      "simulate_batch",
      [](const std::vector<Scenario>& scenarios, bool check_first) {
        if (check_first) validate_batch(scenarios);
        // Ctrl-C as simulate(): polled on Python's main thread only (worker threads get no
        // signals), taking the GIL for the moment of the poll.
        BatchSignals signals;
        InterruptPoll interrupt;
        if (on_main_thread()) {
          interrupt.poll = &poll_signals;
          interrupt.context = &signals;
        }
        std::vector<BatchRunResult> results;
        {
          py::gil_scoped_release release;
          results = simulate_batch(scenarios, interrupt);
        }
        if (signals.error) {
          signals.error->restore();  // KeyboardInterrupt (or what the handler raised)
          throw py::error_already_set();
        }
        return results;
      },
      py::arg("scenarios"), py::arg("check_first") = false,
      "Fly each scenario in order in one C++ call (GIL released), metrics only: log_series is "
      "forced off, so the metrics equal simulate(scenario).metrics() bit for bit and memory does "
      "not grow with the durations. Returns one BatchRunResult per scenario, in order. A "
      "scenario that does not validate is reported in its result (status 'invalid', message "
      "'scenarios[i]: ...' naming the field) and the batch goes on; check_first=True instead "
      "raises that ValueError before any run. Serial inside the call: run batches on several "
      "threads or processes for parallelism. Ctrl-C on the main thread stops it "
      "(KeyboardInterrupt).");
}

}  // namespace quadrobust::bindings
