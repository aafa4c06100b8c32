#pragma once
// Integral nonsingular sliding-mode attitude controller of thesis section 7.2
// (eq 7.20-7.28), one channel per Euler angle (phi, theta, psi), composite with the
// velocity-based DOB estimate D_hat.
//
// Model (eq 7.20-7.22), nominal inertias I_n:
//   Theta'' = Gamma + U / I_n + D,
//   Gamma_phi   = (Iyy - Izz) / Ixx theta' psi'
//   Gamma_theta = (Izz - Ixx) / Iyy phi' psi'
//   Gamma_psi   = (Ixx - Iyy) / Izz phi' theta'
// evaluated with the measured Euler rates. Like the thesis, the Euler-angle
// accelerations are identified with the body angular accelerations of eq 3.27
// (a small-angle approximation: Euler rates = body rates when phi, theta are small);
// the difference, and the rotor gyroscopic term J_prop omega_p of eq 7.17-7.18 that
// Gamma leaves out, are part of what the DOB has to estimate.
//
// Per channel, with e = Theta_d - Theta (yaw error wrapped to (-pi, pi]) and
// e' = Theta_d' - Theta':
//   s = e' + alpha int e dt + upsilon |e|^eta sgn(e)                        (7.23)
//   U = I_n (Theta_d'' - Gamma + alpha e + eta upsilon |e|^(eta-1) e'
//            + K_D s + K sw(s) - D_hat)                                     (7.24-7.26)
// Misprint fixed: eq 7.23 writes e^eta with 1 < eta < 2, which is not real for
// e < 0; we use the odd, C1 function |e|^eta sgn(e), whose derivative
// eta |e|^(eta-1) e' is the term of eq 7.24 (there printed e^(eta-1)).
// sw(s) = sgn(s) of eq 7.28 (sgn(0) = +1) when boundary_layer = 0; otherwise the
// boundary layer sat(s / boundary_layer), which removes the chattering of sgn at
// the price of |s| <= boundary_layer instead of s = 0 (inside the layer the loop
// is s' = -(K_D + K / boundary_layer) s - D_tilde).
// The integral int e dt uses the trapezoid rule over the samples seen since the
// last reset (I_k = I_{k-1} + dt (e_{k-1} + e_k) / 2, I_0 = 0), so s_k uses the
// integral up to the current sample.
//
// Reaching (eq 7.29-7.37): with |D - D_hat| <= D_max < K and K_bar = K - D_max,
//   d|s|/dt <= -K_bar - K_D |s|   =>   t_c <= ln(1 + K_D |s(0)| / K_bar) / K_D.
// (Eq 7.36 prints sqrt(2 K_bar) V^(1/2); from |s| = sqrt(2 V) it is sqrt(2) K_bar
// V^(1/2); eq 7.37 is the correct consequence.) With a boundary layer phi the same
// argument gives the time to enter |s| <= phi:
//   t_phi <= ln((|s(0)| + K_bar / K_D) / (phi + K_bar / K_D)) / K_D.
// On s = 0 the error obeys z'' + upsilon |z'|^eta sgn(z') + alpha z = 0 with
// z = int e: a nonlinearly damped oscillator whose damping vanishes at small errors
// (eta > 1), so e -> 0 asymptotically, not exponentially.
//
// Sampled loop (validate_sampling(dt), checked by the constructor). With the law
// applied to the nominal double integrator and held over dt, the error obeys
//   e'' = -(K_D + K / phi + eta upsilon |e|^(eta-1)) e' - alpha e - (K_D + K / phi) alpha int e,
// (inside the boundary layer phi > 0; with phi = 0 the sgn term has no linear gain).
//  - Rate gain c = K_D + K / phi + eta upsilon |e|^(eta-1), taken at |e| = 1 rad: the
//    fast mode e'_{k+1} = (1 - c dt) e'_k of the held loop diverges for c dt >= 2
//    (measured on the linearised loop: spectral radius 1 + 3e-12 at c dt = 1.99, 1.01 at
//    2.01). A boundary layer of 1e-300 makes K / phi, and so c, astronomically large.
//  - alpha: linearised at e = 0 the sliding dynamics are the undamped pair +-j sqrt(alpha)
//    (header above); sampled at dt they grow per step by a factor (measured, upsilon term
//    off) 1 + 1.4e-7 at the defaults, 1.0009 at sqrt(alpha) dt = 0.1, 1.23 at 1, 2.4 at 3,
//    which only the |e|^eta damping (zero at e = 0) can hold. sqrt(alpha) dt < 1 is
//    required: beyond it the mode grows by more than 20 % per sample.
//
// Defaults (provisional; the lead chooses scenario gains in one place):
//   alpha = 100 1/s^2 (oscillation of the sliding dynamics at 10 rad/s, 5x the
//   position loop), upsilon = 25, eta = 1.2 (effective damping upsilon eta |e|^0.2
//   about 20 1/s at 10 deg error, 12 1/s at 0.6 deg), K_D = 30 1/s (reaching time
//   constant 33 ms), K = 5 rad/s^2 (must exceed the DOB's estimate error bound),
//   boundary_layer = 0.05 rad/s, nominal inertia = Table 8.1 [0.11, 0.11, 0.15].
//   In our double-integrator test a raw 10 deg step settles to 2 % in about 0.8 s
//   with about 28 % overshoot (the alpha int e term); a filtered step (reference
//   filter, wn = 50 rad/s) overshoots < 1 %.

#include <Eigen/Core>

#include "quadrobust/common/angles.hpp"  // wrap_angle

#include "quadrobust/control/reference_angle_filter.hpp"

namespace quadrobust {

struct SlidingModeParams {
  Eigen::Vector3d alpha{100.0, 100.0, 100.0};  ///< integral weight of s [1/s^2], > 0
  Eigen::Vector3d upsilon{25.0, 25.0, 25.0};   ///< Upsilon, weight of |e|^eta sgn e [rad^(1-eta)/s], > 0
  Eigen::Vector3d eta{1.2, 1.2, 1.2};          ///< exponent [-], each in (1, 2)
  Eigen::Vector3d k_d{30.0, 30.0, 30.0};       ///< K_D, linear reaching gain [1/s], > 0
  Eigen::Vector3d k_switch{5.0, 5.0, 5.0};     ///< K, switching gain [rad/s^2], > 0 (> DOB error bound)
  double boundary_layer = 0.05;                ///< phi [rad/s] >= 0; 0 = pure sgn (eq 7.28)
  Eigen::Vector3d nominal_inertia{0.11, 0.11, 0.15};  ///< [Ixx, Iyy, Izz]_n [kg m^2], > 0

  /// Throws std::invalid_argument naming the first field that is non-finite or out of range.
  void validate() const;
  /// validate() plus the sampled-loop rules of the header for the control period dt [s] > 0:
  /// (k_d + k_switch / boundary_layer + eta upsilon) dt < 2 and sqrt(alpha) dt < 1 per axis.
  void validate_sampling(double dt) const;
};

struct SlidingModeOutput {
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();            ///< [U2, U3, U4] [N m]
  Eigen::Vector3d sliding_variable = Eigen::Vector3d::Zero();  ///< s of eq 7.23 [rad/s]
  /// U / I_n: the Euler acceleration the law asks of the nominal model [rad/s^2].
  Eigen::Vector3d angular_acceleration_command = Eigen::Vector3d::Zero();
  Eigen::Vector3d error = Eigen::Vector3d::Zero();  ///< e = Theta_d - Theta, yaw wrapped [rad]
  Eigen::Vector3d gamma = Eigen::Vector3d::Zero();  ///< Gamma of eq 7.20-7.22 [rad/s^2] (for the VbDOB)
};

/// |e|^eta sgn(e): odd, and C1 at 0 for eta > 1.
double signed_power(double e, double eta);
/// Both at once with one pow (the controller's hot path): value = |e|^eta sgn(e),
/// derivative = eta |e|^(eta-1).
void signed_power_and_derivative(double e, double eta, double& value, double& derivative);
/// d/de of signed_power: eta |e|^(eta-1) (even, 0 at e = 0).
double signed_power_derivative(double e, double eta);
/// sgn(s) of eq 7.28 (sgn(0) = +1) when boundary_layer == 0, else sat(s / boundary_layer).
double switching_function(double s, double boundary_layer);
/// Gamma of eq 7.20-7.22 from Euler rates [rad/s] and inertias [kg m^2].
Eigen::Vector3d attitude_coupling(const Eigen::Vector3d& euler_rates, const Eigen::Vector3d& inertia);

class SlidingModeAttitudeController {
 public:
  /// dt [s] > 0: the control period (the integral's step).
  SlidingModeAttitudeController(const SlidingModeParams& params, double dt);

  /// One control step. euler, euler_rates: measured or estimated [rad], [rad/s];
  /// disturbance_estimate: D_hat [rad/s^2] per channel (zero without a DOB).
  /// Allocates nothing.
  SlidingModeOutput update(const AttitudeReference& reference, const Eigen::Vector3d& euler,
                           const Eigen::Vector3d& euler_rates,
                           const Eigen::Vector3d& disturbance_estimate);

  /// Anti-windup: tells the controller the torque the mixer actually realised for
  /// the last update(). On an axis where the realised torque fell short of the request
  /// (|requested - realised| > 1e-9 (1 + |requested|) N m) and the last integral
  /// increment pushed the request further the same way, that increment is undone
  /// (conditional integration), so the alpha int e term does not wind up while the
  /// rotors saturate.
  void apply_realised_torque(const Eigen::Vector3d& realised_torque);

  /// Clears the error integral.
  void reset();

  /// int e dt [rad s] per channel.
  const Eigen::Vector3d& integral() const { return integral_; }
  const SlidingModeParams& params() const { return params_; }
  double dt() const { return dt_; }

 private:
  SlidingModeParams params_;
  double dt_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d previous_error_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_increment_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_torque_ = Eigen::Vector3d::Zero();
  bool has_previous_ = false;
};

}  // namespace quadrobust
