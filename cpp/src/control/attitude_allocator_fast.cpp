// The dedicated solver of the attitude allocator: projected Newton on the call's box
// (Bertsekas, "Projected Newton methods for optimization problems with simple
// constraints", SIAM J. Control Optim. 20(2), 1982). Everything is fixed-size: no
// allocation.
//
// One iteration at z (inside the box [lo, hi]), with g = grad J, H = hess J:
//  1. eps_i = min(0.01 (hi_i - lo_i), ||z - P(z - g)||_inf); variable i is active when
//     it lies within eps_i of a bound and g pushes it outwards (or lo_i = hi_i). An
//     active variable is sent onto its bound (d_i = bound - z_i). (Bertsekas uses one
//     fixed eps_bar; with rate-limited boxes a few mrad wide, a fixed band would declare
//     every variable active whose gradient points to the near face: the band is made
//     relative to the box.)
//  2. Free variables: H_FF d_F = -g_F, L D L^T (written out) of the 4x4 matrix with the active
//     rows/columns replaced by the identity (the block-diagonal scaling of Bertsekas:
//     no coupling between active and free, so a degenerate free block cannot amplify
//     the move of an active one). J is not convex: with a large residual (a bound
//     active, mu_Z + g < 0) the exact Hessian can be indefinite. Then the Gauss-Newton
//     Hessian dB^T dB + 2 w e_psi e_psi^T (positive semi-definite) is used with a
//     Levenberg-Marquardt shift lambda I that grows x100 until the factorisation succeeds.
//     (Shifting the indefinite exact Hessian instead needs a shift of the size of its
//     negative curvature and then crawls: we saw 100 iterations of 5 mrad steps.)
//  3. Armijo search along the projection arc z(a) = P(z + a d), a = a0, a0/2, ...
//     (a0 = 1; after the Gauss-Newton fallback a0 = the step to the first bound a free
//     variable meets, because with negative curvature the minimiser along d is there):
//     J(z(a)) <= J(z) + 1e-4 g . (z(a) - z) + noise, noise = 8 eps (|J| + |r| (|mu| +
//     U1/m + g)), the rounding of J (r = mu - B is a difference of terms of that size).
//     The last term admits the final Newton steps, whose decrease (~1e-17 when J ~ 1e-2)
//     J cannot resolve although g and H, and hence the step, are still accurate.
// Stop: J(z) <= exact_fit_cost() before an iteration (the exact-fit stop of
// attitude_allocator.hpp; checked on the start without evaluating anything, its J is
// known), a full step (a = 1) with ||z(1) - z||_inf <= tolerance (Newton is quadratic
// there, so the error left is far smaller), or a Newton direction below tolerance
// (not taken: z is within tolerance already, and J and B(z) are then known).
#include <algorithm>
#include <cmath>
#include <limits>

#include "quadrobust/control/attitude_allocator.hpp"

namespace quadrobust {

namespace {
constexpr double kEpsBand = 0.01;    // widest epsilon-active band, as a share of the box width
constexpr double kArmijo = 1e-4;     // sufficient-decrease constant
constexpr double kRounding = 8.0 * std::numeric_limits<double>::epsilon();

/// Solves a x = b for a symmetric 4x4 a by an L D L^T factorisation written out for the
/// fixed size (no square roots, one division per pivot; the generic Eigen::LLT took ~40 %
/// of a solve). False unless a is positive definite (a pivot <= 0 or NaN).
inline bool ldlt_solve(const Eigen::Matrix4d& a, const Eigen::Vector4d& b, Eigen::Vector4d& x) {
  double l[4][4], d[4], inv_d[4];
  for (int j = 0; j < 4; ++j) {
    double pivot = a(j, j);
    for (int k = 0; k < j; ++k) pivot -= l[j][k] * l[j][k] * d[k];
    if (!(pivot > 0.0)) return false;
    d[j] = pivot;
    inv_d[j] = 1.0 / pivot;
    for (int i = j + 1; i < 4; ++i) {
      double sum = a(i, j);
      for (int k = 0; k < j; ++k) sum -= l[i][k] * l[j][k] * d[k];
      l[i][j] = sum * inv_d[j];
    }
  }
  double y[4];
  for (int i = 0; i < 4; ++i) {
    double sum = b(i);
    for (int k = 0; k < i; ++k) sum -= l[i][k] * y[k];
    y[i] = sum;
  }
  for (int i = 3; i >= 0; --i) {
    double sum = y[i] * inv_d[i];
    for (int k = i + 1; k < 4; ++k) sum -= l[k][i] * x(k);
    x(i) = sum;
  }
  return x.allFinite();
}

inline Eigen::Vector4d project(const Eigen::Vector4d& z, const Eigen::Vector4d& lo, const Eigen::Vector4d& hi) {
  return z.cwiseMax(lo).cwiseMin(hi);
}
}  // namespace

AllocationResult AttitudeAllocator::solve_fast(const AllocationCost& cost, const Start& start,
                                               const Eigen::Vector4d& lo, const Eigen::Vector4d& hi) const {
  const AttitudeAllocatorParams& p = params_;
  const double tol = p.tolerance;
  const double exact_fit = p.exact_fit_cost();
  AllocationResult r;
  Eigen::Vector4d z = project(start.z, lo, hi);
  Eigen::Vector4d g, g_trial;
  Eigen::Matrix4d h, h_trial, h_gn, h_gn_trial;
  Eigen::Vector3d b, b_trial;  // B(z): the result's mu_applied without another evaluation
  double j;
  int code = 5;  // max_iterations unless a stop test is met
  int iterations = 0;
  // A start that is an exact fit already (its J is known; false for a NaN cost) needs
  // no derivatives and no iteration.
  const bool start_fits = start.cost <= exact_fit;
  if (start_fits) {
    j = start.cost;
    b = start.mu_applied;
    code = 2;
  } else {
    j = cost.evaluate(z, &g, &h, &h_gn, &b);
  }

  while (!start_fits && iterations < p.max_iterations) {
    if (!std::isfinite(j) || !g.allFinite() || !h.allFinite()) {
      code = AllocationResult::kNonFiniteResult;
      break;
    }
    if (j <= exact_fit) {  // J >= 0 everywhere: a global minimiser to tolerance (header)
      code = 2;
      break;
    }
    ++iterations;

    // 1. epsilon-active set.
    const Eigen::Vector4d pg = z - project(z - g, lo, hi);
    const double pg_norm = pg.cwiseAbs().maxCoeff();
    if (pg_norm == 0.0) {  // stationary on the box (e.g. U1 = 0 with zero angle gradient)
      code = 4;
      break;
    }
    bool active[4];
    Eigen::Vector4d d = Eigen::Vector4d::Zero();
    for (int i = 0; i < 4; ++i) {
      const double eps = std::min(kEpsBand * (hi(i) - lo(i)), pg_norm);
      if (lo(i) == hi(i)) {
        active[i] = true;
        d(i) = lo(i) - z(i);
      } else if (z(i) <= lo(i) + eps && g(i) > 0.0) {
        active[i] = true;
        d(i) = lo(i) - z(i);
      } else if (z(i) >= hi(i) - eps && g(i) < 0.0) {
        active[i] = true;
        d(i) = hi(i) - z(i);
      } else {
        active[i] = false;
      }
    }

    // 2. Newton direction on the free variables: the exact Hessian when its free block is
    //    positive definite, else Gauss-Newton with a growing Levenberg-Marquardt shift.
    double scale = 1.0;
    bool any_free = false;
    bool gauss_newton = false;
    for (int i = 0; i < 4; ++i) {
      if (!active[i]) {
        any_free = true;
        scale = std::max(scale, std::abs(h(i, i)));
      }
    }
    if (any_free) {
      Eigen::Vector4d rhs = -g;
      for (int i = 0; i < 4; ++i) {
        if (active[i]) rhs(i) = 0.0;
      }
      bool ok = false;
      for (int attempt = 0; attempt < 10 && !ok; ++attempt) {
        gauss_newton = attempt > 0;
        // attempt 0: exact Hessian + rounding-level shift; then Gauss-Newton, shift x100 each time.
        const double lambda = attempt == 0 ? 1e-14 * scale : 1e-10 * scale * std::pow(100.0, attempt - 1);
        Eigen::Matrix4d m = attempt == 0 ? h : h_gn;
        for (int i = 0; i < 4; ++i) {
          if (active[i]) {
            m.row(i).setZero();
            m.col(i).setZero();
            m(i, i) = 1.0;
          } else {
            m(i, i) += lambda;
          }
        }
        Eigen::Vector4d step;
        if (!ldlt_solve(m, rhs, step)) continue;
        for (int i = 0; i < 4; ++i) {
          if (!active[i]) d(i) = step(i);
        }
        ok = true;
      }
      if (!ok) {  // not reached in practice: a scaled gradient step
        for (int i = 0; i < 4; ++i) {
          if (!active[i]) d(i) = -g(i) / scale;
        }
      }
    }

    if (d.cwiseAbs().maxCoeff() <= tol) {  // z is within tolerance: the step is not taken
      code = 4;
      break;
    }

    // 3. Armijo search along the projection arc.
    // With negative curvature along the free variables (the Gauss-Newton fallback) J
    // falls faster than its model, and the minimiser along d is usually on the box:
    // start at the first bound a free variable hits, not at the (short) GN step.
    double alpha = 1.0;
    if (gauss_newton) {
      double hit = std::numeric_limits<double>::infinity();
      for (int i = 0; i < 4; ++i) {
        if (active[i] || d(i) == 0.0) continue;
        hit = std::min(hit, ((d(i) > 0.0 ? hi(i) : lo(i)) - z(i)) / d(i));
      }
      if (hit > 1.0 && std::isfinite(hit)) alpha = hit;
    }
    // Rounding of J: r = mu - B is a difference of terms of size |mu|, U1/m and g, so J
    // carries an absolute error of about eps |r| (|mu| + U1/m + g) on top of eps J.
    const double noise = kRounding * (std::abs(j) + std::sqrt(2.0 * std::abs(j)) *
                                                        (cost.mu.cwiseAbs().maxCoeff() + std::abs(z(3)) / p.nominal_mass +
                                                         p.gravity));
    bool accepted = false;
    Eigen::Vector4d z_trial;
    double j_trial = j;
    while (alpha >= 0x1p-40) {
      z_trial = project(z + alpha * d, lo, hi);
      j_trial = cost.evaluate(z_trial, &g_trial, &h_trial, &h_gn_trial, &b_trial);
      if (j_trial <= j + kArmijo * g.dot(z_trial - z) + noise) {
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted) {  // no decrease above rounding along d: as far as double precision goes
      code = -4;
      break;
    }
    const double moved = (z_trial - z).cwiseAbs().maxCoeff();
    z = z_trial;
    j = j_trial;
    g = g_trial;
    h = h_trial;
    h_gn = h_gn_trial;
    b = b_trial;
    if (alpha >= 1.0 && moved <= tol) {
      code = 4;
      break;
    }
  }

  r.z = z;
  r.iterations = iterations;
  r.solver_code = code;
  r.converged = code == 4 || code == 2;
  r.fell_back = false;
  r.cost = j;
  r.mu_applied = b;
  finish(r, nullptr, lo, hi);
  return r;
}

}  // namespace quadrobust
