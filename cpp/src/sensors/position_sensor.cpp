#include "quadrobust/sensors/position_sensor.hpp"

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

void PositionSensorParams::validate() const {
  constexpr const char* owner = "PositionSensorParams";
  require_nonnegative(owner, "noise_std", noise_std);
  require_finite(owner, "bias", bias);
}

PositionSensor::PositionSensor(const PositionSensorParams& params, std::uint64_t seed)
    : params_(params) {
  params_.validate();
  reset(seed);
}

void PositionSensor::reset(std::uint64_t seed) { noise_.reseed(seed, kNoiseStream); }

Eigen::Vector3d PositionSensor::sample(const QuadrotorState& state) {
  const double wx = noise_.standard_normal();
  const double wy = noise_.standard_normal();
  const double wz = noise_.standard_normal();
  return state.position() + params_.bias + params_.noise_std.cwiseProduct(Eigen::Vector3d(wx, wy, wz));
}

RowMatrix<3> PositionSensor::sample_series(const Eigen::Ref<const RowMatrix<16>>& states) {
  RowMatrix<3> out(states.rows(), 3);
  QuadrotorState state;
  for (Eigen::Index k = 0; k < states.rows(); ++k) {
    state.x = states.row(k).transpose();
    out.row(k) = sample(state).transpose();
  }
  return out;
}

}  // namespace quadrobust
