#include "quadrobust/observers/frequency_estimator_rotor_speed.hpp"

#include <cmath>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr const char* kOwner = "RotorSpeedFrequencyEstimatorParams";
}  // namespace

void RotorSpeedFrequencyEstimatorParams::validate() const {
  require_positive(kOwner, "ratio", ratio);
  require_nonnegative(kOwner, "time_constant", time_constant);
  require_positive(kOwner, "min_frequency", min_frequency);
  require_finite(kOwner, "max_frequency", max_frequency);
  if (!(max_frequency > min_frequency)) {
    throw_invalid_field(kOwner, "max_frequency", max_frequency,
                        "be > min_frequency (" + format_value(min_frequency) + ")");
  }
}

void RotorSpeedFrequencyEstimatorParams::validate_sampling(double dt) const {
  validate();
  require_positive("RotorSpeedFrequencyEstimator", "dt", dt);
}

RotorSpeedFrequencyEstimator::RotorSpeedFrequencyEstimator(
    const RotorSpeedFrequencyEstimatorParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate_sampling(dt);
  gain_ = params_.time_constant > 0.0 ? -std::expm1(-dt_ / params_.time_constant) : 1.0;
  reset();
}

void RotorSpeedFrequencyEstimator::reset() {
  started_ = false;
  filtered_ = 0.0;
  frequency_ = params_.min_frequency;
  in_range_ = false;
}

void RotorSpeedFrequencyEstimator::reset(double frequency) {
  if (!(std::isfinite(frequency) && frequency >= 0.0)) {
    throw_invalid_field("RotorSpeedFrequencyEstimator.reset", "frequency", frequency,
                        "be finite and >= 0");
  }
  started_ = true;
  filtered_ = frequency;
  in_range_ = filtered_ >= params_.min_frequency && filtered_ <= params_.max_frequency;
  frequency_ = std::fmin(std::fmax(filtered_, params_.min_frequency), params_.max_frequency);
}

double RotorSpeedFrequencyEstimator::update(const Eigen::Vector4d& rotor_speeds) {
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(rotor_speeds(i))) {
      throw_invalid_field("RotorSpeedFrequencyEstimator.update",
                          "rotor_speeds[" + std::to_string(i) + "]", rotor_speeds(i), "be finite");
    }
  }
  const double raw = params_.ratio * 0.25 * rotor_speeds.cwiseAbs().sum();
  if (!started_) {
    filtered_ = raw;
    started_ = true;
  } else {
    filtered_ += gain_ * (raw - filtered_);
  }
  in_range_ = filtered_ >= params_.min_frequency && filtered_ <= params_.max_frequency;
  frequency_ = std::fmin(std::fmax(filtered_, params_.min_frequency), params_.max_frequency);
  return frequency_;
}

}  // namespace quadrobust
