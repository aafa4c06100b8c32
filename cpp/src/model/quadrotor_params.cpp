#include "quadrobust/model/quadrotor_params.hpp"

#include <cmath>
#include <utility>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

void QuadrotorParams::validate() const {
  constexpr const char* kOwner = "QuadrotorParams";
  require_positive(kOwner, "mass", mass);
  require_positive(kOwner, "inertia_xx", inertia_xx);
  require_positive(kOwner, "inertia_yy", inertia_yy);
  require_positive(kOwner, "inertia_zz", inertia_zz);
  require_positive(kOwner, "arm_length", arm_length);
  require_positive(kOwner, "gravity", gravity);
  require_positive(kOwner, "thrust_factor", thrust_factor);
  require_positive(kOwner, "drag_factor", drag_factor);
  require_nonnegative(kOwner, "rotor_inertia", rotor_inertia);
  require_nonnegative(kOwner, "rotor_speed_min", rotor_speed_min);
  require_greater(kOwner, "rotor_speed_max", rotor_speed_max, rotor_speed_min, "rotor_speed_min");
  require_nonnegative(kOwner, "motor_time_constant", motor_time_constant);
  require_nonnegative(kOwner, "linear_drag", linear_drag);
  require_finite(kOwner, "center_of_pressure_height", center_of_pressure_height);
  // The drag acts on the vehicle: its centre of pressure lies within the airframe, whose
  // size the arms set (rotor tips at about two arm lengths from the centre at most).
  if (!(std::abs(center_of_pressure_height) <= 2.0 * arm_length)) {
    throw_invalid_field(kOwner, "center_of_pressure_height", center_of_pressure_height,
                        "be within +-2 arm_length (" + format_value(2.0 * arm_length) +
                            " m): the centre of pressure lies on the airframe");
  }
  // A body that cannot lift itself cannot hover: say so here rather than in a diverging run.
  const double weight = mass * gravity;
  const double max_thrust = 4.0 * thrust_factor * rotor_speed_max * rotor_speed_max;
  if (!(max_thrust > weight)) {
    throw_invalid_field(kOwner, "rotor_speed_max", rotor_speed_max,
                        "give a total thrust 4 b omega_max^2 above the weight m g (" +
                            format_value(weight) + " N)");
  }
  // Nor can one whose idling rotors already lift more than the weight: it only climbs.
  const double min_thrust = 4.0 * thrust_factor * rotor_speed_min * rotor_speed_min;
  if (!(min_thrust < weight)) {
    throw_invalid_field(kOwner, "rotor_speed_min", rotor_speed_min,
                        "give a total thrust 4 b omega_min^2 below the weight m g (" +
                            format_value(weight) + " N)");
  }
  // Principal moments of a rigid body: Ixx = int (y^2 + z^2) dm etc., so each is at most
  // the sum of the other two. A body that violates it does not exist.
  const double moments[3] = {inertia_xx, inertia_yy, inertia_zz};
  const char* names[3] = {"inertia_xx", "inertia_yy", "inertia_zz"};
  for (int i = 0; i < 3; ++i) {
    const double others = moments[(i + 1) % 3] + moments[(i + 2) % 3];
    if (!(moments[i] <= others)) {
      throw_invalid_field(kOwner, names[i], moments[i],
                          "be <= the sum of the other two principal moments (" +
                              format_value(others) + " kg m^2): a rigid body's triangle inequality");
    }
  }
  // The rotors are part of the body: about the body z axis (parallel to theirs) they add at
  // least their own 4 J_prop to Izz (parallel-axis theorem).
  if (!(4.0 * rotor_inertia <= inertia_zz)) {
    throw_invalid_field(kOwner, "rotor_inertia", rotor_inertia,
                        "be <= inertia_zz / 4 (" + format_value(0.25 * inertia_zz) +
                            " kg m^2): the four rotors are part of the body's Izz");
  }
}

void QuadrotorParams::validate_integration_step(double h) const {
  constexpr const char* kOwner = "QuadrotorParams";
  require_positive(kOwner, "integration step dt/substeps", h);
  if (motor_time_constant > 0.0 && !(h < kRk4StabilityLimit * motor_time_constant)) {
    throw_invalid_field(
        kOwner, "motor_time_constant", motor_time_constant,
        "be 0 (ideal motors) or > h / 2.785 = " + format_value(h / kRk4StabilityLimit) +
            " s for the RK4 step h = dt/substeps = " + format_value(h) +
            " s: a faster motor lag lies outside RK4's stability interval (raise substeps)");
  }
  if (!(linear_drag * h < kRk4StabilityLimit * mass)) {
    throw_invalid_field(
        kOwner, "linear_drag", linear_drag,
        "be < 2.785 mass / h = " + format_value(kRk4StabilityLimit * mass / h) +
            " N s/m for the RK4 step h = dt/substeps = " + format_value(h) +
            " s: the drag mode -linear_drag/mass lies outside RK4's stability interval otherwise");
  }
}

double QuadrotorParams::hover_rotor_speed() const {
  return std::sqrt(hover_thrust() / (4.0 * thrust_factor));
}

void ParameterError::validate() const {
  constexpr const char* kOwner = "ParameterError";
  const std::pair<const char*, double> scales[] = {{"mass_scale", mass_scale},
                                                   {"inertia_scale", inertia_scale},
                                                   {"thrust_factor_scale", thrust_factor_scale},
                                                   {"drag_factor_scale", drag_factor_scale}};
  for (const auto& [name, scale] : scales) {
    require_positive(kOwner, name, scale);
    if (!(scale >= kMinScale && scale <= kMaxScale)) {
      throw_invalid_field(kOwner, name, scale,
                          "be within [0.01, 100]: a larger error makes the plant another vehicle "
                          "than the nominal model (set nominal instead)");
    }
  }
}

QuadrotorParams ParameterError::apply(const QuadrotorParams& nominal) const {
  validate();
  QuadrotorParams truth = nominal;
  truth.mass *= mass_scale;
  truth.inertia_xx *= inertia_scale;
  truth.inertia_yy *= inertia_scale;
  truth.inertia_zz *= inertia_scale;
  truth.thrust_factor *= thrust_factor_scale;
  truth.drag_factor *= drag_factor_scale;
  truth.validate();
  return truth;
}

}  // namespace quadrobust
