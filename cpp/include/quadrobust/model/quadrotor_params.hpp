#pragma once
// Physical parameters of the quadrotor (thesis chapter 3, Table 8.1).
//
// Table 8.1 gives m, Ixx, Iyy, Izz, l and g. Everything else is our choice,
// documented here once (see also README "Model defaults"):
//  - thrust_factor b = 3.13e-5 N s^2 and drag_factor d = 7.5e-7 N m s^2 are the
//    values of the widely used OS4 quadrotor (Bouabdallah, thesis ref. [79]);
//    hover then needs about 300 rad/s per rotor for m = 1.15 kg.
//  - rotor_inertia J_prop = 6e-5 kg m^2 (same source).
//  - rotor speeds in [0, 600] rad/s: thrust-to-weight ratio about 4.
//  - linear_drag 0.25 N s/m: rotor-induced drag of a small quadrotor, force
//    -linear_drag * (v - v_wind) in the world frame (a documented simplification
//    of blade-flapping/induced drag; gusts act through it).
//  - center_of_pressure_height 0 m: when > 0 the same drag force, applied at a
//    point that far above the centre of mass along body z, gives a disturbance
//    torque r x F (how gusts reach the attitude dynamics).

#include <Eigen/Core>

namespace quadrobust {

struct QuadrotorParams {
  double mass = 1.15;                      ///< m [kg] (Table 8.1)
  double inertia_xx = 0.11;                ///< Ixx [kg m^2] (Table 8.1)
  double inertia_yy = 0.11;                ///< Iyy [kg m^2] (Table 8.1)
  double inertia_zz = 0.15;                ///< Izz [kg m^2] (Table 8.1)
  double arm_length = 0.25;                ///< l [m] (Table 8.1)
  double gravity = 9.8;                    ///< g [m/s^2] (Table 8.1)
  double thrust_factor = 3.13e-5;          ///< b [N s^2]: thrust = b omega^2
  double drag_factor = 7.5e-7;             ///< d [N m s^2]: reaction torque = d omega^2
  double rotor_inertia = 6e-5;             ///< J_prop [kg m^2] (gyroscopic term, eq 3.27)
  double rotor_speed_min = 0.0;            ///< [rad/s] lower rotor speed limit
  double rotor_speed_max = 600.0;          ///< [rad/s] upper rotor speed limit
  double motor_time_constant = 0.0;        ///< [s] first-order motor lag; 0 = ideal motors
  double linear_drag = 0.25;               ///< [N s/m] translational drag on relative air velocity
  double center_of_pressure_height = 0.0;  ///< [m] drag acts this far above the CoM (body z), |.| <= 2 arm_length

  /// RK4 on dx/dt = lambda x is stable for real lambda h >= -2.785 (the real root of
  /// 1 + z + z^2/2 + z^3/6 + z^4/24 = 1).
  static constexpr double kRk4StabilityLimit = 2.785293563405282;

  /// Throws std::invalid_argument naming the first field that is non-finite or non-physical:
  /// signs and zeros per field; rotor_speed_min < rotor_speed_max; 4 b omega_max^2 above
  /// the weight m g and 4 b omega_min^2 below it (else the vehicle cannot hover); each
  /// principal moment of inertia at most the sum of the other two (a rigid body's
  /// triangle inequality: Izz = int (x^2 + y^2) dm <= Ixx + Iyy); 4 rotor_inertia <=
  /// inertia_zz (the rotors spin about axes parallel to body z and are part of the body).
  void validate() const;
  /// The rules that need the RK4 step h = dt / substeps [s] > 0: the fastest real modes
  /// of eq 3.27 must lie in RK4's stability interval, |lambda| h < kRk4StabilityLimit, or
  /// the integration itself diverges: the motor lag (lambda = -1 / motor_time_constant,
  /// unless 0 = ideal motors) and the translational drag (lambda = -linear_drag / mass).
  void validate_integration_step(double h) const;

  /// Diagonal inertia as a vector [Ixx, Iyy, Izz].
  Eigen::Vector3d inertia() const { return {inertia_xx, inertia_yy, inertia_zz}; }
  /// Thrust U1 that balances gravity, m g [N].
  double hover_thrust() const { return mass * gravity; }
  /// Rotor speed at which four equal rotors hover [rad/s].
  double hover_rotor_speed() const;
};

/// Relative parameter error between the flying plant and the nominal model the
/// controllers use (thesis section 8: 15 % mass uncertainty). Each field scales
/// the nominal value: true = nominal * scale, within [kMinScale, kMaxScale]: beyond a
/// factor of 100 either way the nominal model no longer describes the plant (every
/// controller gain designed on it is off by that factor) and what flies is another
/// vehicle, which is better given as nominal itself.
struct ParameterError {
  static constexpr double kMinScale = 0.01;
  static constexpr double kMaxScale = 100.0;

  double mass_scale = 1.0;           ///< true mass / nominal mass [-]
  double inertia_scale = 1.0;        ///< true inertia / nominal inertia, all axes [-]
  double thrust_factor_scale = 1.0;  ///< true b / nominal b [-]
  double drag_factor_scale = 1.0;    ///< true d / nominal d [-]

  void validate() const;
  /// The plant parameters that fly when the controllers believe `nominal`.
  QuadrotorParams apply(const QuadrotorParams& nominal) const;
};

}  // namespace quadrobust
