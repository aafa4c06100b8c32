#include "quadrobust/observers/acceleration_dob.hpp"

namespace quadrobust {

AccelerationDob::AccelerationDob(const QFilterParams& q, double dt)
    : filters_{QFilter(q, dt), QFilter(q, dt), QFilter(q, dt)} {}

Eigen::Vector3d AccelerationDob::update(const Eigen::Vector3d& measured_acceleration,
                                        const Eigen::Vector3d& applied_virtual_control) {
  for (int i = 0; i < 3; ++i) {
    estimate_(i) = filters_[static_cast<std::size_t>(i)].update(measured_acceleration(i) -
                                                                applied_virtual_control(i));
  }
  return estimate_;
}

void AccelerationDob::retune(double fundamental) {
  // The three filters share one design: if the first accepts w0 the others do too (and a
  // throw from the first leaves all three as they were).
  for (QFilter& filter : filters_) filter.retune(fundamental);
}

void AccelerationDob::reset(const Eigen::Vector3d& estimate) {
  for (int i = 0; i < 3; ++i) filters_[static_cast<std::size_t>(i)].reset(estimate(i));
  estimate_ = estimate;
}

}  // namespace quadrobust
