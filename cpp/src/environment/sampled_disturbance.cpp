#include "quadrobust/environment/sampled_disturbance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr const char* kOwner = "SampledDisturbanceParams";
}

void SampledDisturbanceParams::validate() const {
  const Eigen::Index n = time.size();
  if (values.rows() != n) {
    throw std::invalid_argument(std::string(kOwner) + ".values has " + std::to_string(values.rows()) +
                                " rows; it must have one per entry of time (" + std::to_string(n) + ")");
  }
  if (n == 0) return;
  if (n < 2) {
    throw std::invalid_argument(std::string(kOwner) +
                                ".time has 1 sample; it needs 0 (no sampled disturbance) or at least 2");
  }
  if (n > kMaxSamples) {
    throw_invalid_field(kOwner, "time.size()", static_cast<double>(n),
                        "be at most " + format_value(static_cast<double>(kMaxSamples)));
  }
  // The names of the fields are formatted only for the sample that fails: a recording of
  // 10^5 samples is checked in well under a millisecond.
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(time(i))) require_finite(kOwner, "time[" + std::to_string(i) + "]", time(i));
    if (i > 0 && !(time(i) > time(i - 1))) {
      throw_invalid_field(kOwner, "time[" + std::to_string(i) + "]", time(i),
                          "be > time[" + std::to_string(i - 1) + "] (" + format_value(time(i - 1)) +
                              "): the times must increase strictly");
    }
    for (int c = 0; c < 6; ++c) {
      if (!std::isfinite(values(i, c))) {
        require_finite(kOwner, "values[" + std::to_string(i) + ", " + std::to_string(c) + "]", values(i, c));
      }
    }
  }
}

SampledDisturbance::SampledDisturbance(const SampledDisturbanceParams& params) : params_(params) {
  params_.validate();
}

Vector6d SampledDisturbance::at(double t) {
  const Eigen::Index n = params_.time.size();
  if (n == 0 || !(t >= params_.time(0)) || !(t <= params_.time(n - 1))) return Vector6d::Zero();
  const double* times = params_.time.data();
  // The loop asks at increasing times: stay in (or step past) the cursor's interval.
  if (!(t >= times[cursor_])) cursor_ = 0;
  while (cursor_ + 2 < n && t > times[cursor_ + 1]) {
    ++cursor_;
    if (cursor_ + 2 < n && t > times[cursor_ + 8 < n ? cursor_ + 8 : n - 1]) {
      // far ahead: binary search instead of walking
      cursor_ = std::upper_bound(times + cursor_, times + n, t) - times - 1;
      cursor_ = std::min(cursor_, n - 2);
      break;
    }
  }
  const double t0 = times[cursor_], t1 = times[cursor_ + 1];
  const double w = (t - t0) / (t1 - t0);
  // v0 + w (v1 - v0): exactly v0 at the left sample and wherever the two samples agree
  // (a constant stretch stays constant to the bit).
  const auto v0 = params_.values.row(cursor_).transpose();
  const auto v1 = params_.values.row(cursor_ + 1).transpose();
  return v0 + w * (v1 - v0);
}

}  // namespace quadrobust
