#pragma once
// Position sensor (motion capture / RTK-GPS-like): the true world position plus
// a constant bias and white noise, independent per axis and per sample:
//
//   p_meas = [X, Y, Z] + bias + noise_std .* w_k,   w_k ~ N(0, I3)
//
// Noise is given per sample (not as a density), so the sensor needs no dt.
// Default noise_std 0.01 m per axis: between an optical motion-capture system
// (well below 1 cm) and RTK GPS (1-2 cm horizontal); plain GNSS (metres) is far
// worse and would need its own params. The thesis does not state a value.
// No latency, dropouts or correlated (multipath) error are modelled.
//
// The noise draws from GaussianSource stream PositionSensor::kNoiseStream,
// distinct from the IMU's streams, so an Imu and a PositionSensor seeded with
// the same scenario seed give independent noise.

#include <Eigen/Core>
#include <cstdint>

#include "quadrobust/common/eigen_types.hpp"
#include "quadrobust/common/gaussian_source.hpp"
#include "quadrobust/model/quadrotor_state.hpp"

namespace quadrobust {

struct PositionSensorParams {
  Eigen::Vector3d noise_std{0.01, 0.01, 0.01};  ///< [m] per-sample white-noise std per world axis, >= 0
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();  ///< [m] constant bias, world frame

  /// Throws std::invalid_argument naming the first field that is non-finite or out of range.
  void validate() const;
};

class PositionSensor {
 public:
  static constexpr std::uint64_t kNoiseStream = 0x5E500101;

  /// Validates params.
  explicit PositionSensor(const PositionSensorParams& params, std::uint64_t seed = 0);

  const PositionSensorParams& params() const { return params_; }
  /// The true bias inside every measurement [m] (constant: params().bias).
  const Eigen::Vector3d& bias() const { return params_.bias; }

  /// One measurement of the true position [m], world frame. Allocates nothing.
  Eigen::Vector3d sample(const QuadrotorState& state);

  /// N consecutive measurements (rows of `states` are 16-vectors), exactly as N
  /// calls of sample(). Returns (N, 3) [m].
  RowMatrix<3> sample_series(const Eigen::Ref<const RowMatrix<16>>& states);

  /// Restarts the noise as if freshly constructed with this seed.
  void reset(std::uint64_t seed);

 private:
  PositionSensorParams params_;
  GaussianSource noise_;
};

}  // namespace quadrobust
