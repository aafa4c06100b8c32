// Bindings for cpp/include/quadrobust/filters: the DOB Q filters (thesis eq 4.5-4.6,
// notch and binomial alternatives) and their design summary. Frequencies accept a
// scalar (-> complex) or any array-like (-> complex array of the same shape).
#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "params_binding.hpp"
#include "quadrobust/filters/q_filter.hpp"
#include "quadrobust/filters/q_filter_design.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

using DoubleArray = py::array_t<double, py::array::forcecast>;
using ComplexArray = py::array_t<std::complex<double>>;

QFilterKind kind_from_object(const py::handle& value) {
  if (py::isinstance<py::str>(value)) return q_filter_kind_from_string(value.cast<std::string>());
  throw std::invalid_argument("QFilterParams.kind (" + py::repr(value).cast<std::string>() +
                              ") must be one of 'thesis', 'notch', 'binomial', 'transfer_function'");
}

/// Transfer-function coefficients from any iterable of real numbers (a list, a tuple, a
/// NumPy array, python-control's num[0][0]); a complex entry with a non-zero imaginary
/// part, a string or a non-number is refused naming the field.
std::vector<double> coefficients_from_object(const char* field, const py::handle& value) {
  const auto refuse = [&](const std::string& rule) {
    throw std::invalid_argument(std::string("QFilterParams.") + field + " (" +
                                py::repr(value).cast<std::string>() + ") must " + rule);
  };
  if (py::isinstance<py::str>(value) || py::isinstance<py::bytes>(value) ||
      !py::isinstance<py::iterable>(value)) {
    refuse("be a sequence of real numbers (descending powers of s)");
  }
  const py::object as_complex = py::module_::import("builtins").attr("complex");
  std::vector<double> out;
  for (const py::handle item : value) {
    if (py::isinstance<py::str>(item) || py::isinstance<py::bytes>(item)) {
      refuse("hold numbers, not strings");
    }
    py::object number;
    try {
      number = as_complex(item);
    } catch (const py::error_already_set&) {
      refuse("hold real numbers (" + py::repr(item).cast<std::string>() + " is not a number)");
    }
    const double imag = number.attr("imag").cast<double>();
    if (imag != 0.0) refuse("hold real coefficients (" + py::repr(item).cast<std::string>() + " is complex)");
    out.push_back(number.attr("real").cast<double>());
  }
  return out;
}

std::vector<py::ssize_t> shape_of(const py::array& a) {
  return std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim());
}

/// The entries of `values` in C order, as a vector.
Eigen::VectorXd flat(const DoubleArray& values) {
  Eigen::VectorXd out(values.size());
  const DoubleArray c = DoubleArray::ensure(values.attr("reshape")(-1));
  const auto view = c.unchecked<1>();
  for (py::ssize_t i = 0; i < view.shape(0); ++i) out(i) = view(i);
  return out;
}

/// f applied element-wise to an array of frequencies; the result has its shape.
template <typename F>
ComplexArray map_frequencies(const DoubleArray& omega, F f) {
  const Eigen::VectorXd w = flat(omega);
  ComplexArray out(shape_of(omega));
  std::complex<double>* data = out.mutable_data();
  for (Eigen::Index i = 0; i < w.size(); ++i) data[i] = f(w(i));
  return out;
}

std::string repr_of(const py::object& value) { return py::repr(value).cast<std::string>(); }

QFilterDesign summary(const QFilterParams& p, int n_harmonics, double low_frequency) {
  return design_summary(p, n_harmonics, low_frequency);
}

}  // namespace

void define_filters(py::module_& m) {
  // ---- QFilterParams: `kind` is a string property ("thesis" | "notch" | "binomial").
  // ParamsClass records it as a field (keyword construction, repr, pickling, to_dict go
  // through the attribute), then the attribute is replaced by a string property.
  ParamsClass<QFilterParams> params(
      m, "QFilterParams",
      "Design of a DOB Q filter (SI units, rad/s). kind 'thesis': Q = g/(s+g) + sum_i "
      "[a_i/(s+a_i) - b_i/(s+b_i)], a_i = i w0 + sigma, b_i = max(i w0 - sigma, "
      "lower_corner_floor) (eq 4.5/4.6 read as a bank at the harmonics); 'notch': 1 - Q = "
      "s/(s+g) prod_i (s^2 + w_i^2)/(s^2 + 2 sigma s + w_i^2), w_i = i w0 (exact zeros of "
      "1 - Q at the harmonics); 'binomial': 1 - Q = (s/(s+g))^order. Defaults: classical "
      "DOB g/(s+g), g = 10 rad/s, w0 = 15 rad/s, 2 sigma = 20 rad/s.");
  params.field("kind", &QFilterParams::kind, "'thesis' | 'notch' | 'binomial'");
  params.cls().def_property(
      "kind", [](const QFilterParams& p) { return std::string(to_string(p.kind)); },
      [](QFilterParams& p, const py::object& value) { p.kind = kind_from_object(value); },
      "'thesis' | 'notch' | 'binomial' | 'transfer_function' (a string; anything else raises "
      "ValueError)");
  params.field("cutoff", &QFilterParams::cutoff, "g [rad/s] > 0: low-pass cut-off (binomial corner)")
      .field("fundamental", &QFilterParams::fundamental,
             "w0 [rad/s] > 0: fundamental of the periodic disturbance")
      .field("n_bandpass", &QFilterParams::n_bandpass,
             "N >= 0: band-passes / notches at i w0, i = 1..N (0 = classical DOB)")
      .field("bandwidth", &QFilterParams::bandwidth,
             "2 sigma [rad/s] > 0: width of each band / notch, as Table 8.5 quotes it")
      .field("order", &QFilterParams::order, "k >= 1: binomial order (binomial only)")
      .field("lower_corner_floor", &QFilterParams::lower_corner_floor,
             "[rad/s] >= 0, thesis only: lower corners become max(i w0 - sigma, floor); 0 = "
             "reject bands whose lower corner i w0 - sigma is <= 0")
      .field("numerator", &QFilterParams::numerator,
             "transfer_function only: N(s), real coefficients in descending powers of s")
      .field("denominator", &QFilterParams::denominator,
             "transfer_function only: D(s), real coefficients in descending powers of s");
  for (const char* name : {"numerator", "denominator"}) {
    auto member = std::string(name) == "numerator" ? &QFilterParams::numerator : &QFilterParams::denominator;
    params.cls().def_property(
        name, [member](const QFilterParams& p) { return p.*member; },
        [member, name](QFilterParams& p, const py::object& value) {
          p.*member = coefficients_from_object(name, value);
        },
        "transfer_function only: real coefficients in descending powers of s (a list; any "
        "iterable of real numbers is accepted); empty for the other kinds");
  }
  params.finish()
      .def("sigma", &QFilterParams::sigma, "sigma = bandwidth / 2 [rad/s].")
      .def("validate_sampling", &QFilterParams::validate_sampling, py::arg("dt"),
           "validate() plus the rules for sample time dt [s]: cutoff and the highest harmonic "
           "(n_bandpass * fundamental + sigma) below the Nyquist frequency pi/dt.");

  ParamsClass<QFilterDesign>(m, "QFilterDesign",
                             "Tuning figures of a Q filter from its analytic response.")
      .field("max_gain", &QFilterDesign::max_gain, "max |Q(j omega)| over omega >= 0")
      .field("max_gain_frequency", &QFilterDesign::max_gain_frequency,
             "[rad/s] where max_gain is reached")
      .field("low_frequency_sensitivity", &QFilterDesign::low_frequency_sensitivity,
             "|1 - Q| at low_frequency")
      .field("low_frequency", &QFilterDesign::low_frequency,
             "[rad/s] frequency of low_frequency_sensitivity")
      .field("harmonic_frequencies", &QFilterDesign::harmonic_frequencies,
             "i w0, i = 1..n_harmonics [rad/s]")
      .field("harmonic_sensitivity", &QFilterDesign::harmonic_sensitivity,
             "|1 - Q(j i w0)|, the fraction of each harmonic the DOB leaves")
      .finish();

  m.def("design_summary", &summary, py::arg("params"), py::arg("n_harmonics") = 10,
        py::arg("low_frequency") = 0.0,
        "Peak |Q| (dense log grid, refined), |1 - Q| at the first n_harmonics harmonics "
        "i * fundamental and at low_frequency [rad/s] (0 = 0.1 * cutoff), from the analytic "
        "response.");
  m.def("q_filter_response", &q_filter_response, py::arg("params"), py::arg("omega"),
        "Analytic Q(j omega) of params (omega [rad/s]).");
  m.def(
      "q_filter_response",
      [](const QFilterParams& p, const DoubleArray& omega) {
        return map_frequencies(omega, [&p](double w) { return q_filter_response(p, w); });
      },
      py::arg("params"), py::arg("omega"), "Analytic Q(j omega) at each omega [rad/s] of an array.");
  m.def("q_filter_sensitivity", &q_filter_sensitivity, py::arg("params"), py::arg("omega"),
        "Analytic 1 - Q(j omega) (product form for notch/binomial).");
  m.def(
      "q_filter_sensitivity",
      [](const QFilterParams& p, const DoubleArray& omega) {
        return map_frequencies(omega, [&p](double w) { return q_filter_sensitivity(p, w); });
      },
      py::arg("params"), py::arg("omega"), "Analytic 1 - Q(j omega) at each omega [rad/s].");

  // ---- QFilter
  py::class_<QFilter> cls(
      m, "QFilter",
      "Q (or s Q with derivative=True) as a discrete filter for sample time dt: modal "
      "(partial-fraction) realisation, each block discretised by first-order hold "
      "(ramp-invariant; exact for piecewise-linear inputs). update() is allocation-free. "
      "Copies keep the filter state; pickling restores a freshly reset filter.");
  const QFilterParams defaults{};
  cls.def(py::init<const QFilterParams&, double, bool>(), py::arg("params"), py::arg("dt"),
          py::arg("derivative") = false,
          "Discretise params for sample time dt [s] > 0; derivative=True realises s Q(s).")
      .def(py::init([](const py::object& kind, double cutoff, double fundamental, int n_bandpass,
                       double bandwidth, int order, double lower_corner_floor, double dt,
                       bool derivative) {
             QFilterParams p;
             p.kind = kind_from_object(kind);
             p.cutoff = cutoff;
             p.fundamental = fundamental;
             p.n_bandpass = n_bandpass;
             p.bandwidth = bandwidth;
             p.order = order;
             p.lower_corner_floor = lower_corner_floor;
             return QFilter(p, dt, derivative);
           }),
           py::kw_only(), py::arg("kind") = "thesis", py::arg("cutoff") = defaults.cutoff,
           py::arg("fundamental") = defaults.fundamental,
           py::arg("n_bandpass") = defaults.n_bandpass, py::arg("bandwidth") = defaults.bandwidth,
           py::arg("order") = defaults.order,
           py::arg("lower_corner_floor") = defaults.lower_corner_floor, py::arg("dt") = 1e-3,
           py::arg("derivative") = false,
           "Keyword construction: the QFilterParams fields (those a kind does not use may be "
           "omitted), dt [s] (default 1e-3) and derivative.")
      .def("update", &QFilter::update, py::arg("u"),
           "One sample: the output for input u; advances the state.")
      .def(
          "filter",
          [](QFilter& q, const DoubleArray& u) {
            py::ssize_t non_singleton = 0;
            for (py::ssize_t i = 0; i < u.ndim(); ++i) non_singleton += u.shape(i) > 1;
            if (non_singleton > 1) {
              std::string shape;
              for (py::ssize_t i = 0; i < u.ndim(); ++i) {
                shape += (i ? ", " : "") + std::to_string(u.shape(i));
              }
              throw std::invalid_argument("QFilter.filter.u (shape (" + shape +
                                          ")) must be one signal: (n,), (n, 1) or (1, n)");
            }
            const Eigen::VectorXd in = flat(u);
            Eigen::VectorXd y;
            {
              py::gil_scoped_release release;
              y = q.filter(in);
            }
            py::array_t<double> out(shape_of(u));
            std::copy(y.data(), y.data() + y.size(), out.mutable_data());
            return out;
          },
          py::arg("u"),
          "update() over a whole signal (one C++ call, GIL released), continuing from the "
          "current state; returns an array of the input's shape.")
      .def("retune", &QFilter::retune, py::arg("fundamental"),
           "Thesis and notch kinds: move the bands / notches to the harmonics of "
           "`fundamental` [rad/s] (same n_bandpass, bandwidth, cutoff, floor), discretised "
           "again in place (allocation-free; the coefficients of a fresh QFilter at that "
           "fundamental). The state is mapped so the output stays continuous: the steady "
           "state for the last input is the new design's, each mode keeps its deviation from "
           "it (a notch pair also that part's derivative). ValueError naming the field for an "
           "invalid fundamental (validate_sampling at this dt) or another kind; the filter "
           "is then unchanged.")
      .def_static("cache_set_enabled", &QFilterDesignCache::set_enabled, py::arg("enabled"),
                  "Switch the process-wide design cache on (default) or off (every QFilter "
                  "designed afresh, nothing stored). Cached and fresh filters are bit-identical.")
      .def_static("cache_enabled", &QFilterDesignCache::enabled, "Whether the design cache is on.")
      .def_static("cache_clear", &QFilterDesignCache::clear,
                  "Drop every cached design and zero the counters.")
      .def_static(
          "cache_stats",
          []() {
            const QFilterCacheStats s = QFilterDesignCache::stats();
            py::dict d;
            d["hits"] = s.hits;
            d["misses"] = s.misses;
            d["entries"] = s.entries;
            d["states"] = s.states;
            d["max_entries"] = QFilterDesignCache::kMaxEntries;
            d["max_states"] = QFilterDesignCache::kMaxStates;
            return d;
          },
          "The design cache's counters: dict with hits, misses, entries, states (sum of "
          "the cached filters' orders) and the bounds max_entries, max_states.")
      .def("reset", &QFilter::reset, py::arg("u0") = 0.0,
           "Steady state for the constant input u0: the next output is u0 (0 for the "
           "derivative filter).")
      .def("response", py::overload_cast<double>(&QFilter::response, py::const_), py::arg("omega"),
           "Analytic continuous response at omega [rad/s] (times j omega if derivative).")
      .def(
          "response",
          [](const QFilter& q, const DoubleArray& omega) {
            return map_frequencies(omega, [&q](double w) { return q.response(w); });
          },
          py::arg("omega"), "Analytic continuous response at each omega [rad/s] of an array.")
      .def("discrete_response", py::overload_cast<double>(&QFilter::discrete_response, py::const_),
           py::arg("omega"), "Response of the discrete filter at z = exp(j omega dt).")
      .def(
          "discrete_response",
          [](const QFilter& q, const DoubleArray& omega) {
            return map_frequencies(omega, [&q](double w) { return q.discrete_response(w); });
          },
          py::arg("omega"), "Discrete response at each omega [rad/s] of an array.")
      .def("realised_response", py::overload_cast<double>(&QFilter::realised_response, py::const_),
           py::arg("omega"),
           "Continuous response of the modal realisation (equals response() to rounding).")
      .def(
          "realised_response",
          [](const QFilter& q, const DoubleArray& omega) {
            return map_frequencies(omega, [&q](double w) { return q.realised_response(w); });
          },
          py::arg("omega"), "Continuous response of the realisation at each omega of an array.")
      .def("band_response", &QFilter::band_response, py::arg("band"), py::arg("omega"),
           "Thesis kind: term `band` of eq 4.5 at j omega (0 = the low-pass, i = band-pass i).")
      .def(
          "band_response",
          [](const QFilter& q, int band, const DoubleArray& omega) {
            return map_frequencies(omega, [&q, band](double w) { return q.band_response(band, w); });
          },
          py::arg("band"), py::arg("omega"), "band_response at each omega [rad/s] of an array.")
      .def("poles", &QFilter::poles, "Continuous poles of the realisation [rad/s] (complex array).")
      .def("discrete_poles", &QFilter::discrete_poles, "Discrete poles exp(p dt) (complex array).")
      .def(
          "design_summary",
          [](const QFilter& q, int n_harmonics, double low_frequency) {
            return design_summary(q.params(), n_harmonics, low_frequency);
          },
          py::arg("n_harmonics") = 10, py::arg("low_frequency") = 0.0,
          "design_summary(self.params, n_harmonics, low_frequency): peak |Q| and |1 - Q| at "
          "the harmonics and at low_frequency (0 = 0.1 * cutoff) [rad/s].")
      .def_property_readonly(
          "params", [](const QFilter& q) { return q.params(); }, "The design (a copy).")
      .def_property_readonly("dt", &QFilter::dt, "Sample time [s].")
      .def_property_readonly("order", &QFilter::order, "Number of states of the realisation.")
      .def_property_readonly("is_derivative", &QFilter::is_derivative,
                             "True if the filter realises s Q(s).")
      .def("__copy__", [](const QFilter& q) { return QFilter(q); }, "A copy, state included.")
      .def("__deepcopy__", [](const QFilter& q, const py::dict&) { return QFilter(q); },
           py::arg("memo"), "A copy, state included.")
      .def("__repr__",
           [](const QFilter& q) {
             return "QFilter(params=" + repr_of(py::cast(q.params())) +
                    ", dt=" + repr_of(py::float_(q.dt())) +
                    ", derivative=" + (q.is_derivative() ? "True" : "False") + ")";
           })
      .def(py::pickle(
          [](const QFilter& q) { return py::make_tuple(q.params(), q.dt(), q.is_derivative()); },
          [](const py::tuple& state) {
            if (state.size() != 3) {
              throw std::invalid_argument("QFilter pickle state must be (params, dt, derivative)");
            }
            return QFilter(state[0].cast<QFilterParams>(), state[1].cast<double>(),
                           state[2].cast<bool>());
          }));
}

}  // namespace quadrobust::bindings
