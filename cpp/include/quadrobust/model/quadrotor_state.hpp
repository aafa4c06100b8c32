#pragma once
// State of the 6-DOF plant, stored as one 16-vector so the integrator can do
// plain vector arithmetic on it:
//   [ 0.. 2] position X, Y, Z           [m]     world frame, Z up
//   [ 3.. 5] velocity                   [m/s]   world frame
//   [ 6.. 8] Euler angles phi, theta, psi [rad] ZYX
//   [ 9..11] body rates p, q, r         [rad/s]
//   [12..15] rotor speeds w1..w4        [rad/s] (state only with a motor lag;
//                                                with ideal motors they follow the command)

#include <Eigen/Core>

namespace quadrobust {

using StateVector = Eigen::Matrix<double, 16, 1>;

struct QuadrotorState {
  StateVector x = StateVector::Zero();

  auto position() { return x.segment<3>(0); }
  auto position() const { return x.segment<3>(0); }
  auto velocity() { return x.segment<3>(3); }
  auto velocity() const { return x.segment<3>(3); }
  auto euler() { return x.segment<3>(6); }
  auto euler() const { return x.segment<3>(6); }
  auto body_rates() { return x.segment<3>(9); }
  auto body_rates() const { return x.segment<3>(9); }
  auto rotor_speeds() { return x.segment<4>(12); }
  auto rotor_speeds() const { return x.segment<4>(12); }

  bool is_finite() const { return x.allFinite(); }
};

}  // namespace quadrobust
