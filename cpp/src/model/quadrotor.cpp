#include "quadrobust/model/quadrotor.hpp"

#include <cmath>

#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

Quadrotor::Quadrotor(const QuadrotorParams& params)
    : params_(params), mixer_(params), inertia_(params.inertia()),
      inv_inertia_(inertia_.cwiseInverse()) {}

Eigen::Vector3d Quadrotor::drag_force(const StateVector& x,
                                      const Eigen::Vector3d& wind_velocity) const {
  return -params_.linear_drag * (x.segment<3>(3) - wind_velocity);
}

Vector6d Quadrotor::external_accelerations(const StateVector& x, const PlantInput& input,
                                           const Vector6d& extra) const {
  Vector6d d = input.disturbance + extra;
  if (params_.linear_drag == 0.0) return d;
  const Eigen::Vector3d force = drag_force(x, input.wind_velocity);
  d.head<3>() += force / params_.mass;
  if (params_.center_of_pressure_height != 0.0) {
    // r_cp = [0, 0, h] in the body frame; torque = r_cp x (R^T F).
    const Eigen::Vector3d force_body =
        rotation_matrix(x.segment<3>(6)).transpose() * force;
    const double h = params_.center_of_pressure_height;
    d(3) += -h * force_body.y() * inv_inertia_.x();
    d(4) += h * force_body.x() * inv_inertia_.y();
  }
  return d;
}

StateVector Quadrotor::derivative(const StateVector& x, const PlantInput& input,
                                  const Vector6d& extra) const {
  const Eigen::Vector3d euler = x.segment<3>(6);
  const Eigen::Vector3d rates = x.segment<3>(9);
  const Eigen::Vector4d omega = x.segment<4>(12);
  const Eigen::Vector4d u = mixer_.controls_from_squared_speeds(omega.cwiseAbs2());
  const double omega_p = -omega(0) + omega(1) - omega(2) + omega(3);
  const Vector6d d = external_accelerations(x, input, extra);

  const double p = rates.x(), q = rates.y(), r = rates.z();
  const double ixx = inertia_.x(), iyy = inertia_.y(), izz = inertia_.z();
  const double jp = params_.rotor_inertia;

  StateVector dx;
  dx.segment<3>(0) = x.segment<3>(3);
  dx.segment<3>(3) = body_z_axis(euler) * (u(0) / params_.mass) + d.head<3>();
  dx(5) -= params_.gravity;
  dx.segment<3>(6) = euler_rate_matrix(euler) * rates;
  dx(9) = (iyy - izz) / ixx * q * r - jp / ixx * q * omega_p + u(1) / ixx + d(3);
  dx(10) = (izz - ixx) / iyy * p * r + jp / iyy * p * omega_p + u(2) / iyy + d(4);
  dx(11) = (ixx - iyy) / izz * p * q + u(3) / izz + d(5);
  if (params_.motor_time_constant > 0.0) {
    dx.segment<4>(12) = (input.rotor_speed_command - omega) / params_.motor_time_constant;
  } else {
    dx.segment<4>(12).setZero();
  }
  return dx;
}

QuadrotorState Quadrotor::hover_state(const Eigen::Vector3d& position, double yaw) const {
  QuadrotorState s;
  s.position() = position;
  s.euler().z() = yaw;
  s.rotor_speeds().setConstant(params_.hover_rotor_speed());
  return s;
}

}  // namespace quadrobust
