#include "quadrobust/observers/frequency_lock_detector.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr const char* kOwner = "FrequencyLockDetectorParams";
}  // namespace

void FrequencyLockDetectorParams::validate() const {
  require_positive(kOwner, "window_time", window_time);
  require_in_range(kOwner, "lock_ratio", lock_ratio, 0.0, 1.0);
  require_in_range(kOwner, "unlock_ratio", unlock_ratio, 0.0, 1.0);
  if (!(unlock_ratio < lock_ratio)) {
    throw_invalid_field(kOwner, "unlock_ratio", unlock_ratio,
                        "be < lock_ratio (" + format_value(lock_ratio) +
                            ") so the hysteresis band is not empty");
  }
  require_nonnegative(kOwner, "min_input_power", min_input_power);
}

void FrequencyLockDetectorParams::validate_sampling(double dt) const {
  validate();
  require_positive("FrequencyLockDetector", "dt", dt);
}

FrequencyLockDetector::FrequencyLockDetector(const FrequencyLockDetectorParams& params, double dt)
    : params_(params), dt_(dt) {
  params_.validate_sampling(dt);
  decay_ = std::exp(-dt / params_.window_time);
  const double samples = std::ceil(params_.window_time / dt - 1e-9);
  warmup_samples_ = samples < 1.0 ? 1L : static_cast<long>(std::fmin(samples, 1e15));
}

bool FrequencyLockDetector::update(double input_square, double residual_square) {
  if (!(std::isfinite(input_square) && input_square >= 0.0)) {
    throw_invalid_field("FrequencyLockDetector.update", "input_square", input_square,
                        "be finite and >= 0");
  }
  if (!(std::isfinite(residual_square) && residual_square >= 0.0)) {
    throw_invalid_field("FrequencyLockDetector.update", "residual_square", residual_square,
                        "be finite and >= 0");
  }
  const double gain = 1.0 - decay_;
  input_average_ += gain * (input_square - input_average_);
  residual_average_ += gain * (residual_square - residual_average_);
  if (samples_ < warmup_samples_) ++samples_;
  // decay^n for the bias correction; once below rounding it is 0 for good (and never
  // sinks into denormals, whose arithmetic is slow).
  if (decay_power_ != 0.0) {
    decay_power_ *= decay_;
    if (decay_power_ < 1e-17) decay_power_ = 0.0;
  }
  // The same bias factor scales both averages, so it cancels in the ratio.
  ratio_ = input_average_ > 0.0 ? 1.0 - residual_average_ / input_average_ : 0.0;
  const bool warm = samples_ >= warmup_samples_;
  const bool signal_present = input_power() > params_.min_input_power;
  if (!warm || !signal_present) {
    locked_ = false;
  } else if (locked_) {
    locked_ = ratio_ >= params_.unlock_ratio;
  } else {
    locked_ = ratio_ >= params_.lock_ratio;
  }
  return locked_;
}

void FrequencyLockDetector::reset() {
  samples_ = 0;
  decay_power_ = 1.0;
  input_average_ = 0.0;
  residual_average_ = 0.0;
  ratio_ = 0.0;
  locked_ = false;
}

double FrequencyLockDetector::input_power() const {
  const double weight = 1.0 - decay_power_;
  return weight > 0.0 ? input_average_ / weight : 0.0;
}

double FrequencyLockDetector::residual_power() const {
  const double weight = 1.0 - decay_power_;
  return weight > 0.0 ? residual_average_ / weight : 0.0;
}

}  // namespace quadrobust
