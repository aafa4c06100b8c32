#pragma once
// Open-loop flight of the plant under a given series of virtual controls U,
// in one call (no Python in the loop). Each row k of `controls` is held over
// [k dt, (k+1) dt); the mixer turns it into rotor speeds (with saturation).

#include <Eigen/Core>

#include "quadrobust/common/eigen_types.hpp"

#include "quadrobust/model/quadrotor.hpp"

namespace quadrobust {


struct OpenLoopTrajectory {
  Eigen::VectorXd time;                                          ///< (N+1) [s]
  RowMatrix<16> states;                                          ///< (N+1, 16) see QuadrotorState
  RowMatrix<4> realised_controls;                                ///< (N, 4) U after saturation
  Eigen::Matrix<int, Eigen::Dynamic, 4, Eigen::RowMajor> clipped;  ///< (N, 4) -1/0/+1 per rotor
};

/// `wind_velocity` (N, 3) world [m/s] and `disturbance` (N, 6) D of eq 3.26 may be
/// empty (0 rows) for none. Throws std::invalid_argument for mismatched shapes or
/// dt/substeps out of range, DivergenceError when the state stops being usable.
OpenLoopTrajectory simulate_open_loop(const Quadrotor& plant, const QuadrotorState& initial,
                                      const Eigen::Ref<const RowMatrix<4>>& controls, double dt,
                                      int substeps,
                                      const Eigen::Ref<const RowMatrix<3>>& wind_velocity,
                                      const Eigen::Ref<const RowMatrix<6>>& disturbance);

}  // namespace quadrobust
