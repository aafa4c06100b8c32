// Attitude allocator (thesis ch. 5): parameters, the model B(z) with its derivatives,
// the bounded analytical solution, and the per-call dispatch. The optimisers are in
// attitude_allocator_fast.cpp and attitude_allocator_slsqp.cpp.
#include "quadrobust/control/attitude_allocator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "quadrobust/common/angles.hpp"
#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfPi = 0.5 * kPi;
constexpr const char* kNames[4] = {"phi", "theta", "psi", "U1"};

/// clamp that keeps NaN as NaN (std::clamp does too, but say it).
inline double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
}  // namespace

void AttitudeAllocatorParams::validate() const {
  constexpr const char* kOwner = "AttitudeAllocatorParams";
  require_finite(kOwner, "lower", lower);
  require_finite(kOwner, "upper", upper);
  for (int i = 0; i < 4; ++i) {
    if (!(lower(i) <= upper(i))) {
      throw_invalid_field(kOwner, "lower[" + std::to_string(i) + "]", lower(i),
                          std::string("be <= upper[") + std::to_string(i) + "] (" +
                              format_value(upper(i)) + ") (" + kNames[i] + ")");
    }
  }
  for (int i = 0; i < 2; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!(lower(i) >= -kHalfPi)) {
      throw_invalid_field(kOwner, "lower" + idx, lower(i), "be >= -pi/2 (tilt)");
    }
    if (!(upper(i) <= kHalfPi)) {
      throw_invalid_field(kOwner, "upper" + idx, upper(i), "be <= pi/2 (tilt)");
    }
  }
  if (!(lower(3) >= 0.0)) {
    throw_invalid_field(kOwner, "lower[3]", lower(3), "be >= 0 (rotors cannot pull)");
  }
  require_nonnegative(kOwner, "rate_limit", rate_limit);
  require_nonnegative(kOwner, "yaw_weight", yaw_weight);
  require_positive(kOwner, "nominal_mass", nominal_mass);
  require_positive(kOwner, "gravity", gravity);
  // The position loop acts through phi, theta and U1: each must be able to move (psi may be
  // fixed by equal bounds or a zero rate), and hover, z = [0, 0, psi, m_n g], must be
  // reachable (the closed loop starts there; AttitudeAllocator::reset() requires it).
  for (int i : {0, 1, 3}) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!(rate_limit(i) > 0.0)) {
      throw_invalid_field(kOwner, "rate_limit" + idx, rate_limit(i),
                          std::string("be > 0: with 0 ") + kNames[i] +
                              " can never leave its start value and the position loop loses that axis");
    }
    if (!(lower(i) < upper(i))) {
      throw_invalid_field(kOwner, "lower" + idx, lower(i),
                          "be < upper" + idx + " (" + format_value(upper(i)) + "): " + kNames[i] +
                              " must be free to move for the position loop to act");
    }
  }
  for (int i = 0; i < 2; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    if (!(lower(i) <= 0.0)) {
      throw_invalid_field(kOwner, "lower" + idx, lower(i), "be <= 0 so that level flight (hover) is inside the box");
    }
    if (!(upper(i) >= 0.0)) {
      throw_invalid_field(kOwner, "upper" + idx, upper(i), "be >= 0 so that level flight (hover) is inside the box");
    }
  }
  const double weight = nominal_mass * gravity;
  if (!(lower(3) < weight)) {
    throw_invalid_field(kOwner, "lower[3]", lower(3),
                        "be < nominal_mass gravity (" + format_value(weight) + " N) so that hover is feasible");
  }
  if (!(upper(3) > weight)) {
    throw_invalid_field(kOwner, "upper[3]", upper(3),
                        "be > nominal_mass gravity (" + format_value(weight) + " N) so that hover is feasible");
  }
  require_positive(kOwner, "min_vertical_acceleration", min_vertical_acceleration);
  if (!(min_vertical_acceleration < gravity)) {
    throw_invalid_field(kOwner, "min_vertical_acceleration", min_vertical_acceleration,
                        "be < gravity (" + format_value(gravity) + ") so that hover is feasible");
  }
  if (!(max_iterations >= 1)) {
    throw_invalid_field(kOwner, "max_iterations", max_iterations, "be >= 1");
  }
  if (!(max_iterations <= kMaxIterations)) {
    throw_invalid_field(kOwner, "max_iterations", max_iterations,
                        "be <= " + std::to_string(kMaxIterations) +
                            ": a call that cannot converge runs them all, in every control step");
  }
  require_positive(kOwner, "tolerance", tolerance);
  if (!(tolerance >= kMinTolerance)) {
    throw_invalid_field(kOwner, "tolerance", tolerance,
                        "be >= 1e-14: a step below it is not resolved in double precision at the "
                        "magnitudes of z (eps 36 N = 8e-15 N), so the step test could never stop");
  }
}

Eigen::Vector3d allocation_output(const Eigen::Vector4d& z, double nominal_mass, double gravity) {
  double sf, cf, st, ct, sp, cp;
  fast_sincos(z(0), sf, cf);
  fast_sincos(z(1), st, ct);
  fast_sincos(z(2), sp, cp);
  const double u = z(3) / nominal_mass;
  return {(cp * st * cf + sp * sf) * u, (sp * st * cf - cp * sf) * u, ct * cf * u - gravity};
}

Eigen::Matrix<double, 3, 4> allocation_jacobian(const Eigen::Vector4d& z, double nominal_mass) {
  double sf, cf, st, ct, sp, cp;
  fast_sincos(z(0), sf, cf);
  fast_sincos(z(1), st, ct);
  fast_sincos(z(2), sp, cp);
  const double u = z(3) / nominal_mass;
  Eigen::Matrix<double, 3, 4> j;
  j.col(0) << (-cp * st * sf + sp * cf) * u, (-sp * st * sf - cp * cf) * u, -ct * sf * u;
  j.col(1) << cp * ct * cf * u, sp * ct * cf * u, -st * cf * u;
  j.col(2) << (-sp * st * cf + cp * sf) * u, (cp * st * cf + sp * sf) * u, 0.0;
  j.col(3) << (cp * st * cf + sp * sf) / nominal_mass, (sp * st * cf - cp * sf) / nominal_mass,
      ct * cf / nominal_mass;
  return j;
}

double AllocationCost::evaluate(const Eigen::Vector4d& z, Eigen::Vector4d* gradient,
                                Eigen::Matrix4d* hessian, Eigen::Matrix4d* gauss_newton,
                                Eigen::Vector3d* output) const {
  double sf, cf, st, ct, sp, cp;
  fast_sincos(z(0), sf, cf);
  fast_sincos(z(1), st, ct);
  if (z(2) == known_yaw) {
    sp = known_yaw_sin;
    cp = known_yaw_cos;
  } else {
    fast_sincos(z(2), sp, cp);
  }
  return evaluate(z, {sf, cf, st, ct, sp, cp}, gradient, hessian, gauss_newton, output);
}

double AllocationCost::evaluate(const Eigen::Vector4d& z, const AngleTrig& trig, Eigen::Vector4d* gradient,
                                Eigen::Matrix4d* hessian, Eigen::Matrix4d* gauss_newton,
                                Eigen::Vector3d* output) const {
  const double sf = trig.sf, cf = trig.cf, st = trig.st, ct = trig.ct, sp = trig.sp, cp = trig.cp;
  const double inv_m = 1.0 / nominal_mass;
  const double u = z(3) * inv_m;
  // Thrust direction n = body_z() and the products that recur below.
  const double stcf = st * cf, stsf = st * sf, ctcf = ct * cf, ctsf = ct * sf;
  const Eigen::Vector3d n(cp * stcf + sp * sf, sp * stcf - cp * sf, ctcf);
  const Eigen::Vector3d r(mu.x() - u * n.x(), mu.y() - u * n.y(), mu.z() - (u * n.z() - gravity));
  const double dpsi = z(2) - yaw_reference;
  const double value = 0.5 * r.squaredNorm() + yaw_weight * dpsi * dpsi;
  if (output) *output = u * n - Eigen::Vector3d(0.0, 0.0, gravity);
  if (!gradient && !hessian && !gauss_newton) return value;

  // First derivatives of n (B = u n - g e_z): dB/d(angle) = u n_a, dB/dU1 = n / m.
  const Eigen::Vector3d n_f(-cp * stsf + sp * cf, -sp * stsf - cp * cf, -ctsf);
  const Eigen::Vector3d n_t(cp * ctcf, sp * ctcf, -st * cf);
  const Eigen::Vector3d n_p(-sp * stcf + cp * sf, cp * stcf + sp * sf, 0.0);
  const double rn_f = r.dot(n_f), rn_t = r.dot(n_t), rn_p = r.dot(n_p), rn = r.dot(n);
  if (gradient) {
    // dJ/dz_i = -r . dB/dz_i (+ 2 w dpsi for psi).
    *gradient << -u * rn_f, -u * rn_t, -u * rn_p + 2.0 * yaw_weight * dpsi, -inv_m * rn;
  }
  if (hessian || gauss_newton) {
    // Gauss-Newton part dB_i . dB_j (+ 2 w for psi, psi): u^2 n_a . n_c between angles,
    // |n|^2 / m^2 = 1 / m^2 for U1, and u n_a . n / m = 0 across (n is a unit vector).
    const double u2 = u * u;
    Eigen::Matrix4d gn;
    gn(0, 0) = u2 * n_f.squaredNorm();
    gn(1, 1) = u2 * n_t.squaredNorm();
    gn(2, 2) = u2 * n_p.squaredNorm() + 2.0 * yaw_weight;
    gn(3, 3) = inv_m * inv_m;
    gn(0, 1) = gn(1, 0) = u2 * n_f.dot(n_t);
    gn(0, 2) = gn(2, 0) = u2 * n_f.dot(n_p);
    gn(1, 2) = gn(2, 1) = u2 * n_t.dot(n_p);
    gn(0, 3) = gn(3, 0) = gn(1, 3) = gn(3, 1) = gn(2, 3) = gn(3, 2) = 0.0;
    if (gauss_newton) *gauss_newton = gn;
    if (hessian) {
      // Exact Hessian: d2J/dz_i dz_j = dB_i . dB_j - r . d2B/dz_i dz_j. Second derivatives of n:
      //   n_ff = -n, n_tt = [-c_psi s_t c_f, -s_psi s_t c_f, -c_t c_f], n_pp = [-n_x, -n_y, 0],
      //   n_ft = [-c_psi c_t s_f, -s_psi c_t s_f, s_t s_f],
      //   n_fp = [s_psi s_t s_f + c_psi c_f, -c_psi s_t s_f + s_psi c_f, 0],
      //   n_tp = [-s_psi c_t c_f, c_psi c_t c_f, 0];
      // d2B/da dc = u n_ac, d2B/da dU1 = n_a / m, d2B/dU1^2 = 0.
      const double r_ff = -rn;
      const double r_tt = -(r.x() * cp * stcf + r.y() * sp * stcf + r.z() * ctcf);
      const double r_pp = -(r.x() * n.x() + r.y() * n.y());
      const double r_ft = -r.x() * cp * ctsf - r.y() * sp * ctsf + r.z() * stsf;
      const double r_fp = r.x() * (sp * stsf + cp * cf) + r.y() * (-cp * stsf + sp * cf);
      const double r_tp = -r.x() * sp * ctcf + r.y() * cp * ctcf;
      Eigen::Matrix4d& h = *hessian;
      h = gn;
      h(0, 0) -= u * r_ff;
      h(1, 1) -= u * r_tt;
      h(2, 2) -= u * r_pp;
      h(0, 1) = h(1, 0) = gn(0, 1) - u * r_ft;
      h(0, 2) = h(2, 0) = gn(0, 2) - u * r_fp;
      h(1, 2) = h(2, 1) = gn(1, 2) - u * r_tp;
      h(0, 3) = h(3, 0) = -inv_m * rn_f;
      h(1, 3) = h(3, 1) = -inv_m * rn_t;
      h(2, 3) = h(3, 2) = -inv_m * rn_p;
    }
  }
  return value;
}

// ---- AttitudeAllocator ----

AttitudeAllocator::AttitudeAllocator(const AttitudeAllocatorParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate();
  require_positive("AttitudeAllocator", "dt", dt);
  step_limit_ = params_.rate_limit * dt_;
  z_prev_ = hover_solution();
  if (params_.method == AllocationMethod::slsqp) slsqp_ = detail::make_slsqp_workspace(params_);
}

AttitudeAllocator::~AttitudeAllocator() = default;
AttitudeAllocator::AttitudeAllocator(AttitudeAllocator&&) noexcept = default;
AttitudeAllocator& AttitudeAllocator::operator=(AttitudeAllocator&&) noexcept = default;

AttitudeAllocator::AttitudeAllocator(const AttitudeAllocator& other)
    : params_(other.params_),
      dt_(other.dt_),
      step_limit_(other.step_limit_),
      z_prev_(other.z_prev_),
      fallback_count_(other.fallback_count_),
      solve_count_(other.solve_count_) {
  if (other.slsqp_) slsqp_ = detail::make_slsqp_workspace(params_);
}

AttitudeAllocator& AttitudeAllocator::operator=(const AttitudeAllocator& other) {
  if (this != &other) {
    AttitudeAllocator copy(other);
    *this = std::move(copy);
  }
  return *this;
}

Eigen::Vector4d AttitudeAllocator::hover_solution() const {
  Eigen::Vector4d z(0.0, 0.0, 0.0, params_.nominal_mass * params_.gravity);
  return z.cwiseMax(params_.lower).cwiseMin(params_.upper);
}

Eigen::Vector4d AttitudeAllocator::box_lower() const {
  return params_.lower.cwiseMax(z_prev_ - step_limit_);
}

Eigen::Vector4d AttitudeAllocator::box_upper() const {
  return params_.upper.cwiseMin(z_prev_ + step_limit_);
}

void AttitudeAllocator::reset(const Eigen::Vector4d& z0) {
  constexpr const char* kOwner = "AttitudeAllocator.reset";
  for (int i = 0; i < 4; ++i) {
    const std::string field = std::string("z0[") + std::to_string(i) + "]";
    require_finite(kOwner, field, z0(i));
    if (z0(i) < params_.lower(i) || z0(i) > params_.upper(i)) {
      throw_invalid_field(kOwner, field, z0(i),
                          "lie within [lower, upper] = [" + format_value(params_.lower(i)) + ", " +
                              format_value(params_.upper(i)) + "] (" + kNames[i] + ")");
    }
  }
  z_prev_ = z0;
}

AllocationCost AttitudeAllocator::make_cost(const Eigen::Vector3d& mu, double yaw_reference) const {
  AllocationCost c;
  c.mu = mu;
  // Nearest representative of the reference to the previous yaw (NaN stays NaN).
  c.yaw_reference = z_prev_(2) + wrap_angle(yaw_reference - z_prev_(2));
  if (std::isfinite(c.yaw_reference)) {
    if (c.yaw_reference != cached_yaw_) {
      fast_sincos(c.yaw_reference, cached_yaw_sin_, cached_yaw_cos_);
      cached_yaw_ = c.yaw_reference;
    }
    c.known_yaw = cached_yaw_;
    c.known_yaw_sin = cached_yaw_sin_;
    c.known_yaw_cos = cached_yaw_cos_;
  }
  c.yaw_weight = params_.yaw_weight;
  c.nominal_mass = params_.nominal_mass;
  c.gravity = params_.gravity;
  return c;
}

void AttitudeAllocator::finish(AllocationResult& r, const AllocationCost* cost, const Eigen::Vector4d& lo,
                               const Eigen::Vector4d& hi) const {
  if (cost) r.cost = cost->evaluate(r.z, nullptr, nullptr, nullptr, &r.mu_applied);
  r.bound_active = false;
  for (int i = 0; i < 4; ++i) {
    const double tol = 1e-9 * (1.0 + std::abs(r.z(i)));
    r.bound_active = r.bound_active || r.z(i) <= lo(i) + tol || r.z(i) >= hi(i) - tol;
  }
}

AllocationResult AttitudeAllocator::bounded_analytical(const AllocationCost& cost, const Eigen::Vector4d& lo,
                                                       const Eigen::Vector4d& hi) const {
  const AttitudeAllocatorParams& p = params_;
  const Eigen::Vector3d& mu = cost.mu;
  AllocationResult r;
  double psi = clip(cost.yaw_reference, lo(2), hi(2));
  if (!std::isfinite(psi)) psi = z_prev_(2);
  double sp, cp;
  if (psi == cost.known_yaw) {
    sp = cost.known_yaw_sin;
    cp = cost.known_yaw_cos;
  } else {
    fast_sincos(psi, sp, cp);
  }
  // eq 6.12-6.14 with the floor and clamps of PositionController::allocate.
  const double mu_z_g = mu.z() + p.gravity;
  const double c = mu_z_g < p.min_vertical_acceleration ? p.min_vertical_acceleration : mu_z_g;
  const double n = std::sqrt(mu.x() * mu.x() + mu.y() * mu.y() + c * c);
  // The angles come from their sines, so J and B(z) below need no trigonometry of their
  // own: sin phi0, cos phi0 (needed for theta0 anyway), sin theta0, and cos theta0 =
  // sqrt(1 - sin^2) (|theta0| <= pi/2). The angles themselves are computed as always.
  const double sin_phi0 = clip((sp * mu.x() - cp * mu.y()) / n, -1.0, 1.0);
  const double phi0 = std::asin(sin_phi0);
  const double cos_phi0 = std::cos(phi0);
  const double sin_theta0 = clip((cp * mu.x() + sp * mu.y()) / (n * cos_phi0), -1.0, 1.0);
  const double theta0 = std::asin(sin_theta0);
  const double cos_theta0 = std::sqrt(1.0 - sin_theta0 * sin_theta0);
  const double phi = clip(phi0, lo(0), hi(0));
  const double theta = clip(theta0, lo(1), hi(1));
  const bool angles_clipped = phi != phi0 || theta != theta0;
  double thrust = p.nominal_mass * n;
  if (angles_clipped) {
    // Vertical priority: keep c, give up horizontal acceleration.
    thrust = p.nominal_mass * c / (std::cos(theta) * std::cos(phi));
  }
  thrust = clip(thrust, lo(3), hi(3));
  r.z << phi, theta, psi, thrust;
  // NaN-safe: what the closed form could not compute holds its previous value.
  bool all_finite = true;
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(r.z(i))) {
      r.z(i) = z_prev_(i);
      all_finite = false;
    }
  }
  r.iterations = 0;
  r.converged = true;
  r.solver_code = 0;
  if (!angles_clipped && all_finite) {
    // J and B(z) with the sines and cosines above (the usual case: no angle bound acts).
    r.cost = cost.evaluate(r.z, {sin_phi0, cos_phi0, sin_theta0, cos_theta0, sp, cp}, nullptr, nullptr,
                           nullptr, &r.mu_applied);
    finish(r, nullptr, lo, hi);
  } else {
    finish(r, &cost, lo, hi);
  }
  return r;
}

AllocationResult AttitudeAllocator::analytical(const Eigen::Vector3d& mu, double yaw_reference) const {
  const AllocationCost cost = make_cost(mu, yaw_reference);
  AllocationResult r = bounded_analytical(cost, box_lower(), box_upper());
  if (!(mu.allFinite() && std::isfinite(yaw_reference))) {
    r.converged = false;
    r.fell_back = true;
    r.solver_code = AllocationResult::kNonFiniteInput;
  }
  return r;
}

AttitudeAllocator::Start AttitudeAllocator::start_point(const AllocationCost& cost, const Eigen::Vector4d& lo,
                                                        const Eigen::Vector4d& hi) const {
  // z_prev lies in [lo, hi] by construction of the box; the projection only guards rounding.
  Start previous{z_prev_.cwiseMax(lo).cwiseMin(hi), std::numeric_limits<double>::quiet_NaN(),
                 Eigen::Vector3d::Zero()};
  if (params_.warm_start == AllocationStart::previous) return previous;
  const AllocationResult closed_form = bounded_analytical(cost, lo, hi);  // inside [lo, hi]
  const Start candidate{closed_form.z, closed_form.cost, closed_form.mu_applied};
  // An exact fit cannot be improved on (J >= 0): no need to look at z_prev.
  if (closed_form.cost <= params_.exact_fit_cost()) return candidate;
  previous.cost = cost.evaluate(previous.z, nullptr, nullptr, nullptr, &previous.mu_applied);
  // Ties keep z_prev (a NaN cost compares false and keeps it too).
  return closed_form.cost < previous.cost ? candidate : previous;
}

AllocationResult AttitudeAllocator::allocate(const Eigen::Vector3d& mu, double yaw_reference) {
  ++solve_count_;
  const Eigen::Vector4d lo = box_lower(), hi = box_upper();
  const AllocationCost cost = make_cost(mu, yaw_reference);
  const bool finite_input = mu.allFinite() && std::isfinite(yaw_reference);
  AllocationResult r;
  switch (params_.method) {
    case AllocationMethod::analytical:
      r = bounded_analytical(cost, lo, hi);
      break;
    case AllocationMethod::slsqp:
      // Non-finite input goes through NLopt on purpose: its failure path handles it.
      r = solve_slsqp(cost, finite_input ? start_point(cost, lo, hi).z : z_prev_, lo, hi);
      break;
    case AllocationMethod::fast:
      if (finite_input) r = solve_fast(cost, start_point(cost, lo, hi), lo, hi);
      if (!finite_input || !r.z.allFinite() || r.solver_code == AllocationResult::kNonFiniteResult) {
        const int code = finite_input ? AllocationResult::kNonFiniteResult : AllocationResult::kNonFiniteInput;
        const int iterations = finite_input ? r.iterations : 0;
        r = bounded_analytical(cost, lo, hi);
        r.fell_back = true;
        r.converged = false;
        r.solver_code = code;
        r.iterations = iterations;
      }
      break;
  }
  if (!finite_input && !r.fell_back) {
    r.fell_back = true;
    r.converged = false;
    r.solver_code = AllocationResult::kNonFiniteInput;
  }
  if (r.fell_back) ++fallback_count_;
  z_prev_ = r.z;
  return r;
}

}  // namespace quadrobust
