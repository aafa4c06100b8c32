#pragma once
// Per-step record of a closed-loop run: one row per control step k at t_k = k dt,
// truth and estimate kept apart. Allocated once before the loop.

#include <Eigen/Core>
#include <string>

#include "quadrobust/common/eigen_types.hpp"

namespace quadrobust {

/// Bits of SimulationLog::status.
enum StepStatus : int {
  kStatusOk = 0,
  kStatusPositionSaturated = 1,  ///< a limit of the allocation acted: the position controller's thrust or
                                 ///< tilt limit, or with the ch. 5 optimiser a magnitude or rate bound
  kStatusRotorClipped = 2,       ///< the mixer clipped a rotor speed
  kStatusAllocationFallback = 4, ///< the attitude optimiser failed; the bounded analytical solution flew
};

struct SimulationLog {
  Eigen::VectorXd time;                  ///< (N) [s]
  RowMatrix<3> position, reference_position, velocity, reference_velocity;  ///< (N, 3) world
  RowMatrix<3> euler, euler_reference;   ///< (N, 3) [rad]
  RowMatrix<3> body_rates;               ///< (N, 3) [rad/s]
  RowMatrix<4> controls;                 ///< (N, 4) realised U1 [N], U2..U4 [N m]
  RowMatrix<4> rotor_speeds;             ///< (N, 4) commanded (= realised with ideal motors) [rad/s]
  RowMatrix<6> disturbance;              ///< (N, 6) true lumped disturbance [m/s^2 x3, rad/s^2 x3]
  RowMatrix<6> disturbance_estimate;     ///< (N, 6) what the control law fed forward
  RowMatrix<3> euler_accelerations;      ///< (N, 3) true Euler accelerations [rad/s^2]
  // What the controllers flew on (the estimator's output):
  RowMatrix<3> euler_estimate;           ///< (N, 3) [rad]
  RowMatrix<3> euler_rate_estimate;      ///< (N, 3) [rad/s]
  RowMatrix<3> euler_acceleration_estimate;  ///< (N, 3) [rad/s^2] (zero from the pass-through estimator)
  RowMatrix<3> gyro_bias_estimate;       ///< (N, 3) [rad/s] (NaN: the pass-through estimator has none)
  RowMatrix<6> attitude_covariance;      ///< (N, 6) EKF P diagonal [rad^2 x3, (rad/s)^2 x3] (NaN without EKF)
  RowMatrix<6> rate_covariance;          ///< (N, 6) rate KF P diagonal [(rad/s)^2 x3, (rad/s^2)^2 x3] (NaN without)
  RowMatrix<4> attitude_command;         ///< (N, 4) allocator output [phi_r, theta_r, psi_r rad, U1 N], before the reference filter
  Eigen::VectorXi allocation_iterations; ///< (N) optimiser iterations (0 for the analytical allocation)
  Eigen::VectorXi status;                ///< (N) StepStatus bits
  long steps = 0;                        ///< steps completed (rows filled)
  bool diverged = false;
  double divergence_time = 0.0;          ///< [s] when it diverged
  std::string message = "ok";            ///< why it stopped early, or "ok"
  double wall_seconds = 0.0;             ///< time the run took
  long allocation_fallbacks = 0;         ///< steps on which the optimiser failed and the analytical solution flew

  void allocate(long n);
  /// Drops the rows past `steps` (after a divergence).
  void truncate();
};

}  // namespace quadrobust
