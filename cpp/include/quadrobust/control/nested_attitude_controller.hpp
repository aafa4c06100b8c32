#pragma once
// Attitude control with acceleration feedback (AF): the nested angle / rate /
// angular-acceleration loops of thesis section 6.2.2 (eq 6.24-6.31), one channel per
// Euler angle (phi, theta, psi). Same inputs as the chapter 7 SlidingModeAttitudeController
// (an AttitudeReference and the estimated Euler angles and rates) plus the estimated Euler
// accelerations Lambda_hat (eq 6.22, from the cascaded Kalman filter of section 6.2.1),
// so the simulator can fly either.
//
// ---- The law (per channel; vectors below are element-wise) -------------------------
//   e          = Theta_r - Theta_hat (yaw wrapped to (-pi, pi]),  e' = Theta_r' - Theta_hat'   (6.24-6.25)
//   Theta_r'   = [Theta_ref'] + Kp e + Kd e' + Ki int e dt                                    (6.26-6.28)
//                limited to |Theta_r'| <= max_rate_reference
//   e_Omega    = Theta_r' - Theta_hat'                                                         (6.29)
//   Lambda_r   = (1 + k) (Kp_Omega e_Omega + Ki_Omega int e_Omega dt)                          (6.30)
//   e_Lambda   = Lambda_r - k (Lambda_hat - [Lambda_ref])                                      (6.31)
//   U          = Kp_Lambda e_Lambda + Ki_Lambda int e_Lambda dt + [I_n Lambda_ref]             (6.31)
// k = k_lambda >= 0 is the acceleration-feedback gain; k = 0 switches AF off (the
// "without AF" rows of Table 8.3) and leaves the same gains in place.
//
// Feedforward (our addition; the terms in [ ]): with feedforward = true the reference
// filter's rate Theta_ref' is added to the rate reference, the acceleration loop feeds
// back the acceleration *tracking error* Lambda_hat - Lambda_ref, and the torque gets the
// nominal-model feedforward I_n Lambda_ref. On the nominal model (I = I_n) the tracking
// error then obeys e = -d / D(s) (below) whatever the reference does: a smooth reference is
// followed exactly. With feedforward = false the law is eq 6.26-6.31 as printed: the
// reference rate enters only through Kd e' (eq 6.25), the reference acceleration not at
// all. Default true, because the simulator feeds the reference angle filter's exact rate
// and acceleration, and the chapter 7 law (eq 7.24) uses them too. The rate limit applies
// to the whole rate reference, feedforward included: a reference faster than
// max_rate_reference is not followed exactly (a 10 deg step through the 50 rad/s filter
// peaks at 3.2 rad/s). In the 1 kHz loop the held torque realises the reference
// acceleration half a sample late: a tracking error of about Theta_ref' dt / 2.
//
// ---- Closed loop on the nominal model (continuous time, exact measurements) --------
// Plant per axis: I Lambda = U + d, Lambda = Theta'', d a torque [N m] (an acceleration
// disturbance D of eq 3.27 is d = I D). With C(s) = Kp_Lambda + Ki_Lambda / s,
// R(s) = Kp_Omega + Ki_Omega / s, P(s) = Kp + Ki / s and Q(s) = (1 + Kd) s + P(s):
//
//   inner loop:  Lambda = C Lambda_r / (I + k C) + d / (I + k C)
//     - dynamic stiffness (torque per unit acceleration error) I + k C(s) instead of I:
//       AF raises it by the factor (I + k C) / I. With the integral in C this grows as
//       k Ki_Lambda / (I omega) at low frequency (a constant d is removed at the
//       acceleration level); at high frequency it tends to 1 + k Kp_Lambda / I.
//     - command gain from the rate loop's PI output to Lambda: (1 + k) C / (I + k C). It is
//       exactly 1 where C = I, tends to (1 + k) / k (near 1 for large k) where |k C| >> I,
//       and to (1 + k) C / I where |k C| << I; the factor (1 + k) of eq 6.30 restores the
//       command gain that the feedback k Lambda_hat takes away.
//   whole loop (no feedforward):  Theta = [(1 + k) C R (P + Kd s) Theta_ref + d] / D(s),
//       D(s) = (I + k C) s^2 + (1 + k) C R Q,
//   with feedforward (and I = I_n):  Theta_ref - Theta = -d / D(s).
//   s^3 D(s) is the degree-5 polynomial characteristic_polynomial(); an integral gain that
//   is 0 contributes a root s = 0 (an unused integrator, cancelled), the other roots are the
//   closed-loop poles. At low frequency, with Ki = Ki_Omega = 0 (the defaults),
//       Theta / d -> s / ((1 + k) Ki_Lambda Kp_Omega Kp),
//   so the low-frequency attenuation with AF is (1 + k) times that without.
//
// ---- Sampled acceleration feedback ---------------------------------------------------
// Lambda_hat at sample k can only contain the torque of the previous sample:
// Lambda_hat_k = (U_{k-1} + d) / I. The proportional path then closes a one-sample loop
// U_k = -(k Kp_Lambda / I) U_{k-1} + ..., which diverges for k Kp_Lambda / I >= 1 no matter
// how small dt is; validate() requires k_lambda accel_kp < nominal_inertia on every axis
// (naming k_lambda). With the rate loop the exact condition for the mode at the Nyquist
// frequency (z = -1) follows from the loop there: the ZOH double integrator passes no angle
// (its zero at z = -1), the sampled rate moves by -dt / (2 I) per unit torque and the sampled
// acceleration by -1 / I, and C(-1) = Kp_Lambda + Ki_Lambda dt / 2, R(-1) = Kp_Omega +
// Ki_Omega dt / 2. A real closed-loop root crosses z = -1 when
//   g_N = (Kp_Lambda + Ki_Lambda dt / 2) (k + (1 + k)(1 + Kd)(Kp_Omega + Ki_Omega dt / 2) dt / 2) / I_n
// reaches 1; below it the fast root sits near -g_N. nyquist_loop_gain() computes g_N and the
// constructor requires g_N < 1 (naming dt). The angle loop around an ideal rate loop is
// e_{k+1} = (1 - Kp dt / (1 + Kd)) e_k, which diverges for Kp dt >= 2 (1 + Kd); that is
// required too (naming angle_kp). Both are NestedAttitudeParams::validate_sampling(dt). Defaults at 1 kHz: g_N = 0.566 (fast root
// -0.546, gone within a few samples). The continuous analysis above holds for the slow
// modes. A lagged estimate (the KF of section 6.2.1) changes the bound, at the cost of the
// stiffness above the filter's bandwidth.
//
// ---- Defaults: gains chosen once ------------------------------------------------------
// Table 8.1 inertia I_n = [0.11, 0.11, 0.15] kg m^2; the loops are designed normalised
// by I_n (Kp_Lambda = c_p I_n, Ki_Lambda = c_i I_n), so roll and pitch are identical.
//  - k_lambda = 1, accel_kp = I_n / 2 (c_p = 1/2): k Kp_Lambda / I_n = a = 1/2 (g_N = 0.566
//    at 1 kHz), high-frequency stiffness 1.5 I_n.
//    Why not a larger k: a < 1 forces Kp_Lambda < I_n / k, and switching AF off keeps the
//    gains, so with AF off the forward gain is c_p = a / k. With k = 1 the rate loop's
//    gain with and without AF differs by only (1 + k) / (1 + a) = 4/3 (2/3 against 1/2 above
//    the PI zero), so the comparison of Table 8.3 measures the feedback, not a gain loss;
//    at k = 5 it would differ by 4. Larger k needs a smaller accel_kp (k accel_kp < I_n).
//  - accel_ki = 10 I_n (c_i = 10, PI zero at Ki_Lambda / Kp_Lambda = 20 rad/s), rate_kp =
//    120 1/s, angle_kp = 10 1/s, and Kd = Ki = Ki_Omega = 0. Closed-loop poles (roll/pitch)
//    with AF: -9.66, -38.5 +- 13.2j (zeta 0.95); without AF: -8.93, -25.5 +- 26.3j
//    (zeta 0.70). The angle pole near -10 rad/s is 5x the position loop's 2 rad/s; the
//    rate/acceleration pair near 40 rad/s is 4x the angle loop and still 1/150 of the 1 kHz
//    sample rate. The PI zero of C must stay below the rate loop: without AF the rate loop
//    is Kp_Omega c_p (s + omega_z) / s^2, damped sqrt(Kp_Omega c_p / omega_z) / 2.
//  - Why the other integrators are 0 by default: the integral of the acceleration loop
//    alone already gives zero steady-state angle error under a constant torque disturbance,
//    with and without AF (at rest every integrator input must vanish, so e_Lambda =
//    Lambda_r = 0, e_Omega = 0 and e = 0), and each further integrator costs phase at
//    crossover and adds a slow pole-zero tail. With them, Kd rescales the rate feedback by
//    (1 + Kd) (redundant with Kp_Omega). The fields keep the full structure of 6.26-6.31.
//  - Yaw: the drag torque gives 0.5 N m / 0.15 kg m^2 = 3.3 rad/s^2 of authority against
//    18 rad/s^2 on roll/pitch (2 N m / 0.11; at hover thrust the mixer has 0.27 and 1.4 N m), so the yaw loop runs at half the frequencies
//    (angle_kp 5, rate_kp 60, accel_ki 5 I_n: every pole halved, -4.8, -19.3 +- 6.6j with
//    AF), which quarters the acceleration it asks for. Yaw does not drive the position loop.
//  - max_rate_reference = [3, 3, 1] rad/s: the largest rate from which the axis can still
//    stop (at 18 resp. 3.3 rad/s^2) within the error at which the P law, rate Kp e, starts
//    to slow down: Kp e <= sqrt(2 a_max e) holds up to 2 a_max / Kp = 3.6 resp. 1.3 rad/s.
//  - Torque authority: on the first sample of a raw step e0 the law asks for
//    (1 + k) Kp_Lambda Kp_Omega Kp e0, 132 N m/rad on roll with AF
//    (a 1 deg roll step asks for 2.3 N m, 10 deg for 23 N m; half that without AF), so raw
//    steps beyond a degree saturate the rotors (+-1.4 N m roll at hover thrust, +-2 N m at
//    most) for the first tens of ms; anti-windup keeps this harmless (tests: a 30 deg roll
//    step on the 6-DOF plant settles in 0.43 s with 2 % overshoot). The bandwidth is what
//    the rotors can follow: a 10 deg roll step takes at least 0.2 s bang-bang at 18 rad/s^2
//    (0.23 s at the 1.4 N m of hover thrust), the linear loop rises (10-90 %) in 0.2 s. References from the position loop pass the
//    reference filter. Gyro noise (0.006 rad/s per 1 kHz sample, IMU defaults) reaches the
//    torque through (1 + k) Kp_Lambda Kp_Omega = 13.2 N m s/rad: about 0.08 N m.
//
// ---- Discretisation and anti-windup ---------------------------------------------------
// Each integral is the rectangle rule including the current sample, I_k = I_{k-1} + dt e_k,
// so C(z) = Kp + Ki dt z / (z - 1); an integrator whose gain is 0 is held at 0. Anti-windup
// by conditional integration, the same rule as the SMC's:
//  - rate limit: where Theta_r' was clipped and this sample's angle-integral increment
//    pushed the same way, the increment is undone (and Theta_r' recomputed);
//  - apply_realised_torque(realised): where the mixer realised less torque than asked
//    (|U - realised| > 1e-9 (1 + |U|) N m), every integrator increment of this sample (angle,
//    rate, acceleration) of the same sign as the shortfall is undone. All gains are >= 0, so
//    each integral moves U in the direction of its increment. Back-calculation onto the
//    realised torque is not used: with the large proportional kick of a step it would drive
//    the acceleration integral the other way. With AF the acceleration loop also sees the
//    saturation directly, through Lambda_hat.

#include <Eigen/Core>
#include <complex>

#include "quadrobust/control/reference_angle_filter.hpp"

namespace quadrobust {

struct NestedAttitudeParams {
  Eigen::Vector3d angle_kp{10.0, 10.0, 5.0};    ///< Kp of 6.26-6.28 [1/s], > 0
  Eigen::Vector3d angle_ki{0.0, 0.0, 0.0};      ///< Ki of 6.26-6.28 [1/s^2], >= 0
  Eigen::Vector3d angle_kd{0.0, 0.0, 0.0};      ///< Kd of 6.26-6.28 [-], >= 0
  Eigen::Vector3d rate_kp{120.0, 120.0, 60.0};  ///< Kp_Omega of 6.30 [1/s], > 0
  Eigen::Vector3d rate_ki{0.0, 0.0, 0.0};       ///< Ki_Omega of 6.30 [1/s^2], >= 0
  Eigen::Vector3d accel_kp{0.055, 0.055, 0.075};  ///< Kp_Lambda of 6.31 [N m / (rad/s^2)], >= 0
  Eigen::Vector3d accel_ki{1.1, 1.1, 0.75};       ///< Ki_Lambda of 6.31 [N m / (rad/s^2) / s], >= 0
  /// k_Lambda of 6.30-6.31 [-], >= 0 and < nominal_inertia / accel_kp on every axis; 0 = AF off.
  double k_lambda = 1.0;
  /// Feed the reference rate and acceleration forward (see header); false = eq 6.26-6.31 as printed.
  bool feedforward = true;
  Eigen::Vector3d max_rate_reference{3.0, 3.0, 1.0};  ///< limit of |Theta_r'| [rad/s], > 0
  Eigen::Vector3d nominal_inertia{0.11, 0.11, 0.15};  ///< I_n [kg m^2], > 0 (Table 8.1)

  /// Throws std::invalid_argument naming the first field that is non-finite or out of range
  /// (including the sampled-loop bound k_lambda accel_kp < nominal_inertia).
  void validate() const;
  /// validate() plus the rules for the control period dt [s] > 0 (header): the Nyquist
  /// loop gain g_N < 1 on every axis and angle_kp dt < 2 (1 + angle_kd).
  void validate_sampling(double dt) const;
};

struct NestedAttitudeOutput {
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();          ///< [U2, U3, U4] [N m]
  Eigen::Vector3d rate_reference = Eigen::Vector3d::Zero();  ///< Theta_r' after the limit [rad/s]
  Eigen::Vector3d acceleration_reference = Eigen::Vector3d::Zero();  ///< Lambda_r of 6.30 [rad/s^2]
  Eigen::Vector3d acceleration_error = Eigen::Vector3d::Zero();      ///< e_Lambda of 6.31 [rad/s^2]
  Eigen::Vector3d error = Eigen::Vector3d::Zero();  ///< e = Theta_r - Theta, yaw wrapped [rad]
  bool saturated = false;  ///< the rate-reference limit acted on some axis this sample
};

/// g_N per axis: the loop gain at the Nyquist frequency of the sampled loop with exact
/// measurements (header); the loop has a root beyond z = -1 when g_N >= 1. dt [s] > 0.
Eigen::Vector3d nyquist_loop_gain(const NestedAttitudeParams& params, double dt);

class NestedAttitudeController {
 public:
  /// dt [s] > 0: the control period (the integrals' step); requires nyquist_loop_gain < 1.
  NestedAttitudeController(const NestedAttitudeParams& params, double dt);

  /// Clears the integrals.
  void reset();

  /// One control step. euler, euler_rates, euler_accelerations: estimated Theta [rad],
  /// Theta' [rad/s] and Lambda = Theta'' [rad/s^2] (eq 6.21-6.22). Allocates nothing.
  NestedAttitudeOutput update(const AttitudeReference& reference, const Eigen::Vector3d& euler,
                              const Eigen::Vector3d& euler_rates,
                              const Eigen::Vector3d& euler_accelerations);

  /// Anti-windup: the torque the mixer realised for the last update() (see header).
  void apply_realised_torque(const Eigen::Vector3d& realised);

  const NestedAttitudeParams& params() const { return params_; }
  double dt() const { return dt_; }
  /// int e dt [rad s], int e_Omega dt [rad], int e_Lambda dt [rad/s] per channel.
  const Eigen::Vector3d& angle_integral() const { return angle_integral_; }
  const Eigen::Vector3d& rate_integral() const { return rate_integral_; }
  const Eigen::Vector3d& acceleration_integral() const { return acceleration_integral_; }

  // Frequency responses of the continuous nominal loop of the header (plant I = I_n,
  // exact measurements, no limits); axis 0, 1, 2 = phi, theta, psi, omega [rad/s] >= 0.
  /// I_n + k C(j omega): torque per unit acceleration error of the inner loop [N m / (rad/s^2)].
  std::complex<double> dynamic_stiffness(int axis, double omega) const;
  /// Theta / d = 1 / D(j omega) for a torque disturbance d [rad / (N m)].
  std::complex<double> disturbance_response(int axis, double omega) const;
  /// Theta / Theta_ref: 1 with feedforward, (1 + k) C R (P + Kd s) / D without [-].
  std::complex<double> reference_response(int axis, double omega) const;
  /// Ascending coefficients (entry i multiplies s^i) of s^3 D(s), D in N m/rad: the
  /// closed-loop characteristic polynomial (degree 5; a zero integral gain adds a cancelled
  /// root at s = 0).
  Eigen::Matrix<double, 6, 1> characteristic_polynomial(int axis) const;

 private:
  NestedAttitudeParams params_;
  double dt_;
  Eigen::Vector3d angle_integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d angle_increment_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_increment_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration_increment_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_torque_ = Eigen::Vector3d::Zero();
};

}  // namespace quadrobust
