#include "quadrobust/environment/dryden_turbulence.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// 0.177 + 0.000823 h_ft: the altitude factor of the low-altitude model.
double altitude_factor(double altitude_m) {
  return 0.177 + 0.000823 * (altitude_m / DrydenParams::kFoot);
}

/// Regularised lower incomplete gamma P(k + 1, x) = 1 - e^{-x} sum_{j<=k} x^j / j!
/// for integer k >= 0 and x >= 0. For x < 1 the closed form cancels, so the tail
/// series e^{-x} sum_{j>k} x^j / j! is summed instead (all terms positive).
double lower_gamma_ratio(int k, double x) {
  if (x < 1.0) {
    double term = 1.0;
    for (int j = 1; j <= k + 1; ++j) term *= x / j;  // x^{k+1} / (k+1)!
    double sum = 0.0;
    for (int j = k + 2; j < k + 64; ++j) {
      sum += term;
      term *= x / j;
      if (term <= 1e-18 * sum) break;
    }
    return std::exp(-x) * sum;
  }
  double partial = 0.0;
  double term = 1.0;
  for (int j = 0; j <= k; ++j) {
    partial += term;
    term *= x / (j + 1);
  }
  return 1.0 - std::exp(-x) * partial;
}

/// I_k = int_0^dt s^k e^{-2 s / T} ds = k! (T/2)^{k+1} P(k + 1, 2 dt / T).
double exp_moment(int k, double time_constant, double dt) {
  const double half_t = 0.5 * time_constant;
  double scale = half_t;
  for (int j = 1; j <= k; ++j) scale *= j * half_t;
  return scale * lower_gamma_ratio(k, dt / half_t);
}

using Matrix5d = DrydenStateSpace::Matrix5d;

/// First-order filter H_u = K / (1 + T s) at state `i`, driven by noise channel `ch`,
/// with output row `out`: x' = -x/T + sqrt(pi) n, u = (K/T) x.
void first_order_block(DrydenStateSpace& m, int i, int ch, int out, double sigma,
                       double time_constant, double dt) {
  const double t = time_constant;
  const double gain = sigma * std::sqrt(2.0 * t / kPi);
  m.a(i, i) = -1.0 / t;
  m.g(i, ch) = std::sqrt(kPi);
  m.c(out, i) = gain / t;
  m.ad(i, i) = std::exp(-dt / t);
  m.qd(i, i) = kPi * exp_moment(0, t, dt);
  m.stationary_covariance(i, i) = kPi * 0.5 * t;
}

/// Second-order filter H = K (1 + sqrt(3) T s) / (1 + T s)^2 at states i, i+1 in
/// controllable canonical form: A = [0 1; -1/T^2 -2/T], G = [0; sqrt(pi)],
/// C = [K/T^2, sqrt(3) K/T]. A has the double eigenvalue -1/T, N = A + I/T is
/// nilpotent, so exp(A s) = e^{-s/T} (I + s N) and exp(A s) G = sqrt(pi) e^{-s/T} [s; 1 - s/T].
void second_order_block(DrydenStateSpace& m, int i, int ch, int out, double sigma,
                        double time_constant, double dt) {
  const double t = time_constant;
  const double gain = sigma * std::sqrt(t / kPi);
  m.a(i, i + 1) = 1.0;
  m.a(i + 1, i) = -1.0 / (t * t);
  m.a(i + 1, i + 1) = -2.0 / t;
  m.g(i + 1, ch) = std::sqrt(kPi);
  m.c(out, i) = gain / (t * t);
  m.c(out, i + 1) = std::sqrt(3.0) * gain / t;

  const double decay = std::exp(-dt / t);
  m.ad(i, i) = decay * (1.0 + dt / t);
  m.ad(i, i + 1) = decay * dt;
  m.ad(i + 1, i) = -decay * dt / (t * t);
  m.ad(i + 1, i + 1) = decay * (1.0 - dt / t);

  const double i0 = exp_moment(0, t, dt);
  const double i1 = exp_moment(1, t, dt);
  const double i2 = exp_moment(2, t, dt);
  m.qd(i, i) = kPi * i2;
  m.qd(i, i + 1) = m.qd(i + 1, i) = kPi * (i1 - i2 / t);
  m.qd(i + 1, i + 1) = kPi * (i0 - 2.0 * i1 / t + i2 / (t * t));

  // dt -> infinity: I_k -> k! (T/2)^{k+1}, so P = pi diag(T^3/4, T/4).
  m.stationary_covariance(i, i) = kPi * t * t * t / 4.0;
  m.stationary_covariance(i + 1, i + 1) = kPi * t / 4.0;
}

/// A factor F with F F' = q: Cholesky, or (should rounding ever make q look
/// indefinite) the symmetric square root with negative eigenvalues set to zero.
Matrix5d covariance_factor(const Matrix5d& q) {
  Eigen::LLT<Matrix5d> llt(q);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  Eigen::SelfAdjointEigenSolver<Matrix5d> eig(q);
  const Eigen::Matrix<double, 5, 1> root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eig.eigenvectors() * root.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

void DrydenParams::validate() const {
  constexpr const char* kOwner = "DrydenParams";
  if (!std::isfinite(altitude) || altitude < kMinAltitude || altitude > kMaxAltitude) {
    throw_invalid_field(kOwner, "altitude", altitude,
                        "be within [3.048, 304.8] m (10..1000 ft, the validity range of the "
                        "MIL-F-8785C low-altitude model)");
  }
  require_nonnegative(kOwner, "wind_speed_at_20ft", wind_speed_at_20ft);
  require_nonnegative(kOwner, "airspeed", airspeed);
  require_positive(kOwner, "min_advection_speed", min_advection_speed);
  const std::pair<const char*, double> speeds[] = {{"wind_speed_at_20ft", wind_speed_at_20ft},
                                                   {"airspeed", airspeed},
                                                   {"min_advection_speed", min_advection_speed}};
  for (const auto& [name, speed] : speeds) {
    if (!(speed < kSpeedOfSound)) {
      throw_invalid_field(kOwner, name, speed,
                          "be < the speed of sound (340.29 m/s): beyond Mach 1 the air is "
                          "compressible and the Dryden model does not apply");
    }
  }
}

DrydenParams DrydenParams::light(double altitude) {
  DrydenParams p;
  p.altitude = altitude;
  p.wind_speed_at_20ft = 15.0 * kKnot;
  p.validate();
  return p;
}

DrydenParams DrydenParams::moderate(double altitude) {
  DrydenParams p = light(altitude);
  p.wind_speed_at_20ft = 30.0 * kKnot;
  return p;
}

DrydenParams DrydenParams::severe(double altitude) {
  DrydenParams p = light(altitude);
  p.wind_speed_at_20ft = 45.0 * kKnot;
  return p;
}

Eigen::Vector3d DrydenParams::sigma() const {
  validate();
  const double sigma_w = 0.1 * wind_speed_at_20ft;
  const double sigma_uv = sigma_w / std::pow(altitude_factor(altitude), 0.4);
  return {sigma_uv, sigma_uv, sigma_w};
}

Eigen::Vector3d DrydenParams::scale_lengths() const {
  validate();
  // In feet L_u = h_ft / f^1.2; the factor is dimensionless, so the same holds in metres.
  const double l_uv = altitude / std::pow(altitude_factor(altitude), 1.2);
  return {l_uv, l_uv, altitude};
}

double DrydenParams::advection_speed(double mean_wind_speed) const {
  require_nonnegative("DrydenParams", "mean_wind_speed", mean_wind_speed);
  validate();
  return std::max({mean_wind_speed, airspeed, min_advection_speed});
}

DrydenTurbulence::DrydenTurbulence(const DrydenParams& params, double mean_wind_speed, double dt,
                                   std::uint64_t seed)
    : params_(params), mean_wind_speed_(mean_wind_speed), dt_(dt) {
  params_.validate();
  require_nonnegative("DrydenTurbulence", "mean_wind_speed", mean_wind_speed);
  require_positive("DrydenTurbulence", "dt", dt);
  sigma_ = params_.sigma();
  scale_lengths_ = params_.scale_lengths();
  advection_speed_ = params_.advection_speed(mean_wind_speed);

  DrydenStateSpace m;
  const Eigen::Vector3d t = scale_lengths_ / advection_speed_;
  first_order_block(m, 0, 0, 0, sigma_(0), t(0), dt);
  second_order_block(m, 1, 1, 1, sigma_(1), t(1), dt);
  second_order_block(m, 3, 2, 2, sigma_(2), t(2), dt);

  // Rescale the states x = S z with S = sqrt(P) (P is diagonal), so that the
  // stationary covariance becomes I: better scaled for any T, and the stationary
  // start is a vector of standard normals.
  const Eigen::Matrix<double, 5, 1> s = m.stationary_covariance.diagonal().cwiseSqrt();
  const Eigen::Matrix<double, 5, 1> s_inv = s.cwiseInverse();
  model_.a = s_inv.asDiagonal() * m.a * s.asDiagonal();
  model_.g = s_inv.asDiagonal() * m.g;
  model_.c = m.c * s.asDiagonal();
  model_.ad = s_inv.asDiagonal() * m.ad * s.asDiagonal();
  model_.qd = s_inv.asDiagonal() * m.qd * s_inv.asDiagonal();
  model_.stationary_covariance = Matrix5d::Identity();
  noise_factor_ = covariance_factor(model_.qd);
  // The factor is block-diagonal lower-triangular when the Cholesky succeeds; the
  // eigen-decomposition fallback can mix blocks whose eigenvalues coincide.
  const auto axis_of_state = [](int i) { return i == 0 ? 0 : (i <= 2 ? 1 : 2); };
  block_diagonal_ = true;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const bool same_axis = axis_of_state(i) == axis_of_state(j);
      if (!same_axis && (model_.ad(i, j) != 0.0 || noise_factor_(i, j) != 0.0)) block_diagonal_ = false;
      if (j > i && noise_factor_(i, j) != 0.0) block_diagonal_ = false;
      if (i < 3 && axis_of_state(j) != i && model_.c(i, j) != 0.0) block_diagonal_ = false;
    }
  }

  reset(seed);
}

void DrydenTurbulence::draw_stationary_state() {
  for (int i = 0; i < 5; ++i) x_(i) = rng_.standard_normal();
}

void DrydenTurbulence::reset(std::uint64_t seed) {
  rng_.reseed(seed, kStream);
  draw_stationary_state();
}

Eigen::Vector3d DrydenTurbulence::step() {
  Vector5d noise;
  for (int i = 0; i < 5; ++i) noise(i) = rng_.standard_normal();
  if (!block_diagonal_) {
    const Eigen::Vector3d gust = model_.c * x_;
    x_ = model_.ad * x_ + noise_factor_ * noise;
    return gust;
  }
  // The same products with the structural zeros left out: 19 multiplies instead of 65.
  // Every row has at most two non-zero terms, and a sum of two terms does not depend on
  // the order, so this is bit-identical to the dense products.
  const DrydenStateSpace::Matrix5d& a = model_.ad;
  const DrydenStateSpace::Matrix5d& f = noise_factor_;
  const Eigen::Matrix<double, 3, 5>& c = model_.c;
  const Eigen::Vector3d gust(c(0, 0) * x_(0), c(1, 1) * x_(1) + c(1, 2) * x_(2),
                             c(2, 3) * x_(3) + c(2, 4) * x_(4));
  const Vector5d x = x_;
  x_(0) = a(0, 0) * x(0) + f(0, 0) * noise(0);
  x_(1) = (a(1, 1) * x(1) + a(1, 2) * x(2)) + f(1, 1) * noise(1);
  x_(2) = (a(2, 1) * x(1) + a(2, 2) * x(2)) + (f(2, 1) * noise(1) + f(2, 2) * noise(2));
  x_(3) = (a(3, 3) * x(3) + a(3, 4) * x(4)) + f(3, 3) * noise(3);
  x_(4) = (a(4, 3) * x(3) + a(4, 4) * x(4)) + (f(4, 3) * noise(3) + f(4, 4) * noise(4));
  return gust;
}

RowMatrix<3> DrydenTurbulence::generate(Eigen::Index n) {
  if (n < 0) {
    throw_invalid_field("DrydenTurbulence.generate", "n", static_cast<double>(n), "be >= 0");
  }
  RowMatrix<3> out(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) out.row(k) = step().transpose();
  return out;
}

RowMatrix<3> DrydenTurbulence::psd(const Eigen::Ref<const Eigen::VectorXd>& omega) const {
  RowMatrix<3> out(omega.size(), 3);
  const double v = advection_speed_;
  for (Eigen::Index k = 0; k < omega.size(); ++k) {
    const double w = omega(k);
    if (!std::isfinite(w) || w < 0.0) {
      throw_invalid_field("DrydenTurbulence.psd", "omega[" + std::to_string(k) + "]", w,
                          "be finite and >= 0 (one-sided spectrum)");
    }
    for (int c = 0; c < 3; ++c) {
      const double l = scale_lengths_(c);
      const double var = sigma_(c) * sigma_(c);
      const double x2 = (l * w / v) * (l * w / v);
      out(k, c) = c == 0 ? var * (2.0 * l / (kPi * v)) / (1.0 + x2)
                         : var * (l / (kPi * v)) * (1.0 + 3.0 * x2) / ((1.0 + x2) * (1.0 + x2));
    }
  }
  return out;
}

}  // namespace quadrobust
