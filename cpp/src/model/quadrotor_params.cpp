#include "quadrobust/model/quadrotor_params.hpp"

#include <cmath>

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
  // A body that cannot lift itself cannot hover: say so here rather than in a diverging run.
  const double max_thrust = 4.0 * thrust_factor * rotor_speed_max * rotor_speed_max;
  if (max_thrust <= mass * gravity) {
    throw_invalid_field(kOwner, "rotor_speed_max", rotor_speed_max,
                        "give a total thrust 4 b omega_max^2 above the weight m g (" +
                            format_value(mass * gravity) + " N)");
  }
}

double QuadrotorParams::hover_rotor_speed() const {
  return std::sqrt(hover_thrust() / (4.0 * thrust_factor));
}

void ParameterError::validate() const {
  constexpr const char* kOwner = "ParameterError";
  require_positive(kOwner, "mass_scale", mass_scale);
  require_positive(kOwner, "inertia_scale", inertia_scale);
  require_positive(kOwner, "thrust_factor_scale", thrust_factor_scale);
  require_positive(kOwner, "drag_factor_scale", drag_factor_scale);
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
