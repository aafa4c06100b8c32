#pragma once
// Eigen types shared by every area.

#include <Eigen/Core>

namespace quadrobust {

/// Six channels of eq 3.26: [X, Y, Z] (world, m/s^2) and [phi, theta, psi] (body, rad/s^2).
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// A time series with one row per sample; row-major so a row is contiguous and
/// numpy sees the usual C-ordered (N, Cols) array.
template <int Cols>
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Cols, Eigen::RowMajor>;

}  // namespace quadrobust
