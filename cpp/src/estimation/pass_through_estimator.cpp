#include "quadrobust/estimation/pass_through_estimator.hpp"

#include <string>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/model/rotations.hpp"

namespace quadrobust {

namespace {
constexpr std::uint64_t kAttitudeNoiseStream = 0xE5A0001;
constexpr double kPi = 3.14159265358979323846;
}

void PassThroughEstimatorParams::validate() const {
  constexpr const char* kOwner = "PassThroughEstimatorParams";
  require_nonnegative(kOwner, "attitude_noise_std", attitude_noise_std);
  if (!(attitude_noise_std <= kPi)) {
    throw_invalid_field(kOwner, "attitude_noise_std", attitude_noise_std, "be <= pi");
  }
  for (int i = 0; i < 3; ++i) {
    require_in_range(kOwner, "attitude_bias[" + std::to_string(i) + "]", attitude_bias(i), -kPi, kPi);
  }
  require_positive(kOwner, "observer_bandwidth", observer_bandwidth);
  require_positive(kOwner, "gravity", gravity);
}

void PassThroughEstimatorParams::validate_sampling(double dt) const {
  validate();
  require_positive("PassThroughEstimator", "dt", dt);
  // The explicit observer update below is stable for w_o dt < 1 (both poles inside the
  // unit circle with margin); demand it rather than produce a silently unstable estimate.
  if (!(observer_bandwidth * dt < 1.0)) {
    throw_invalid_field("PassThroughEstimatorParams", "observer_bandwidth", observer_bandwidth,
                        "satisfy observer_bandwidth * dt < 1 (dt = " + format_value(dt) + " s)");
  }
}

PassThroughEstimator::PassThroughEstimator(const PassThroughEstimatorParams& params, double dt,
                                           std::uint64_t seed)
    : params_(params), dt_(dt), noise_(seed, kAttitudeNoiseStream) {
  params_.validate_sampling(dt);
}

void PassThroughEstimator::reset(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity,
                                 std::uint64_t seed) {
  noise_.reseed(seed, kAttitudeNoiseStream);
  estimate_ = StateEstimate{};
  estimate_.position = position;
  estimate_.velocity = velocity;
}

const StateEstimate& PassThroughEstimator::update(const QuadrotorState& truth,
                                                  const ImuMeasurement& imu,
                                                  const Eigen::Vector3d& measured_position) {
  for (int i = 0; i < 3; ++i) {
    estimate_.euler(i) = truth.euler()(i) + params_.attitude_bias(i) +
                         params_.attitude_noise_std * noise_.standard_normal();
  }
  const EulerTrig trig(estimate_.euler);
  estimate_.body_rates = imu.gyro;
  estimate_.euler_rates = trig.euler_rates(imu.gyro);
  const Eigen::Matrix3d rotation = trig.rotation();
  estimate_.thrust_axis = rotation.col(2);
  estimate_.acceleration = rotation * imu.accel;
  estimate_.acceleration.z() -= params_.gravity;

  // Fixed-gain position/velocity observer, explicit (forward Euler) correction with the
  // exact constant-acceleration prediction.
  const double w = params_.observer_bandwidth;
  const Eigen::Vector3d innovation = measured_position - estimate_.position;
  estimate_.position += dt_ * (estimate_.velocity + 2.0 * w * innovation) +
                        0.5 * dt_ * dt_ * estimate_.acceleration;
  estimate_.velocity += dt_ * (estimate_.acceleration + w * w * innovation);
  return estimate_;
}

}  // namespace quadrobust
