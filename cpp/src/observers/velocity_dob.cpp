#include "quadrobust/observers/velocity_dob.hpp"

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
Eigen::Vector3d checked_inverse(const Eigen::Vector3d& inertia) {
  require_positive("VelocityDob", "nominal_inertia", inertia);
  return inertia.cwiseInverse();
}
}  // namespace

VelocityDob::VelocityDob(const QFilterParams& q, const Eigen::Vector3d& nominal_inertia, double dt)
    : rate_path_{QFilter(q, dt, true), QFilter(q, dt, true), QFilter(q, dt, true)},
      input_path_{QFilter(q, dt), QFilter(q, dt), QFilter(q, dt)},
      inv_inertia_(checked_inverse(nominal_inertia)) {}

Eigen::Vector3d VelocityDob::update(const Eigen::Vector3d& measured_rates,
                                    const Eigen::Vector3d& applied_torque,
                                    const Eigen::Vector3d& gamma) {
  for (std::size_t i = 0; i < 3; ++i) {
    const int k = static_cast<int>(i);
    const double nominal_acceleration = applied_torque(k) * inv_inertia_(k) + gamma(k);
    estimate_(k) = rate_path_[i].update(measured_rates(k)) - input_path_[i].update(nominal_acceleration);
  }
  return estimate_;
}

void VelocityDob::reset(const Eigen::Vector3d& rates, const Eigen::Vector3d& estimate) {
  // At rest with constant rates the derivative path reads 0, so the input path must
  // hold -estimate for the output to be `estimate`.
  for (std::size_t i = 0; i < 3; ++i) {
    const int k = static_cast<int>(i);
    rate_path_[i].reset(rates(k));
    input_path_[i].reset(-estimate(k));
  }
  estimate_ = estimate;
}

}  // namespace quadrobust
