#include "quadrobust/environment/periodic_sampler.hpp"

#include "quadrobust/common/fast_sincos.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

PeriodicSampler::PeriodicSampler(const PeriodicDisturbance& disturbance, double spacing)
    : disturbance_(disturbance), spacing_(spacing) {
  require_positive("PeriodicSampler", "spacing", spacing);
  disturbance.validate_sampling(spacing);
  const std::size_t n = disturbance.series().size();
  fundamental_.resize(n);
  sin_.resize(n);
  cos_.resize(n);
  sin_step_.resize(n);
  cos_step_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    fundamental_[k] = disturbance.series()[k].fundamental;
    fast_sincos(fundamental_[k] * spacing, sin_step_[k], cos_step_[k]);
  }
  anchor();
}

void PeriodicSampler::anchor() {
  const double t = time();
  for (std::size_t k = 0; k < fundamental_.size(); ++k) fast_sincos(fundamental_[k] * t, sin_[k], cos_[k]);
  value_ = disturbance_.evaluate_at_phases(sin_.data(), cos_.data());
}

const Vector6d& PeriodicSampler::advance() {
  ++index_;
  if (index_ % kAnchorInterval == 0) {
    anchor();
    return value_;
  }
  for (std::size_t k = 0; k < fundamental_.size(); ++k) {
    const double s = sin_[k] * cos_step_[k] + cos_[k] * sin_step_[k];
    cos_[k] = cos_[k] * cos_step_[k] - sin_[k] * sin_step_[k];
    sin_[k] = s;
  }
  value_ = disturbance_.evaluate_at_phases(sin_.data(), cos_.data());
  return value_;
}

}  // namespace quadrobust
