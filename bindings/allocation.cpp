// Bindings for cpp/include/quadrobust/control/attitude_allocator.hpp: the attitude
// allocator of thesis chapter 5 (desired phi, theta, psi and U1 from the virtual control
// mu by constrained optimisation; analytical, NLopt SLSQP and a dedicated projected
// Newton solver).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "enum_binding.hpp"
#include "params_binding.hpp"
#include "quadrobust/control/attitude_allocator.hpp"

namespace quadrobust::bindings {

namespace py = pybind11;

namespace {

using ArrayLike = py::array_t<double, py::array::forcecast>;

std::string shape_text(const ArrayLike& a) {
  std::string shape;
  for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
  if (a.ndim() == 1) shape += ",";
  return "(" + shape + ")";
}

/// An N-vector from any array-like with N entries: (N,), (N, 1), (1, N), lists, any
/// order or stride; anything else raises ValueError naming the argument.
template <int N>
Eigen::Matrix<double, N, 1> vec(const ArrayLike& a, const char* where) {
  const py::ssize_t nd = a.ndim();
  const bool ok = a.size() == N && (nd == 1 || (nd == 2 && (a.shape(0) == 1 || a.shape(1) == 1)));
  if (!ok) {
    throw std::invalid_argument(std::string(where) + " (shape " + shape_text(a) + ") must have " +
                                std::to_string(N) + " entries: shape (" + std::to_string(N) + ",), (" +
                                std::to_string(N) + ", 1) or (1, " + std::to_string(N) + ")");
  }
  const auto flat = a.attr("reshape")(-1).cast<ArrayLike>();
  const auto view = flat.unchecked<1>();
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v(i) = view(i);
  return v;
}

std::string repr_result(const AllocationResult& r) {
  auto vec_text = [](const auto& v) {
    std::string s = "[";
    for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + py::repr(py::float_(v(i))).cast<std::string>();
    return s + "]";
  };
  return "AllocationResult(z=" + vec_text(r.z) + ", mu_applied=" + vec_text(r.mu_applied) +
         ", cost=" + py::repr(py::float_(r.cost)).cast<std::string>() +
         ", iterations=" + std::to_string(r.iterations) + ", converged=" + (r.converged ? "True" : "False") +
         ", fell_back=" + (r.fell_back ? "True" : "False") + ", solver_code=" + std::to_string(r.solver_code) +
         ", bound_active=" + (r.bound_active ? "True" : "False") + ")";
}

/// allocate() over a sequence, GIL released: mu (N, 3), yaw_reference scalar or (N,).
py::dict allocate_many(AttitudeAllocator& a, const ArrayLike& mu, const ArrayLike& yaw_reference) {
  if (mu.ndim() != 2 || mu.shape(1) != 3) {
    throw std::invalid_argument("AttitudeAllocator.allocate_many.mu (shape " + shape_text(mu) +
                                ") must have shape (N, 3)");
  }
  const py::ssize_t n = mu.shape(0);
  const bool scalar_yaw = yaw_reference.ndim() == 0 || (yaw_reference.ndim() == 1 && yaw_reference.size() == 1 && n != 1);
  if (!scalar_yaw && !(yaw_reference.ndim() == 1 && yaw_reference.shape(0) == n)) {
    throw std::invalid_argument("AttitudeAllocator.allocate_many.yaw_reference (shape " +
                                shape_text(yaw_reference) + ") must be a scalar or have shape (N,) = (" +
                                std::to_string(n) + ",)");
  }
  std::vector<Eigen::Vector3d> commands(static_cast<std::size_t>(n));
  std::vector<double> yaws(static_cast<std::size_t>(n));
  const auto m = mu.unchecked<2>();
  const auto flat_yaw = yaw_reference.attr("reshape")(-1).cast<ArrayLike>();
  const auto y = flat_yaw.unchecked<1>();
  for (py::ssize_t k = 0; k < n; ++k) {
    commands[static_cast<std::size_t>(k)] = Eigen::Vector3d(m(k, 0), m(k, 1), m(k, 2));
    yaws[static_cast<std::size_t>(k)] = scalar_yaw ? y(0) : y(k);
  }
  py::array_t<double> z({n, py::ssize_t{4}}), applied({n, py::ssize_t{3}}), cost(n);
  py::array_t<int> iterations(n), code(n);
  py::array_t<bool> converged(n), fell_back(n), bound_active(n);
  auto zv = z.mutable_unchecked<2>();
  auto av = applied.mutable_unchecked<2>();
  auto cv = cost.mutable_unchecked<1>();
  auto iv = iterations.mutable_unchecked<1>();
  auto sv = code.mutable_unchecked<1>();
  auto okv = converged.mutable_unchecked<1>();
  auto fv = fell_back.mutable_unchecked<1>();
  auto bv = bound_active.mutable_unchecked<1>();
  {
    py::gil_scoped_release release;
    for (py::ssize_t k = 0; k < n; ++k) {
      const AllocationResult r = a.allocate(commands[static_cast<std::size_t>(k)], yaws[static_cast<std::size_t>(k)]);
      for (int i = 0; i < 4; ++i) zv(k, i) = r.z(i);
      for (int i = 0; i < 3; ++i) av(k, i) = r.mu_applied(i);
      cv(k) = r.cost;
      iv(k) = r.iterations;
      sv(k) = r.solver_code;
      okv(k) = r.converged;
      fv(k) = r.fell_back;
      bv(k) = r.bound_active;
    }
  }
  py::dict out;
  out["z"] = z;
  out["mu_applied"] = applied;
  out["cost"] = cost;
  out["iterations"] = iterations;
  out["solver_code"] = code;
  out["converged"] = converged;
  out["fell_back"] = fell_back;
  out["bound_active"] = bound_active;
  return out;
}

}  // namespace

void define_allocation(py::module_& m) {
  auto method = bind_string_enum<AllocationMethod>(
      m, "AllocationMethod", "How AttitudeAllocator turns mu into [phi, theta, psi, U1].",
      {{"analytical", AllocationMethod::analytical,
        "closed form of eq 6.12-6.14 (vertical floor), clipped into the magnitude and rate box"},
       {"slsqp", AllocationMethod::slsqp, "NLopt LD_SLSQP on the box (thesis ch. 5), analytic gradient"},
       {"fast", AllocationMethod::fast,
        "projected Newton on the box with the exact Hessian (same problem as slsqp, ~10x faster)"}});

  auto warm_start = bind_string_enum<AllocationStart>(
      m, "AllocationStart", "Where AttitudeAllocator's optimisers (slsqp, fast) start each call.",
      {{"previous", AllocationStart::previous, "z_prev, the previous solution (the thesis's warm start)"},
       {"previous_or_closed_form", AllocationStart::previous_or_closed_form,
        "the lower-cost of z_prev and the bounded analytical solution (default; a reachable command is then "
        "certified by the exact-fit stop without iterating)"}});

  auto params =
      ParamsClass<AttitudeAllocatorParams>(
          m, "AttitudeAllocatorParams",
          "Attitude allocation of thesis ch. 5: minimise 1/2 |mu - B(z)|^2 + w (psi - psi_ref)^2 over "
          "z = [phi, theta, psi, U1] subject to lower <= z <= upper (eq 5.6) and |z - z_prev| <= "
          "rate_limit dt (eq 5.7). Defaults: tilt +-30 deg, yaw +-pi, U1 in [0, 36] N; rates 3, 3, 1 rad/s "
          "and 200 N/s; w = 50.")
          .field("method", &AttitudeAllocatorParams::method, "'analytical', 'slsqp' or 'fast'")
          .field("warm_start", &AttitudeAllocatorParams::warm_start,
                 "'previous_or_closed_form' (default) or 'previous': the optimisers' start")
          .field("lower", &AttitudeAllocatorParams::lower,
                 "z_min = [phi, theta, psi, U1] [rad, rad, rad, N]; |tilt| <= pi/2, U1 >= 0")
          .field("upper", &AttitudeAllocatorParams::upper, "z_max [rad, rad, rad, N], >= lower")
          .field("rate_limit", &AttitudeAllocatorParams::rate_limit,
                 "max |dz/dt| [rad/s, rad/s, rad/s, N/s], >= 0 (eq 5.7: per call rate_limit dt)")
          .field("yaw_weight", &AttitudeAllocatorParams::yaw_weight,
                 "w [m^2/(s^4 rad^2)], >= 0; 0 = the thesis's cost, where yaw is free and drifts")
          .field("min_vertical_acceleration", &AttitudeAllocatorParams::min_vertical_acceleration,
                 "floor of mu_Z + g in the analytical solution [m/s^2], in (0, gravity) (default 0.3 g)")
          .field("nominal_mass", &AttitudeAllocatorParams::nominal_mass, "m_n [kg], > 0")
          .field("gravity", &AttitudeAllocatorParams::gravity, "g [m/s^2], > 0")
          .field("max_iterations", &AttitudeAllocatorParams::max_iterations,
                 "Newton iterations (fast) / objective evaluations (slsqp), >= 1")
          .field("tolerance", &AttitudeAllocatorParams::tolerance,
                 "stop when a full step moves no component more than this [rad, N], > 0")
          .finish();
  enum_property(params, "method", &AttitudeAllocatorParams::method, "'analytical', 'slsqp' or 'fast'", method);
  enum_property(params, "warm_start", &AttitudeAllocatorParams::warm_start,
                "'previous_or_closed_form' (default) or 'previous': the optimisers' start", warm_start);
  params.def("exact_fit_cost", &AttitudeAllocatorParams::exact_fit_cost,
             "J [m^2/s^4] at or below which a point is accepted as an exact fit: 1/2 (tolerance / nominal_mass)^2");

  py::class_<AllocationResult> result(m, "AllocationResult", "Outcome of one AttitudeAllocator.allocate call.");
  result
      .def_readonly("z", &AllocationResult::z, "[phi_r, theta_r, psi_r, U1] [rad, rad, rad, N]")
      .def_readonly("mu_applied", &AllocationResult::mu_applied,
                    "B(z) [m/s^2]: the acceleration z realises on the nominal model (feed it to the AbDOB)")
      .def_readonly("cost", &AllocationResult::cost, "J(z) [m^2/s^4]; NaN for a non-finite input")
      .def_readonly("iterations", &AllocationResult::iterations,
                    "Newton iterations (fast), objective evaluations (slsqp), 0 (analytical)")
      .def_readonly("converged", &AllocationResult::converged, "the method's stop test was met")
      .def_readonly("fell_back", &AllocationResult::fell_back,
                    "the bounded analytical solution replaced the method's own (failure or non-finite input)")
      .def_readonly("solver_code", &AllocationResult::solver_code,
                    "0 analytical; nlopt::result (1..6; 2 = exact fit) or NLopt's negative error code (slsqp); "
                    "2 exact fit, 4 step below tolerance, 5 max_iterations, -4 no decrease above rounding "
                    "(fast); NON_FINITE_RESULT, NON_FINITE_INPUT")
      .def_readonly("bound_active", &AllocationResult::bound_active,
                    "some component lies on a face of the call's box (magnitude or rate bound)")
      .def("__repr__", &repr_result);
  result.attr("NON_FINITE_RESULT") = AllocationResult::kNonFiniteResult;
  result.attr("NON_FINITE_INPUT") = AllocationResult::kNonFiniteInput;

  py::class_<AttitudeAllocator>(
      m, "AttitudeAllocator",
      "Desired attitude and thrust from the virtual control mu (thesis ch. 5, eq 5.1-5.7, plus a yaw "
      "term). Keeps the previous solution z_prev: the warm start and the centre of the rate box.")
      .def(py::init<const AttitudeAllocatorParams&, double>(), py::arg("params"), py::arg("dt"),
           "params: AttitudeAllocatorParams; dt [s] > 0: the period between calls. Starts at hover.")
      .def(
          "allocate",
          [](AttitudeAllocator& a, const ArrayLike& mu, double yaw_reference) {
            return a.allocate(vec<3>(mu, "AttitudeAllocator.allocate.mu"), yaw_reference);
          },
          py::arg("mu"), py::arg("yaw_reference"),
          "One allocation for mu [m/s^2] (world, Z up, gravity not included) and the yaw reference "
          "[rad]; returns an AllocationResult whose z becomes z_prev.")
      .def("allocate_many", &allocate_many, py::arg("mu"), py::arg("yaw_reference"),
           "allocate() for each row of mu (N, 3) with a scalar or (N,) yaw reference, in C++ without "
           "the GIL; returns a dict of arrays z (N, 4), mu_applied (N, 3), cost, iterations, "
           "solver_code, converged, fell_back, bound_active.")
      .def(
          "analytical",
          [](const AttitudeAllocator& a, const ArrayLike& mu, double yaw_reference) {
            return a.analytical(vec<3>(mu, "AttitudeAllocator.analytical.mu"), yaw_reference);
          },
          py::arg("mu"), py::arg("yaw_reference"),
          "The bounded analytical solution in the current box (the fallback); changes nothing.")
      .def(
          "reset",
          [](AttitudeAllocator& a, const py::object& z0) {
            if (z0.is_none()) {
              a.reset(a.hover_solution());
            } else {
              a.reset(vec<4>(z0.cast<ArrayLike>(), "AttitudeAllocator.reset.z0"));
            }
          },
          py::arg("z0") = py::none(),
          "Set z_prev = z0 [phi, theta, psi, U1] (default: hover_solution()); z0 must lie in "
          "[lower, upper]. Counters are kept.")
      .def("hover_solution", &AttitudeAllocator::hover_solution,
           "[0, 0, 0, m_n g] clipped into [lower, upper]: the initial z_prev.")
      .def("box_lower", &AttitudeAllocator::box_lower,
           "Lower corner of the next call's box, max(lower, z_prev - rate_limit dt).")
      .def("box_upper", &AttitudeAllocator::box_upper,
           "Upper corner of the next call's box, min(upper, z_prev + rate_limit dt).")
      .def_property_readonly(
          "previous", [](const AttitudeAllocator& a) { return Eigen::Vector4d(a.previous()); },
          "z_prev, the last solution (a copy)")
      .def_property_readonly("fallback_count", &AttitudeAllocator::fallback_count,
                             "calls that returned the bounded analytical fallback")
      .def_property_readonly("solve_count", &AttitudeAllocator::solve_count, "allocate() calls so far")
      .def_property_readonly(
          "params", [](const AttitudeAllocator& a) { return a.params(); }, "The parameters (a copy).")
      .def_property_readonly("dt", &AttitudeAllocator::dt, "Period between calls [s].")
      .def("__copy__", [](const AttitudeAllocator& a) { return AttitudeAllocator(a); },
           "An independent copy (its own NLopt optimiser) with the same z_prev and counters.")
      .def(
          "__deepcopy__", [](const AttitudeAllocator& a, const py::dict&) { return AttitudeAllocator(a); },
          py::arg("memo"), "Same as __copy__.")
      .def("__repr__", [](const AttitudeAllocator& a) {
        return "AttitudeAllocator(params=" + py::repr(py::cast(a.params())).cast<std::string>() +
               ", dt=" + py::repr(py::float_(a.dt())).cast<std::string>() + ")";
      });

  m.def(
      "allocation_output",
      [](const ArrayLike& z, double nominal_mass, double gravity) {
        return allocation_output(vec<4>(z, "allocation_output.z"), nominal_mass, gravity);
      },
      py::arg("z"), py::arg("nominal_mass") = 1.15, py::arg("gravity") = 9.8,
      "B(z) of eq 5.4 = R(phi, theta, psi) e_z U1 / m_n - g e_z [m/s^2] for z = [phi, theta, psi, U1].");
  m.def(
      "allocation_jacobian",
      [](const ArrayLike& z, double nominal_mass) {
        return allocation_jacobian(vec<4>(z, "allocation_jacobian.z"), nominal_mass);
      },
      py::arg("z"), py::arg("nominal_mass") = 1.15, "dB/dz (3, 4) at z = [phi, theta, psi, U1].");
}

}  // namespace quadrobust::bindings
