// Bindings for the frequency estimators (cpp/include/quadrobust/observers/
// frequency_estimator_*.hpp, frequency_lock_detector.hpp): the adaptive-notch
// SignalFrequencyEstimator, the RotorSpeedFrequencyEstimator and the FrequencyLockDetector.
// Besides the per-sample update(), each estimator has track(), the same loop over a
// whole recorded signal in one C++ call with the GIL released.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "binding_helpers.hpp"
#include "params_binding.hpp"
#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"
#include "quadrobust/observers/frequency_estimator_signal.hpp"
#include "quadrobust/observers/frequency_lock_detector.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

using Rows = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_text(const py::array& a) {
  std::string shape;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
  if (a.ndim() == 1) shape += ",";
  return "(" + shape + ")";
}

std::string repr_of(const py::object& value) { return py::repr(value).cast<std::string>(); }

/// SignalFrequencyEstimator.track over an (n,) signal or (n, c) rows, c in 1..3.
py::dict track_signal(SignalFrequencyEstimator& est, const Rows& signal) {
  const bool one_dim = signal.ndim() == 1;
  if (!(one_dim || (signal.ndim() == 2 && signal.shape(1) >= 1 && signal.shape(1) <= 3))) {
    throw std::invalid_argument("SignalFrequencyEstimator.track.signal (shape " + shape_text(signal) +
                                ") must be (n,) or (n, c) with c = 1, 2 or 3 channels per row");
  }
  const py::ssize_t n = signal.shape(0);
  const py::ssize_t columns = one_dim ? 1 : signal.shape(1);
  py::array_t<double> frequency(n), ratio(n);
  py::array_t<bool> locked(n);
  double* f = frequency.mutable_data();
  double* r = ratio.mutable_data();
  bool* l = locked.mutable_data();
  const double* in = signal.data();
  {
    py::gil_scoped_release release;
    Eigen::Vector3d sample = Eigen::Vector3d::Zero();
    for (py::ssize_t k = 0; k < n; ++k) {
      for (py::ssize_t c = 0; c < columns; ++c) sample(c) = in[k * columns + c];
      f[k] = est.update(sample);
      r[k] = est.lock_ratio();
      l[k] = est.locked();
    }
  }
  py::dict out;
  out["frequency"] = frequency;
  out["locked"] = locked;
  out["lock_ratio"] = ratio;
  return out;
}

}  // namespace

void define_frequency(py::module_& m) {
  // ---- lock detector
  ParamsClass<FrequencyLockDetectorParams>(
      m, "FrequencyLockDetectorParams",
      "Lock detector of a notch frequency estimate: rho = 1 - <e^2>/<u^2> (power the notch "
      "removes over its input power, exponential window), locked when rho >= lock_ratio, "
      "unlocked when rho < unlock_ratio; never locked during the first window_time or while "
      "the input power is <= min_input_power. Defaults 0.6 / 0.4: lock needs SNR >= 1.8 dB at "
      "the notch input, kept down to -1.8 dB.")
      .field("window_time", &FrequencyLockDetectorParams::window_time,
             "[s] > 0: time constant of the power averages (default 1)")
      .field("lock_ratio", &FrequencyLockDetectorParams::lock_ratio,
             "in (unlock_ratio, 1]: lock when rho >= this (default 0.6)")
      .field("unlock_ratio", &FrequencyLockDetectorParams::unlock_ratio,
             "in [0, lock_ratio): unlock when rho < this (default 0.4)")
      .field("min_input_power", &FrequencyLockDetectorParams::min_input_power,
             "[input unit^2] >= 0: no lock while the input power is <= this (default 0)")
      .finish()
      .def("validate_sampling", &FrequencyLockDetectorParams::validate_sampling, py::arg("dt"),
           "validate() plus dt > 0.");

  py::class_<FrequencyLockDetector>(
      m, "FrequencyLockDetector",
      "Removed-power lock detector with hysteresis (see FrequencyLockDetectorParams). "
      "update() allocates nothing. Copies keep the state; pickling restores a fresh detector.")
      .def(py::init<const FrequencyLockDetectorParams&, double>(), py::arg("params"), py::arg("dt"),
           "Validate params for the sample time dt [s].")
      .def("update", &FrequencyLockDetector::update, py::arg("input_square"), py::arg("residual_square"),
           "One sample: the sum over channels of u^2 (notch input) and of e^2 (notch output), "
           "both finite and >= 0. Returns locked.")
      .def("reset", &FrequencyLockDetector::reset, "Empty averages, unlocked, warm-up restarted.")
      .def_property_readonly("locked", &FrequencyLockDetector::locked, "The verdict (bool).")
      .def_property_readonly("ratio", &FrequencyLockDetector::ratio,
                             "rho = 1 - residual power / input power (0 while the input power is 0).")
      .def_property_readonly("input_power", &FrequencyLockDetector::input_power,
                             "Bias-corrected window average of input_square.")
      .def_property_readonly("residual_power", &FrequencyLockDetector::residual_power,
                             "Bias-corrected window average of residual_square.")
      .def_property_readonly("params", [](const FrequencyLockDetector& d) { return d.params(); },
                             "The parameters (a copy).")
      .def_property_readonly("dt", &FrequencyLockDetector::dt, "Sample time [s].")
      .def("__copy__", [](const FrequencyLockDetector& d) { return FrequencyLockDetector(d); },
           "A copy, state included.")
      .def("__deepcopy__",
           [](const FrequencyLockDetector& d, const py::dict&) { return FrequencyLockDetector(d); },
           py::arg("memo"), "A copy, state included.")
      .def("__repr__",
           [](const FrequencyLockDetector& d) {
             return "FrequencyLockDetector(params=" + repr_of(py::cast(d.params())) +
                    ", dt=" + repr_of(py::float_(d.dt())) + ")";
           })
      .def(py::pickle(
          [](const FrequencyLockDetector& d) { return py::make_tuple(d.params(), d.dt()); },
          [](const py::tuple& state) {
            if (state.size() != 2) {
              throw std::invalid_argument("FrequencyLockDetector pickle state must be (params, dt)");
            }
            return FrequencyLockDetector(state[0].cast<FrequencyLockDetectorParams>(), state[1].cast<double>());
          }));

  // ---- signal-based estimator
  ParamsClass<SignalFrequencyEstimatorParams>(
      m, "SignalFrequencyEstimatorParams",
      "Adaptive lattice notch frequency estimator (Regalia, IEEE Trans. SP 39(9), 1991), exact "
      "gradient, normalised Gauss-Newton step with forgetting time adaptation_time, projected onto "
      "[min_frequency, max_frequency]; n_harmonics notches at k w0 share one frequency; up to 3 "
      "channels share one frequency. For harmonic-rich signals keep max_frequency <= 2 "
      "min_frequency. SI units (rad/s, s).")
      .field("initial_frequency", &SignalFrequencyEstimatorParams::initial_frequency,
             "[rad/s] in [min_frequency, max_frequency]: start and reset value (default 15; not clamped)")
      .field("min_frequency", &SignalFrequencyEstimatorParams::min_frequency,
             "[rad/s] > 0: lower bound of the estimate (default 10)")
      .field("max_frequency", &SignalFrequencyEstimatorParams::max_frequency,
             "[rad/s] > min_frequency: upper bound of the estimate (default 20)")
      .field("n_harmonics", &SignalFrequencyEstimatorParams::n_harmonics,
             "H in [1, 8]: notches at k w0, k = 1..H (default 1)")
      .field("channels", &SignalFrequencyEstimatorParams::channels,
             "in [1, 3]: entries of each input sample used, sharing one frequency (default 3)")
      .field("notch_bandwidth", &SignalFrequencyEstimatorParams::notch_bandwidth,
             "B [rad/s] > 0: -3 dB width of every notch (default 5)")
      .field("adaptation_time", &SignalFrequencyEstimatorParams::adaptation_time,
             "[s] > 0: forgetting time constant of the adaptation (default 0.5; ramp lag ~ this)")
      .field("lock", &SignalFrequencyEstimatorParams::lock,
             "FrequencyLockDetectorParams of the lock detector on input vs residual power")
      .finish()
      .def("validate_sampling", &SignalFrequencyEstimatorParams::validate_sampling, py::arg("dt"),
           "validate() plus, for sample time dt [s]: n_harmonics * max_frequency + "
           "notch_bandwidth / 2 below the Nyquist frequency pi/dt.");

  py::class_<SignalFrequencyEstimator>(
      m, "SignalFrequencyEstimator",
      "Fundamental w0 [rad/s] of a periodic signal (e.g. the DOB disturbance estimate) by an "
      "adaptive lattice notch filter, with a lock detector. update() allocates nothing. Copies "
      "keep the state; pickling restores a freshly reset estimator.")
      .def(py::init<const SignalFrequencyEstimatorParams&, double>(), py::arg("params"), py::arg("dt"),
           "Validate params for the sample time dt [s] (validate_sampling).")
      .def("update", py::overload_cast<double>(&SignalFrequencyEstimator::update), py::arg("signal"),
           "One sample of a one-channel signal (channel 0; the others get 0). Returns w0 [rad/s].")
      .def(
          "update",
          [](SignalFrequencyEstimator& est, const ArrayLike& signal) {
            return est.update(vec3(signal, "SignalFrequencyEstimator.update.signal"));
          },
          py::arg("signal"),
          "One sample of 3 channels (the first `channels` are used). Returns w0 [rad/s].")
      .def("track", &track_signal, py::arg("signal"),
           "update() over a whole signal, (n,) or (n, c) with c <= 3 channels (missing ones are "
           "0), continuing from the current state, GIL released. Returns a dict of (n,) arrays: "
           "frequency [rad/s], locked (bool), lock_ratio.")
      .def(
          "reset",
          [](SignalFrequencyEstimator& est, const py::object& frequency) {
            if (frequency.is_none()) {
              est.reset();
            } else {
              est.reset(frequency.cast<double>());
            }
          },
          py::arg("frequency") = py::none(),
          "Restart (notch states zero, adaptation and lock restarted) at `frequency` [rad/s], "
          "which must lie in the limits, or at initial_frequency if None.")
      .def_property_readonly("frequency", &SignalFrequencyEstimator::frequency,
                             "Current estimate w0 [rad/s], always within the limits.")
      .def_property_readonly("locked", &SignalFrequencyEstimator::locked,
                             "Trust frequency only while True: the lock detector locks and the "
                             "estimate is off the limits.")
      .def_property_readonly("lock_ratio", &SignalFrequencyEstimator::lock_ratio,
                             "Fraction of the input power the notch cascade removes (window average).")
      .def_property_readonly("at_limit", &SignalFrequencyEstimator::at_limit,
                             "True when the estimate rests on min_frequency or max_frequency.")
      .def_property_readonly("residual",
                             [](const SignalFrequencyEstimator& e) { return Eigen::Vector3d(e.residual()); },
                             "Output of the notch cascade at the last sample, per channel.")
      .def_property_readonly("lock_detector", [](const SignalFrequencyEstimator& e) { return e.lock_detector(); },
                             "The lock detector (a copy, state included).")
      .def_property_readonly("params", [](const SignalFrequencyEstimator& e) { return e.params(); },
                             "The parameters (a copy).")
      .def_property_readonly("dt", &SignalFrequencyEstimator::dt, "Sample time [s].")
      .def("__copy__", [](const SignalFrequencyEstimator& e) { return SignalFrequencyEstimator(e); },
           "A copy, state included.")
      .def("__deepcopy__",
           [](const SignalFrequencyEstimator& e, const py::dict&) { return SignalFrequencyEstimator(e); },
           py::arg("memo"), "A copy, state included.")
      .def("__repr__",
           [](const SignalFrequencyEstimator& e) {
             return "SignalFrequencyEstimator(params=" + repr_of(py::cast(e.params())) +
                    ", dt=" + repr_of(py::float_(e.dt())) + ")";
           })
      .def(py::pickle(
          [](const SignalFrequencyEstimator& e) { return py::make_tuple(e.params(), e.dt()); },
          [](const py::tuple& state) {
            if (state.size() != 2) {
              throw std::invalid_argument("SignalFrequencyEstimator pickle state must be (params, dt)");
            }
            return SignalFrequencyEstimator(state[0].cast<SignalFrequencyEstimatorParams>(),
                                            state[1].cast<double>());
          }));

  // ---- rotor-speed (telemetry) estimator
  ParamsClass<RotorSpeedFrequencyEstimatorParams>(
      m, "RotorSpeedFrequencyEstimatorParams",
      "w0 = ratio x mean |rotor speed|, first-order low-pass (ArduPilot's RPM / ESC-telemetry "
      "harmonic-notch mode), output limited to [min_frequency, max_frequency]. SI units.")
      .field("ratio", &RotorSpeedFrequencyEstimatorParams::ratio,
             "[-] > 0: w0 / mean rotor speed (default 1: once per revolution)")
      .field("time_constant", &RotorSpeedFrequencyEstimatorParams::time_constant,
             "[s] >= 0: low-pass time constant, 0 = none (default 0.05)")
      .field("min_frequency", &RotorSpeedFrequencyEstimatorParams::min_frequency,
             "[rad/s] > 0: lower bound of the output (default 1)")
      .field("max_frequency", &RotorSpeedFrequencyEstimatorParams::max_frequency,
             "[rad/s] > min_frequency: upper bound of the output (default 3000)")
      .finish()
      .def("validate_sampling", &RotorSpeedFrequencyEstimatorParams::validate_sampling, py::arg("dt"),
           "validate() plus dt > 0.");

  py::class_<RotorSpeedFrequencyEstimator>(
      m, "RotorSpeedFrequencyEstimator",
      "w0 [rad/s] from the four rotor speeds (commanded or measured) and a known ratio. "
      "update() allocates nothing. Copies keep the state; pickling restores a fresh estimator.")
      .def(py::init<const RotorSpeedFrequencyEstimatorParams&, double>(), py::arg("params"), py::arg("dt"),
           "Validate params for the sample time dt [s].")
      .def(
          "update",
          [](RotorSpeedFrequencyEstimator& est, const ArrayLike& rotor_speeds) {
            if (rotor_speeds.size() != 4) {
              throw std::invalid_argument("RotorSpeedFrequencyEstimator.update.rotor_speeds (shape " +
                                          shape_text(rotor_speeds) + ") must have 4 entries");
            }
            const auto flat = rotor_speeds.attr("reshape")(-1).cast<ArrayLike>();
            const auto v = flat.unchecked<1>();
            return est.update(Eigen::Vector4d(v(0), v(1), v(2), v(3)));
          },
          py::arg("rotor_speeds"),
          "One sample of the 4 rotor speeds [rad/s] (signs ignored). Returns w0 [rad/s].")
      .def(
          "track",
          [](RotorSpeedFrequencyEstimator& est, const Rows& rotor_speeds) {
            if (rotor_speeds.ndim() != 2 || rotor_speeds.shape(1) != 4) {
              throw std::invalid_argument("RotorSpeedFrequencyEstimator.track.rotor_speeds (shape " +
                                          shape_text(rotor_speeds) + ") must be (n, 4)");
            }
            const py::ssize_t n = rotor_speeds.shape(0);
            py::array_t<double> out(n);
            double* f = out.mutable_data();
            const double* in = rotor_speeds.data();
            {
              py::gil_scoped_release release;
              for (py::ssize_t k = 0; k < n; ++k) {
                f[k] = est.update(Eigen::Vector4d(in[4 * k], in[4 * k + 1], in[4 * k + 2], in[4 * k + 3]));
              }
            }
            return out;
          },
          py::arg("rotor_speeds"),
          "update() over (n, 4) rotor speeds, GIL released; returns the (n,) frequencies [rad/s].")
      .def(
          "reset",
          [](RotorSpeedFrequencyEstimator& est, const py::object& frequency) {
            if (frequency.is_none()) {
              est.reset();
            } else {
              est.reset(frequency.cast<double>());
            }
          },
          py::arg("frequency") = py::none(),
          "None: forget the filter (the next sample starts it). A value [rad/s] >= 0: start the "
          "filter there.")
      .def_property_readonly("frequency", &RotorSpeedFrequencyEstimator::frequency,
                             "ratio x filtered mean rotor speed, limited to [min_frequency, max_frequency].")
      .def_property_readonly("unlimited_frequency", &RotorSpeedFrequencyEstimator::unlimited_frequency,
                             "The filtered value before the limits.")
      .def_property_readonly("in_range", &RotorSpeedFrequencyEstimator::in_range,
                             "True when the filtered value lies within the limits (the fallback guard).")
      .def_property_readonly("params", [](const RotorSpeedFrequencyEstimator& e) { return e.params(); },
                             "The parameters (a copy).")
      .def_property_readonly("dt", &RotorSpeedFrequencyEstimator::dt, "Sample time [s].")
      .def("__copy__", [](const RotorSpeedFrequencyEstimator& e) { return RotorSpeedFrequencyEstimator(e); },
           "A copy, state included.")
      .def("__deepcopy__",
           [](const RotorSpeedFrequencyEstimator& e, const py::dict&) { return RotorSpeedFrequencyEstimator(e); },
           py::arg("memo"), "A copy, state included.")
      .def("__repr__",
           [](const RotorSpeedFrequencyEstimator& e) {
             return "RotorSpeedFrequencyEstimator(params=" + repr_of(py::cast(e.params())) +
                    ", dt=" + repr_of(py::float_(e.dt())) + ")";
           })
      .def(py::pickle(
          [](const RotorSpeedFrequencyEstimator& e) { return py::make_tuple(e.params(), e.dt()); },
          [](const py::tuple& state) {
            if (state.size() != 2) {
              throw std::invalid_argument("RotorSpeedFrequencyEstimator pickle state must be (params, dt)");
            }
            return RotorSpeedFrequencyEstimator(state[0].cast<RotorSpeedFrequencyEstimatorParams>(),
                                                state[1].cast<double>());
          }));
}

}  // namespace quadrobust::bindings
