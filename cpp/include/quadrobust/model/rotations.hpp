#pragma once
// Attitude kinematics with ZYX Euler angles Theta = [phi, theta, psi]
// (roll, pitch, yaw), world frame Z up.
//
// rotation_matrix() is R = Rz(psi) Ry(theta) Rx(phi), body -> world. The thesis's
// eq 3.6 prints three wrong entries: (1,2) -s_psi c_theta and (2,2) c_psi c_theta
// (both need c_phi in place of c_theta), and (3,3) c_theta s_phi (needs
// c_theta c_phi). We use the correct matrix, which is what eq 3.24/3.27 use.

#include <Eigen/Core>

namespace quadrobust {

/// Sines and cosines of the three Euler angles, computed once and shared by
/// R, its third column and T (the plant's derivative needs all three; computing
/// the trigonometry once is most of its cost).
struct EulerTrig {
  double cf, sf, ct, st, cp, sp;  ///< cos/sin of phi, theta, psi
  explicit EulerTrig(const Eigen::Vector3d& euler);
  /// The trigonometry of euler + delta from this one by the angle-addition formulas,
  /// with sin/cos of each small delta from their Taylor series: cheaper than three new
  /// sincos, and exact to rounding for |delta| <= 0.05 rad (truncation < 1e-17); larger
  /// deltas are computed afresh. The RK4 stages of one step differ from the step's start
  /// by about omega dt / 2, a few milliradians.
  EulerTrig shifted(const Eigen::Vector3d& euler, const Eigen::Vector3d& delta) const;
  /// R(Theta), body -> world.
  Eigen::Matrix3d rotation() const;
  /// Third column of R: the thrust direction in the world frame.
  Eigen::Vector3d body_z() const { return {cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf}; }
  /// T(Theta) * body_rates without forming T.
  Eigen::Vector3d euler_rates(const Eigen::Vector3d& body_rates) const {
    const double a = sf * body_rates.y() + cf * body_rates.z();
    return {body_rates.x() + a * st / ct, cf * body_rates.y() - sf * body_rates.z(), a / ct};
  }
  /// Euler accelerations d/dt (T(Theta) omega) = T omega_dot + T_dot omega, with
  /// T_dot = dT/dphi phi_dot + dT/dtheta theta_dot written out (no numerical difference).
  Eigen::Vector3d euler_accelerations(const Eigen::Vector3d& body_rates,
                                      const Eigen::Vector3d& body_rate_derivatives) const {
    return euler_accelerations(body_rates, body_rate_derivatives, euler_rates(body_rates));
  }
  /// The same, given theta_dot = euler_rates(body_rates) already computed.
  Eigen::Vector3d euler_accelerations(const Eigen::Vector3d& body_rates,
                                      const Eigen::Vector3d& body_rate_derivatives,
                                      const Eigen::Vector3d& theta_dot) const {
    const double q = body_rates.y(), r = body_rates.z();
    const double a = sf * q + cf * r, b = cf * q - sf * r;
    const double tt = st / ct;
    const Eigen::Vector3d t_dot_omega(theta_dot.x() * tt * b + theta_dot.y() * a / (ct * ct),
                                      -theta_dot.x() * a,
                                      theta_dot.x() * b / ct + theta_dot.y() * a * tt / ct);
    return euler_rates(body_rate_derivatives) + t_dot_omega;
  }
};

/// Body-to-world rotation R(Theta) of eq 3.6 (corrected), Theta = [phi, theta, psi].
Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& euler);

/// Third column of R: the body z axis in world coordinates (the thrust direction).
Eigen::Vector3d body_z_axis(const Eigen::Vector3d& euler);

/// T(Theta) of eq 3.8: Euler rates = T(Theta) * body rates. Singular at |theta| = pi/2.
Eigen::Matrix3d euler_rate_matrix(const Eigen::Vector3d& euler);

/// Inverse of T: body rates = W(Theta) * Euler rates.
Eigen::Matrix3d body_rate_matrix(const Eigen::Vector3d& euler);

/// Skew-symmetric matrix S(v) with S(v) w = v x w.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

}  // namespace quadrobust
