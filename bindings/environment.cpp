// Bindings for cpp/include/quadrobust/environment: Dryden turbulence, periodic
// disturbances, wind field. Series come back as numpy arrays, one row per sample.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "enum_binding.hpp"
#include "params_binding.hpp"
#include "quadrobust/environment/dryden_turbulence.hpp"
#include "quadrobust/environment/periodic_disturbance.hpp"
#include "quadrobust/environment/periodic_sampler.hpp"
#include "quadrobust/environment/wind_field.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

/// A Dryden realisation (linear or with the rotational filters) as a dict of arrays.
template <typename StateSpace>
py::dict state_space_dict(const StateSpace& s) {
  py::dict out;
  out["a"] = s.a;
  out["g"] = s.g;
  out["c"] = s.c;
  out["ad"] = s.ad;
  out["qd"] = s.qd;
  out["stationary_covariance"] = s.stationary_covariance;
  return out;
}

std::string repr_of(const py::object& value) {
  return py::repr(py::hasattr(value, "tolist") ? value.attr("tolist")() : value).cast<std::string>();
}

/// A 1-D view of `values`: accepts (n,), (n, 1) and (1, n), any order or stride.
Eigen::VectorXd vector_from(const py::array_t<double, py::array::forcecast>& values,
                            const char* owner_field) {
  const py::ssize_t nd = values.ndim();
  if (nd > 2 || (nd == 2 && values.shape(0) != 1 && values.shape(1) != 1)) {
    std::string shape;
    for (py::ssize_t i = 0; i < nd; ++i) shape += (i ? ", " : "") + std::to_string(values.shape(i));
    throw std::invalid_argument(std::string(owner_field) + " (shape (" + shape +
                                ")) must be 1-D, (n, 1) or (1, n)");
  }
  Eigen::VectorXd out(values.size());
  const auto flat = values.attr("reshape")(-1).cast<py::array_t<double, py::array::forcecast>>();
  const auto view = flat.unchecked<1>();
  for (py::ssize_t i = 0; i < view.shape(0); ++i) out(i) = view(i);
  return out;
}

PeriodicDisturbance::GainMatrix gain_matrix_from(const std::optional<Eigen::MatrixXd>& gains,
                                                 std::size_t series_count) {
  if (!gains) {
    if (series_count != 0) {
      throw std::invalid_argument("PeriodicDisturbance.gains (None) must be a (6, " +
                                  std::to_string(series_count) +
                                  ") array when series are given");
    }
    return PeriodicDisturbance::GainMatrix(6, 0);
  }
  if (gains->rows() != 6) {
    throw std::invalid_argument("PeriodicDisturbance.gains (shape (" +
                                std::to_string(gains->rows()) + ", " +
                                std::to_string(gains->cols()) +
                                ")) must have 6 rows, one per channel X, Y, Z, phi, theta, psi");
  }
  return *gains;
}

void define_dryden(py::module_& m) {
  auto params =
      ParamsClass<DrydenParams>(
          m, "DrydenParams",
          "MIL-F-8785C low-altitude Dryden model (10..1000 ft). Default: light turbulence "
          "(W20 = 15 kn) at 10 m. The advection speed is max(mean wind, airspeed, "
          "min_advection_speed): a hovering vehicle sees the gust field carried by the wind.")
          .field("altitude", &DrydenParams::altitude,
                 "h [m] above ground, within [3.048, 304.8] (10..1000 ft)")
          .field("wind_speed_at_20ft", &DrydenParams::wind_speed_at_20ft,
                 "W20 [m/s] >= 0, mean wind 20 ft above ground; sigma_w = 0.1 W20")
          .field("airspeed", &DrydenParams::airspeed,
                 "[m/s] >= 0, vehicle speed relative to the mean air (0 when hovering)")
          .field("min_advection_speed", &DrydenParams::min_advection_speed,
                 "[m/s] > 0, floor of the advection speed V (calm air)")
          .field("rotational", &DrydenParams::rotational,
                 "also generate the rotational gusts [p_g, q_g, r_g] (MIL-F-8785C, span b); "
                 "default False; the linear gusts are the same either way")
          .field("span", &DrydenParams::span,
                 "b [m] in (0, altitude]: reference length of the rotational gusts; default "
                 "0.754 = 2 (l + r_prop), rotor tip to rotor tip (l = 0.25 m, 10-inch propellers)")
          .finish();
  params
      .def_static("light", &DrydenParams::light, py::arg("altitude") = 10.0,
                  "Light turbulence, W20 = 15 knots, at `altitude` [m].")
      .def_static("moderate", &DrydenParams::moderate, py::arg("altitude") = 10.0,
                  "Moderate turbulence, W20 = 30 knots, at `altitude` [m].")
      .def_static("severe", &DrydenParams::severe, py::arg("altitude") = 10.0,
                  "Severe turbulence, W20 = 45 knots, at `altitude` [m].")
      .def("sigma", &DrydenParams::sigma, "[sigma_u, sigma_v, sigma_w] [m/s].")
      .def("scale_lengths", &DrydenParams::scale_lengths, "[L_u, L_v, L_w] [m].")
      .def("advection_speed", &DrydenParams::advection_speed, py::arg("mean_wind_speed"),
           "V = max(mean_wind_speed, airspeed, min_advection_speed) [m/s].");
  params.attr("KNOT") = DrydenParams::kKnot;
  params.attr("FOOT") = DrydenParams::kFoot;
  params.attr("DEFAULT_SPAN") = DrydenParams::kDefaultSpan;

  py::class_<DrydenTurbulence>(
      m, "DrydenTurbulence",
      "Seeded Dryden gust generator (MIL-F-8785C forming filters, exactly discretised, "
      "started in the stationary distribution). Gusts [u, v, w] [m/s] are in the wind "
      "frame: u along the mean wind, w up.")
      .def(py::init<const DrydenParams&, double, double, std::uint64_t>(), py::arg("params"),
           py::arg("mean_wind_speed"), py::arg("dt"), py::arg("seed") = 0,
           "mean_wind_speed [m/s] >= 0 sets the advection speed; dt [s] > 0 the sample time.")
      .def("step", &DrydenTurbulence::step,
           "The gust [u, v, w] [m/s] at the current sample; then advance one dt.")
      .def(
          "generate",
          [](DrydenTurbulence& d, py::ssize_t n) { return d.generate(static_cast<Eigen::Index>(n)); },
          py::arg("n"), py::call_guard<py::gil_scoped_release>(),
          "n successive gusts as an (n, 3) array [u, v, w] [m/s], in one C++ call.")
      .def("reset", &DrydenTurbulence::reset, py::arg("seed"),
           "Restart as if freshly constructed with `seed`.")
      .def_property_readonly("rotational_gust", &DrydenTurbulence::rotational_gust,
                             "[p_g, q_g, r_g] [rad/s] (wind frame) at the sample the last step() "
                             "returned; zero unless params.rotational.")
      .def(
          "generate_with_rotation",
          [](DrydenTurbulence& d, py::ssize_t n) {
            return d.generate_with_rotation(static_cast<Eigen::Index>(n));
          },
          py::arg("n"), py::call_guard<py::gil_scoped_release>(),
          "n successive samples as an (n, 6) array [u, v, w] [m/s], [p_g, q_g, r_g] [rad/s] "
          "(the rates zero unless params.rotational).")
      .def(
          "rotational_psd",
          [](const DrydenTurbulence& d, const py::array_t<double, py::array::forcecast>& omega) {
            return d.rotational_psd(vector_from(omega, "DrydenTurbulence.rotational_psd.omega"));
          },
          py::arg("omega"),
          "Analytic one-sided spectra (n, 3) [(rad/s)^2/(rad/s)] of p_g, q_g, r_g at omega "
          "[rad/s] >= 0 (MIL-F-8785C with the span b).")
      .def("rotational_sigma", &DrydenTurbulence::rotational_sigma,
           "Stationary std of [p_g, q_g, r_g] [rad/s].")
      .def_property_readonly(
          "rotational_state_space",
          [](const DrydenTurbulence& d) { return state_space_dict(d.rotational_state_space()); },
          "The 8-state realisation with the rotational filters (states: the 5 linear ones, "
          "p, y_q, y_r; noise: the 3 linear channels, then p's; [p_g, q_g, r_g] = c x), its "
          "discretisation ad, qd and stationary covariance, as a dict of arrays.")
      .def(
          "psd",
          [](const DrydenTurbulence& d, const py::array_t<double, py::array::forcecast>& omega) {
            return d.psd(vector_from(omega, "DrydenTurbulence.psd.omega"));
          },
          py::arg("omega"),
           "Analytic one-sided spectra (n, 3) [(m/s)^2/(rad/s)] at omega [rad/s] >= 0; each "
           "column integrates over [0, inf) to sigma^2.")
      .def_property_readonly(
          "params", [](const DrydenTurbulence& d) { return d.params(); }, "The model parameters (a copy).")
      .def_property_readonly("mean_wind_speed", &DrydenTurbulence::mean_wind_speed,
                             "Mean wind speed given at construction [m/s].")
      .def_property_readonly("sigma", &DrydenTurbulence::sigma, "[sigma_u, sigma_v, sigma_w] [m/s].")
      .def_property_readonly("scale_lengths", &DrydenTurbulence::scale_lengths,
                             "[L_u, L_v, L_w] [m].")
      .def_property_readonly("advection_speed", &DrydenTurbulence::advection_speed,
                             "Advection speed V in use [m/s].")
      .def_property_readonly("dt", &DrydenTurbulence::dt, "Sample time [s].")
      .def_property_readonly(
          "state_space",
          [](const DrydenTurbulence& d) { return state_space_dict(d.state_space()); },
          "The 5-state realisation (x' = a x + g n, n unit-intensity white noise, "
          "[u, v, w] = c x) and its discretisation ad = exp(a dt), qd, as a dict of arrays.")
      .def("__repr__", [](const DrydenTurbulence& d) {
        return "DrydenTurbulence(params=" + repr_of(py::cast(d.params())) +
               ", mean_wind_speed=" + repr_of(py::float_(d.mean_wind_speed())) +
               ", dt=" + repr_of(py::float_(d.dt())) + ")";
      });
}

/// A PeriodicSampler that owns its disturbance (the C++ one keeps a reference, which a
/// Python object could change or free under it).
struct OwnedPeriodicSampler {
  OwnedPeriodicSampler(PeriodicDisturbance d, double spacing, double max_rotor_speed)
      : disturbance(std::move(d)), sampler(disturbance, spacing, max_rotor_speed) {}
  PeriodicDisturbance disturbance;
  PeriodicSampler sampler;
};

void define_schedule(py::module_& m) {
  auto kind = bind_string_enum<FundamentalKind>(
      m, "FundamentalKind", "How a HarmonicSeries' fundamental w0(t) moves (its phase is always integral w0).",
      {{"constant", FundamentalKind::constant, "w0 = fundamental (eq 8.1/8.2)"},
       {"ramp", FundamentalKind::ramp,
        "fundamental until ramp_start, linear to ramp_final at ramp_end, ramp_final after"},
       {"steps", FundamentalKind::steps, "fundamental until step_times[0], then step_values[i] from step_times[i]"},
       {"wobble", FundamentalKind::wobble, "fundamental + wobble_amplitude sin(wobble_rate t + wobble_phase)"},
       {"rotor_locked", FundamentalKind::rotor_locked,
        "rotor_ratio x the mean true rotor speed (the closed loop supplies it; evaluate() refuses it)"}});
  const char* kind_doc = "'constant' (default), 'ramp', 'steps', 'wobble' or 'rotor_locked'";
  auto cls =
      ParamsClass<FundamentalSchedule>(
          m, "FundamentalSchedule",
          "The time law of a HarmonicSeries' fundamental w0(t); `fundamental` of the series is its base. "
          "Every harmonic keeps a continuous phase theta(t) = integral_0^t w0 (closed form for ramp, steps, "
          "wobble). Only the fields of `kind` are used; the others must be finite.")
          .field("kind", &FundamentalSchedule::kind, kind_doc)
          .field("ramp_final", &FundamentalSchedule::ramp_final, "ramp: w0 at and after ramp_end [rad/s] > 0")
          .field("ramp_start", &FundamentalSchedule::ramp_start, "ramp: [s] >= 0, where w0 leaves the fundamental")
          .field("ramp_end", &FundamentalSchedule::ramp_end, "ramp: [s] > ramp_start, where w0 reaches ramp_final")
          .field("step_times", &FundamentalSchedule::step_times, "steps: [s] >= 0, strictly increasing")
          .field("step_values", &FundamentalSchedule::step_values,
                 "steps: w0 [rad/s] > 0 from step_times[i] on (same size as step_times)")
          .field("wobble_amplitude", &FundamentalSchedule::wobble_amplitude,
                 "wobble: A [rad/s], 0 <= A < the series' fundamental")
          .field("wobble_rate", &FundamentalSchedule::wobble_rate, "wobble: [rad/s] > 0")
          .field("wobble_phase", &FundamentalSchedule::wobble_phase, "wobble: [rad]")
          .field("rotor_ratio", &FundamentalSchedule::rotor_ratio,
                 "rotor_locked: w0 / mean rotor speed, > 0 (Nyquist checked at ratio x rotor_speed_max)")
          .finish();
  enum_property(cls, "kind", &FundamentalSchedule::kind, kind_doc, kind);
  cls.def("fundamental_at", &FundamentalSchedule::fundamental_at, py::arg("base"), py::arg("t"),
          "w0(t) [rad/s] for a series whose fundamental is `base` (rotor_locked: ValueError).")
      .def("phase_at", &FundamentalSchedule::phase_at, py::arg("base"), py::arg("t"),
           "theta(t) = integral_0^t w0 [rad], closed form (rotor_locked: ValueError).")
      .def("phase_increment", &FundamentalSchedule::phase_increment, py::arg("base"), py::arg("t_begin"),
           py::arg("t_end"), "integral of w0 over [t_begin, t_end] [rad], piecewise.")
      .def("max_fundamental", &FundamentalSchedule::max_fundamental, py::arg("base"),
           py::arg("max_rotor_speed") = std::numeric_limits<double>::quiet_NaN(),
           "The largest w0 the schedule reaches [rad/s] (rotor_locked: rotor_ratio x max_rotor_speed).")
      .def_static("ramp", &FundamentalSchedule::ramp, py::arg("final"), py::arg("start"), py::arg("end"),
                  "w0 linear from the series' fundamental at `start` [s] to `final` [rad/s] at `end` [s].")
      .def_static("steps", &FundamentalSchedule::steps, py::arg("times"), py::arg("values"),
                  "w0 = values[i] [rad/s] from times[i] [s] on (the series' fundamental before).")
      .def_static("wobble", &FundamentalSchedule::wobble, py::arg("amplitude"), py::arg("rate"),
                  py::arg("phase") = 0.0, "w0 = fundamental + amplitude sin(rate t + phase).")
      .def_static("rotor_locked", &FundamentalSchedule::rotor_locked, py::arg("ratio"),
                  "w0 = ratio x the mean true rotor speed (supplied by the closed loop).");
}

void define_sampler(py::module_& m) {
  py::class_<OwnedPeriodicSampler>(
      m, "PeriodicSampler",
      "A PeriodicDisturbance sampled on the grid t_n = n spacing (the closed loop's RK4 stage times) "
      "by phasor rotation with the exact phase integral per interval, re-anchored every 1024 points. "
      "Holds its own copy of the disturbance.")
      .def(py::init<PeriodicDisturbance, double, double>(), py::arg("disturbance"), py::arg("spacing"),
           py::arg("max_rotor_speed") = std::numeric_limits<double>::quiet_NaN(),
           "spacing [s] > 0; max_rotor_speed [rad/s] (QuadrotorParams.rotor_speed_max) is needed when a "
           "series is rotor_locked, for the Nyquist check.")
      .def_property_readonly("value", [](const OwnedPeriodicSampler& s) { return s.sampler.value(); },
                             "D at the current grid point (6,).")
      .def_property_readonly("index", [](const OwnedPeriodicSampler& s) { return s.sampler.index(); },
                             "Index n of the current grid point.")
      .def_property_readonly("time", [](const OwnedPeriodicSampler& s) { return s.sampler.time(); },
                             "n spacing [s].")
      .def_property_readonly("spacing", [](const OwnedPeriodicSampler& s) { return s.sampler.spacing(); },
                             "Grid spacing [s].")
      .def_property_readonly(
          "disturbance", [](const OwnedPeriodicSampler& s) { return s.disturbance; }, "The disturbance (a copy).")
      .def(
          "advance", [](OwnedPeriodicSampler& s) { return Vector6d(s.sampler.advance()); },
          "Move to the next grid point and return D there (6,).")
      .def(
          "generate",
          [](OwnedPeriodicSampler& s, py::ssize_t n) {
            if (n < 0) throw std::invalid_argument("PeriodicSampler.generate.n (" + std::to_string(n) + ") must be >= 0");
            RowMatrix<6> out(n, 6);
            for (py::ssize_t i = 0; i < n; ++i) out.row(i) = s.sampler.advance().transpose();
            return out;
          },
          py::arg("n"), "advance() n times; the n values as an (n, 6) array.")
      .def(
          "set_rotor_speed", [](OwnedPeriodicSampler& s, double w) { s.sampler.set_rotor_speed(w); },
          py::arg("mean_rotor_speed"),
          "Hold this mean rotor speed [rad/s] >= 0 over the following intervals (rotor_locked series).")
      .def_property_readonly("rotor_speed", [](const OwnedPeriodicSampler& s) { return s.sampler.rotor_speed(); },
                             "The last speed given to set_rotor_speed (nan before).")
      .def_property_readonly("needs_rotor_speed",
                             [](const OwnedPeriodicSampler& s) { return s.sampler.needs_rotor_speed(); },
                             "True if a series is rotor_locked.")
      .def_property_readonly("series_count", [](const OwnedPeriodicSampler& s) { return s.sampler.series_count(); },
                             "Number of series.")
      .def(
          "fundamental", [](const OwnedPeriodicSampler& s, std::size_t k) { return s.sampler.fundamental(k); },
          py::arg("series"), "The true w0 [rad/s] of that series at the current grid point.")
      .def("__repr__", [](const OwnedPeriodicSampler& s) {
        return "PeriodicSampler(disturbance=" + repr_of(py::cast(s.disturbance)) +
               ", spacing=" + repr_of(py::float_(s.sampler.spacing())) + ")";
      });
}

void define_periodic(py::module_& m) {
  define_schedule(m);
  ParamsClass<HarmonicSeries>(m, "HarmonicSeries",
                              "sum_{j=1..N} a_j sin(j theta(t) + phi_j), theta(t) = integral_0^t w0 "
                              "(= w0 t for the default constant schedule); evaluated with one sin/cos "
                              "of theta and a complex-rotation recurrence.")
      .field("fundamental", &HarmonicSeries::fundamental, "w0 [rad/s] > 0 (the schedule's base; unused by rotor_locked)")
      .field("amplitudes", &HarmonicSeries::amplitudes,
             "a_j, j = 1..N [unit of the channel it drives]")
      .field("phases", &HarmonicSeries::phases, "phi_j [rad]; empty = all zero, else N entries")
      .field("schedule", &HarmonicSeries::schedule,
             "FundamentalSchedule: how w0 moves with time (default constant)")
      .finish()
      .def("harmonics", &HarmonicSeries::harmonics, "Number of harmonics N.")
      .def("evaluate", &HarmonicSeries::evaluate, py::arg("t"),
           "s(t) at one time t [s] (rotor_locked: ValueError).")
      .def_static("sine", &HarmonicSeries::sine, py::arg("amplitude"), py::arg("frequency"),
                  py::arg("phase") = 0.0,
                  "amplitude sin(frequency t + phase) as a one-term series (frequency [rad/s]).");

  auto cls = py::class_<PeriodicDisturbance>(
      m, "PeriodicDisturbance",
      "D(t) = offset + gains @ [s_1(t) .. s_S(t)] on the six channels of eq 3.26: "
      "[D_X, D_Y, D_Z] [m/s^2] world, [D_phi, D_theta, D_psi] [rad/s^2] body. Channels "
      "0..5 = X, Y, Z, phi, theta, psi.");
  cls.def(py::init([](std::vector<HarmonicSeries> series, std::optional<Eigen::MatrixXd> gains,
                      const Vector6d& offset) {
            const auto g = gain_matrix_from(gains, series.size());
            return PeriodicDisturbance(std::move(series), g, offset);
          }),
          py::arg("series") = std::vector<HarmonicSeries>{}, py::arg("gains") = py::none(),
          py::arg("offset") = Vector6d::Zero(),
          "series: list of HarmonicSeries; gains: (6, len(series)) array; offset: 6 "
          "constants. No arguments: D(t) = 0.")
      .def("evaluate", &PeriodicDisturbance::evaluate, py::arg("t"), "D(t), 6 entries, at time t [s].")
      .def(
          "evaluate_series",
          [](const PeriodicDisturbance& d, const py::array_t<double, py::array::forcecast>& times) {
            const Eigen::VectorXd t = vector_from(times, "PeriodicDisturbance.evaluate_series.times");
            py::gil_scoped_release release;
            return d.evaluate_series(t);
          },
          py::arg("times"),
           "D at each time [s] as an (n, 6) array, in one C++ call.")
      .def("add_series",
           py::overload_cast<int, const HarmonicSeries&, double>(&PeriodicDisturbance::add_series),
           py::arg("channel"), py::arg("series"), py::arg("gain") = 1.0,
           py::return_value_policy::reference_internal,
           "Add gain * series on one channel (0..5); returns self.")
      .def("add_series",
           py::overload_cast<const HarmonicSeries&, const Vector6d&>(&PeriodicDisturbance::add_series),
           py::arg("series"), py::arg("gains"), py::return_value_policy::reference_internal,
           "Add series on all six channels with per-channel gains (6,); returns self.")
      .def("add_sine", &PeriodicDisturbance::add_sine, py::arg("channel"), py::arg("amplitude"),
           py::arg("frequency"), py::arg("phase") = 0.0, py::return_value_policy::reference_internal,
           "Add amplitude sin(frequency t + phase) on one channel (frequency [rad/s] > 0); "
           "returns self.")
      .def("add_offset", &PeriodicDisturbance::add_offset, py::arg("offset"),
           py::return_value_policy::reference_internal, "Add constants (6,) to the offset; returns self.")
      .def_static("sum_of_sines", &PeriodicDisturbance::sum_of_sines, py::arg("channel"),
                  py::arg("amplitudes"), py::arg("frequencies"),
                  py::arg("phases") = std::vector<double>{},
                  "sum_i amplitudes[i] sin(frequencies[i] t + phases[i]) on one channel "
                  "(frequencies [rad/s] > 0; phases empty = 0).")
      .def_static("thesis_position", &PeriodicDisturbance::thesis_position,
                  "Eq 8.1: D_X = D_Y = D_Z = sum_{j=1..10} sin(15 j t) [m/s^2].")
      .def_static("thesis_attitude", &PeriodicDisturbance::thesis_attitude,
                  "Eq 8.2: D_phi = D_theta = D_psi = sum_{j=1..5} 2 sin(2 pi 15 j t) [rad/s^2].")
      .def_static("thesis", &PeriodicDisturbance::thesis, "Eq 8.1 plus eq 8.2.")
      .def_static("constant", &PeriodicDisturbance::constant, py::arg("offset"),
                  "D(t) = offset (6 constants).")
      .def_property_readonly("series", &PeriodicDisturbance::series,
                             "The harmonic series (a list of copies).")
      .def_property_readonly("gains", &PeriodicDisturbance::gains,
                             "(6, S) gains from series values to channels.")
      .def_property_readonly("offset", &PeriodicDisturbance::offset, "Constant per channel (6,).")
      .def(
          "__add__",
          [](const PeriodicDisturbance& a, const PeriodicDisturbance& b) { return a + b; },
          py::is_operator(), "The sum of both disturbances.")
      .def(
          "__eq__",
          [](const PeriodicDisturbance& a, const py::object& b) {
            return py::isinstance<PeriodicDisturbance>(b) && a == b.cast<const PeriodicDisturbance&>();
          },
          py::is_operator(), "Same series, gains and offset.")
      .def("__copy__", [](const PeriodicDisturbance& d) { return PeriodicDisturbance(d); },
           "A copy.")
      .def("__deepcopy__",
           [](const PeriodicDisturbance& d, const py::dict&) { return PeriodicDisturbance(d); },
           py::arg("memo"), "A copy.")
      .def("__repr__",
           [](const PeriodicDisturbance& d) {
             py::object o = py::cast(d);
             return "PeriodicDisturbance(series=" + repr_of(o.attr("series")) +
                    ", gains=" + repr_of(o.attr("gains")) + ", offset=" + repr_of(o.attr("offset")) +
                    ")";
           })
      .def(py::pickle(
          [](const PeriodicDisturbance& d) {
            return py::make_tuple(d.series(), Eigen::MatrixXd(d.gains()), d.offset());
          },
          [](const py::tuple& state) {
            if (state.size() != 3) throw std::invalid_argument("PeriodicDisturbance pickle state must have 3 items");
            return PeriodicDisturbance(state[0].cast<std::vector<HarmonicSeries>>(),
                                       state[1].cast<Eigen::MatrixXd>(), state[2].cast<Vector6d>());
          }));
  cls.def("needs_rotor_speed", &PeriodicDisturbance::needs_rotor_speed,
          "True if a series is rotor_locked (evaluate() refuses it; sample it with PeriodicSampler).")
      .def("validate_sampling", &PeriodicDisturbance::validate_sampling, py::arg("spacing"),
           py::arg("max_rotor_speed") = std::numeric_limits<double>::quiet_NaN(),
           "ValueError unless every harmonic of every series stays below pi / spacing, at the largest w0 "
           "its schedule reaches (rotor_locked: rotor_ratio x max_rotor_speed, required).");
  cls.attr("__hash__") = py::none();
  define_sampler(m);
}

void define_wind(py::module_& m) {
  ParamsClass<WindParams>(m, "WindParams",
                          "Mean wind plus optional Dryden gusts. The gusts are rotated from the "
                          "wind frame (x along the horizontal mean wind, z up) into the world.")
      .field("mean_velocity", &WindParams::mean_velocity, "[m/s] world air velocity (3,)")
      .field("turbulence_enabled", &WindParams::turbulence_enabled, "add Dryden gusts")
      .field("turbulence", &WindParams::turbulence,
             "DrydenParams of the gusts (validated even when disabled)")
      .finish()
      .def("horizontal_mean_speed", &WindParams::horizontal_mean_speed,
           "|(mean_x, mean_y)| [m/s], the Dryden advection input.");

  py::class_<WindField>(m, "WindField",
                        "World air velocity = mean + R_wind @ Dryden gust, sampled every dt.")
      .def(py::init<const WindParams&, double, std::uint64_t>(), py::arg("params"), py::arg("dt"),
           py::arg("seed") = 0, "dt [s] > 0 is the sample time.")
      .def("step", &WindField::step, "World air velocity [m/s] at the current sample; then advance one dt.")
      .def_property_readonly("angular_velocity", &WindField::angular_velocity,
                             "World angular velocity of the air [rad/s] at the sample the last "
                             "step() returned (Dryden rotational gusts; zero without them).")
      .def_property_readonly("rotational", &WindField::rotational,
                             "True if turbulence_enabled and turbulence.rotational.")
      .def(
          "generate",
          [](WindField& w, py::ssize_t n) { return w.generate(static_cast<Eigen::Index>(n)); },
          py::arg("n"), py::call_guard<py::gil_scoped_release>(),
          "n successive world air velocities as an (n, 3) array [m/s], in one C++ call.")
      .def("reset", &WindField::reset, py::arg("seed"), "Restart the gusts as if freshly seeded.")
      .def_property_readonly(
          "params", [](const WindField& w) { return w.params(); }, "The wind parameters (a copy).")
      .def_property_readonly("mean_velocity", &WindField::mean_velocity, "[m/s] world mean wind (3,).")
      .def_property_readonly("dt", &WindField::dt, "Sample time [s].")
      .def_property_readonly("wind_to_world", &WindField::wind_to_world,
                             "(3, 3) rotation from the wind frame to the world.")
      .def_property_readonly(
          "turbulence", [](const WindField& w) { return w.turbulence(); },
          "The gust generator (a copy of its current state).")
      .def("__repr__", [](const WindField& w) {
        return "WindField(params=" + repr_of(py::cast(w.params())) +
               ", dt=" + repr_of(py::float_(w.dt())) + ")";
      });
}

}  // namespace

void define_environment(py::module_& m) {
  define_dryden(m);
  define_periodic(m);
  define_wind(m);
}

}  // namespace quadrobust::bindings
