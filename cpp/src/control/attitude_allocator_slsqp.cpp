// SLSQP path of the attitude allocator: NLopt's LD_SLSQP (Kraft's SQP with BFGS
// updates of the Lagrangian Hessian, the method of thesis section 5.2) on the call's
// box, analytic gradient, warm start (attitude_allocator.hpp), the exact-fit stop as
// NLopt's stopval, and the fallback on every failure.
//
// Variables. SLSQP works on y = S (z - z0), S_i = sqrt(max(G_ii(z0), 1e-2)) with z0 the start and
// G the Gauss-Newton Hessian of J: centred at the warm start (a restart: at its start)
// and scaled so that the curvature is about 1 in every coordinate. Both matter for the
// precision SLSQP can reach (measured over 20000 random calls with 10 ms boxes): on raw
// z (angles in rad,
// U1 in N; curvatures ~100 vs ~0.8) its BFGS start is poorly scaled, and with the
// bounds at |y| ~ 20 instead of ~0.3 the rounding of its bound-constrained QP step,
// times the large gradients of the active variables, made the line search's
// directional derivative positive (Kraft's mode 8) while a free variable was still
// 1e-4 N from its optimum. The map is linear and diagonal, so the problem and its
// minimisers are unchanged; xtol_abs is set to tolerance * S_i, i.e. `tolerance` in z.
//
// Convergence. NLopt reports XTOL_REACHED also when SLSQP stops at mode 8 without
// moving (its "relaxed" test), so its code alone does not mean "converged". We add a
// first-order check: the diagonally scaled projected-gradient step at the result
//   e = max_i |P(z - g_i / G_ii(z))_i - z_i|          [rad, N]
// (G_ii floored at 1e-2 as above)
// (an estimate of the distance to the stationary point on the box) must be
// <= 1000 tolerance (1e-7 with the default). When it fails, SLSQP is restarted from its
// result, re-centred and re-scaled there (a fresh BFGS matrix), at most twice, within
// the max_iterations evaluation budget; over 20000 random calls with 10 ms boxes this
// took the share of unconverged calls from 1.1 % to 0.6 % (the rest stall again at once:
// a limit of SLSQP's bound handling when active bounds carry gradients ~1e6 times the
// free ones). A result that still fails is kept (it is feasible and its cost is within
// ~1e-11 of the optimum's; z within ~5e-6 of it), converged = false.
//
// The nlopt::opt lives in a heap-allocated workspace whose address never changes:
// NLopt's C++ wrapper stores a pointer to the opt inside its objective data, and we
// store a pointer to the workspace as f_data, so neither may move or be copied once
// the objective is set (a copied AttitudeAllocator builds a new workspace).
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <new>
#include <stdexcept>
#include <vector>

#include "quadrobust/control/attitude_allocator.hpp"

namespace quadrobust {

struct SlsqpWorkspace {
  explicit SlsqpWorkspace(const AttitudeAllocatorParams& params)
      : opt(nlopt::LD_SLSQP, 4), lower(4), upper(4), x(4), xtol(4) {
    opt.set_min_objective(&SlsqpWorkspace::objective, this);
    opt.set_stopval(params.exact_fit_cost());  // the exact-fit stop (NLopt code 2)
  }
  SlsqpWorkspace(const SlsqpWorkspace&) = delete;
  SlsqpWorkspace& operator=(const SlsqpWorkspace&) = delete;

  Eigen::Vector4d to_z(const double* y) const {
    return {center(0) + y[0] / scale(0), center(1) + y[1] / scale(1), center(2) + y[2] / scale(2),
            center(3) + y[3] / scale(3)};
  }

  /// J and its gradient in y; a non-finite value stops NLopt through its own failure path.
  static double objective(unsigned /*n*/, const double* y, double* grad, void* data) {
    auto* ws = static_cast<SlsqpWorkspace*>(data);
    ++ws->evaluations;
    Eigen::Vector4d g;
    const double value = ws->cost.evaluate(ws->to_z(y), grad ? &g : nullptr);
    if (!std::isfinite(value) || (grad && !g.allFinite())) throw nlopt::forced_stop();
    if (grad) {
      for (int i = 0; i < 4; ++i) grad[i] = g(i) / ws->scale(i);
    }
    return value;
  }

  nlopt::opt opt;
  AllocationCost cost;
  Eigen::Vector4d center = Eigen::Vector4d::Zero();  // the start (first run) or the restart point
  Eigen::Vector4d scale = Eigen::Vector4d::Ones();   // S
  std::vector<double> lower, upper, x, xtol;  // sized once: NLopt copies them, they never grow
  int evaluations = 0;
};

namespace detail {
void SlsqpWorkspaceDeleter::operator()(SlsqpWorkspace* workspace) const { delete workspace; }

SlsqpWorkspacePtr make_slsqp_workspace(const AttitudeAllocatorParams& params) {
  return SlsqpWorkspacePtr(new SlsqpWorkspace(params));
}
}  // namespace detail

namespace {
constexpr int kMaxRuns = 3;  // the first SLSQP run and up to two re-centred restarts

/// Scaled projected-gradient step at z [rad, N] (header comment: the first-order check).
double first_order_error(const AllocationCost& cost, const Eigen::Vector4d& z, const Eigen::Vector4d& lo,
                         const Eigen::Vector4d& hi) {
  Eigen::Vector4d g;
  Eigen::Matrix4d gn;
  cost.evaluate(z, &g, nullptr, &gn);
  double error = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double curvature = std::max(gn(i, i), 1e-2);
    error = std::max(error, std::abs(std::min(std::max(z(i) - g(i) / curvature, lo(i)), hi(i)) - z(i)));
  }
  return error;
}
}  // namespace

AllocationResult AttitudeAllocator::solve_slsqp(const AllocationCost& cost, const Eigen::Vector4d& start,
                                                const Eigen::Vector4d& lo, const Eigen::Vector4d& hi) {
  SlsqpWorkspace& ws = *slsqp_;
  ws.cost = cost;
  ws.evaluations = 0;
  Eigen::Vector4d z = start;  // inside [lo, hi] (start_point)
  int code = static_cast<int>(nlopt::FAILURE);
  double value = 0.0;
  bool converged = false;
  for (int run = 0; run < kMaxRuns && !converged; ++run) {
    const int budget = params_.max_iterations - ws.evaluations;
    if (budget <= 0) break;  // the evaluation budget is spent: keep the last run's result
    // Variables y = S (z - centre), centred at the current point (see the header comment).
    ws.center = z;
    Eigen::Matrix4d gauss_newton;
    cost.evaluate(z, nullptr, nullptr, &gauss_newton);
    for (int i = 0; i < 4; ++i) {
      const double s = std::sqrt(std::max(gauss_newton(i, i), 1e-2));
      ws.scale(i) = std::isfinite(s) ? s : 0.1;
      ws.lower[i] = (lo(i) - z(i)) * ws.scale(i);
      ws.upper[i] = (hi(i) - z(i)) * ws.scale(i);
      ws.x[i] = 0.0;
      ws.xtol[i] = params_.tolerance * ws.scale(i);
    }
    try {
      ws.opt.set_lower_bounds(ws.lower);
      ws.opt.set_upper_bounds(ws.upper);
      ws.opt.set_xtol_abs(ws.xtol);
      ws.opt.set_maxeval(budget);
      code = static_cast<int>(ws.opt.optimize(ws.x, value));
    } catch (const nlopt::roundoff_limited&) {
      code = static_cast<int>(nlopt::ROUNDOFF_LIMITED);
    } catch (const nlopt::forced_stop&) {
      code = static_cast<int>(nlopt::FORCED_STOP);
    } catch (const std::invalid_argument&) {
      code = static_cast<int>(nlopt::INVALID_ARGS);
    } catch (const std::bad_alloc&) {
      code = static_cast<int>(nlopt::OUT_OF_MEMORY);
    } catch (const std::exception&) {
      code = static_cast<int>(nlopt::FAILURE);
    } catch (...) {
      code = static_cast<int>(nlopt::FAILURE);
    }
    const Eigen::Vector4d next = ws.to_z(ws.x.data());
    if (code < 0 || !next.allFinite() || !std::isfinite(value)) {
      AllocationResult r = bounded_analytical(cost, lo, hi);
      r.fell_back = true;
      r.converged = false;
      r.solver_code = code < 0 ? code : AllocationResult::kNonFiniteResult;
      r.iterations = ws.evaluations;
      return r;
    }
    // SLSQP keeps its iterates in the bounds; the projection only removes the rounding
    // of the map back from y.
    z = next.cwiseMax(lo).cwiseMin(hi);
    converged = code >= 1 && code <= 4 &&  // success, stopval, ftol, xtol (not maxeval/maxtime)
                first_order_error(cost, z, lo, hi) <= 1000.0 * params_.tolerance;
    if (code > 4) break;  // maxeval / maxtime: the budget is spent
  }
  AllocationResult r;
  r.z = z;
  r.iterations = ws.evaluations;
  r.solver_code = code;
  r.converged = converged;
  r.fell_back = false;
  finish(r, &cost, lo, hi);
  return r;
}

}  // namespace quadrobust
