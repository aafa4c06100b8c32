#pragma once
// Dryden turbulence after MIL-F-8785C, low-altitude model (10 ft <= h <= 1000 ft).
//
// Intensities and scale lengths (the standard is written in feet; h_ft = h / 0.3048):
//   sigma_w = 0.1 W20,            sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h_ft)^0.4
//   L_w = h,                      L_u = L_v = h / (0.177 + 0.000823 h_ft)^1.2
// where W20 is the mean wind speed 20 ft above ground. Outside 10..1000 ft the
// low-altitude formulas do not hold, so validate() rejects such altitudes (no clamping).
//
// Spectra, one-sided over omega [rad/s] in [0, inf), each integrating to sigma^2:
//   Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
//   Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2
//   Phi_w(w)   as Phi_v with L_w, sigma_w.
// Forming filters, driven by white noise of unit one-sided spectral density
// (autocorrelation pi delta(tau)), so that Phi = |H(j w)|^2:
//   H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u/V) s)
//   H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v/V) s) / (1 + (L_v/V) s)^2
//
// Advection speed V (frozen turbulence, Taylor's hypothesis). The spectra describe
// an aircraft flying at V through a frozen gust field, so time scales are L/V. A
// hovering quadrotor has airspeed ~0, where L/V blows up; the gust field is then
// carried past the vehicle by the mean wind instead. We therefore use
//   V = max(mean_wind_speed, airspeed, min_advection_speed)
// with min_advection_speed (default 1 m/s) a documented floor for calm air. This is
// our modelling choice (the thesis gives no V); it never changes silently: the
// value in use is returned by advection_speed().
//
// Discretisation is exact: each filter is a state-space system x' = A x + G n,
// sampled as x_{k+1} = Ad x_k + w_k with Ad = exp(A dt) and
// w_k ~ N(0, Qd), Qd = int_0^dt exp(A s) G G' exp(A' s) ds, evaluated in closed form
// (the v/w filters have a double pole, so exp(A s) = e^{-s/T} (I + s N) with N
// nilpotent, and Qd reduces to incomplete-gamma moments computed without
// cancellation). The samples are therefore those of the continuous process at
// t = k dt, with stationary std exactly sigma for any dt. The filter starts in its
// stationary distribution, so there is no warm-up transient.

#include <Eigen/Core>
#include <cstdint>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/common/gaussian_source.hpp"

namespace quadrobust {


/// Intensity, altitude and speeds of the MIL-F-8785C low-altitude Dryden model.
struct DrydenParams {
  static constexpr double kKnot = 0.514444;       ///< [m/s] per knot
  static constexpr double kFoot = 0.3048;         ///< [m] per foot
  static constexpr double kMinAltitude = 3.048;   ///< [m] (10 ft), lower validity limit
  static constexpr double kMaxAltitude = 304.8;   ///< [m] (1000 ft), upper validity limit
  /// [m/s] speed of sound (ISA, sea level). Every air speed of the model (W20, airspeed,
  /// the advection floor, the mean wind) must stay below it: beyond Mach 1 the air is not
  /// incompressible, so neither the Dryden spectra nor the linear drag of
  /// QuadrotorParams describe it.
  static constexpr double kSpeedOfSound = 340.29;

  double altitude = 10.0;                   ///< h [m] above ground, within [3.048, 304.8]
  double wind_speed_at_20ft = 15.0 * kKnot; ///< W20 [m/s], in [0, kSpeedOfSound); sets the intensity (15 kn = light)
  double airspeed = 0.0;                    ///< [m/s], in [0, kSpeedOfSound): vehicle speed relative to the mean air
  double min_advection_speed = 1.0;         ///< [m/s], in (0, kSpeedOfSound): floor of the advection speed V

  /// Throws std::invalid_argument naming the first field that is out of range.
  void validate() const;

  /// Presets of MIL-F-8785C: W20 = 15, 30, 45 knots (light, moderate, severe).
  static DrydenParams light(double altitude = 10.0);
  static DrydenParams moderate(double altitude = 10.0);
  static DrydenParams severe(double altitude = 10.0);

  /// [sigma_u, sigma_v, sigma_w] [m/s].
  Eigen::Vector3d sigma() const;
  /// [L_u, L_v, L_w] [m].
  Eigen::Vector3d scale_lengths() const;
  /// V = max(mean_wind_speed, airspeed, min_advection_speed) [m/s]; mean_wind_speed >= 0.
  double advection_speed(double mean_wind_speed) const;
};

/// The forming filters of u, v, w as one 5-state system (state order: u; v1, v2;
/// w1, w2), driven by 3 channels of unit-intensity white noise, in coordinates
/// scaled so that the stationary covariance is the identity.
struct DrydenStateSpace {
  using Matrix5d = Eigen::Matrix<double, 5, 5>;
  Matrix5d a = Matrix5d::Zero();                                       ///< continuous A [1/s]
  Eigen::Matrix<double, 5, 3> g = Eigen::Matrix<double, 5, 3>::Zero(); ///< noise input, E[n n'] = I delta
  Eigen::Matrix<double, 3, 5> c = Eigen::Matrix<double, 3, 5>::Zero(); ///< [u, v, w] = c x [m/s]
  Matrix5d ad = Matrix5d::Zero();                                      ///< exp(a dt)
  Matrix5d qd = Matrix5d::Zero();         ///< int_0^dt exp(a s) g g' exp(a' s) ds
  Matrix5d stationary_covariance = Matrix5d::Zero();  ///< P with a P + P a' + g g' = 0 (= I)
};

/// Seeded Dryden gust generator at a fixed sample time dt.
class DrydenTurbulence {
 public:
  /// Stream id of the GaussianSource, so the gusts do not reuse another
  /// component's numbers under the same scenario seed.
  static constexpr std::uint64_t kStream = 0xD27DE7ULL;

  /// mean_wind_speed [m/s] >= 0 enters the advection speed; dt [s] > 0.
  DrydenTurbulence(const DrydenParams& params, double mean_wind_speed, double dt,
                   std::uint64_t seed = 0);

  /// The gust [u, v, w] [m/s] in the wind frame (u along the mean wind, w up) at the
  /// current sample, then advances one dt. Allocates nothing.
  Eigen::Vector3d step();
  /// n successive step() values as an (n, 3) matrix.
  RowMatrix<3> generate(Eigen::Index n);
  /// Restarts as if freshly constructed with `seed` (new stationary initial state).
  void reset(std::uint64_t seed);

  /// Analytic one-sided spectra [Phi_u, Phi_v, Phi_w] [(m/s)^2 / (rad/s)] at omega >= 0 [rad/s].
  RowMatrix<3> psd(const Eigen::Ref<const Eigen::VectorXd>& omega) const;

  const DrydenParams& params() const { return params_; }
  double mean_wind_speed() const { return mean_wind_speed_; }
  const Eigen::Vector3d& sigma() const { return sigma_; }                  ///< [m/s]
  const Eigen::Vector3d& scale_lengths() const { return scale_lengths_; }  ///< [m]
  double advection_speed() const { return advection_speed_; }              ///< V [m/s]
  double dt() const { return dt_; }                                        ///< [s]
  /// The realisation and its exact discretisation (for checks and analysis).
  const DrydenStateSpace& state_space() const { return model_; }

 private:
  using Vector5d = Eigen::Matrix<double, 5, 1>;
  void draw_stationary_state();

  DrydenParams params_;
  double mean_wind_speed_;
  double dt_;
  Eigen::Vector3d sigma_;
  Eigen::Vector3d scale_lengths_;
  double advection_speed_;
  DrydenStateSpace model_;
  DrydenStateSpace::Matrix5d noise_factor_;  ///< F with F F' = qd, computed once
  /// ad, F and c have the three axes' blocks (states {0}, {1, 2}, {3, 4}) and nothing
  /// else: step() then multiplies only the non-zero entries (see step()).
  bool block_diagonal_ = false;
  Vector5d x_ = Vector5d::Zero();
  GaussianSource rng_;
};

}  // namespace quadrobust
