#include "quadrobust/sim/metrics_accumulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "quadrobust/common/angles.hpp"
#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kDeg = 180.0 / M_PI;
// chi-square quantile, 2 degrees of freedom, 95 %: -2 ln(0.05)
constexpr double kChi2Two95 = 5.991464547107979;
}  // namespace

MetricsAccumulator::MetricsAccumulator(double window_start, bool xy_area)
    : window_start_(window_start), xy_area_(xy_area), hull_(xy_area ? 2048 : 1, xy_area ? 4096 : 0) {
  require_finite("MetricsAccumulator", "window_start", window_start);
}

void MetricsAccumulator::add_in_window(const Eigen::Vector3d& position,
                                       const Eigen::Vector3d& reference_position,
                                       const Eigen::Vector3d& euler,
                                       const Eigen::Vector3d& euler_reference) {
  ++samples_;
  std::array<double, 6> e;
  for (int i = 0; i < 3; ++i) {
    e[static_cast<std::size_t>(i)] = reference_position(i) - position(i);
    double a = euler_reference(i) - euler(i);
    if (i == 2) a = wrap_angle(a);  // yaw error in (-180, 180] deg
    e[static_cast<std::size_t>(3 + i)] = a * kDeg;
  }
  for (std::size_t i = 0; i < 6; ++i) {
    sum_sq_[i] += e[i] * e[i];
    max_[i] = std::max(max_[i], std::abs(e[i]));
  }
  if (xy_area_) {
    // Sums of the offsets from the window's first point: no division per sample, and no
    // cancellation wherever the hover point is.
    if (samples_ == 1) {
      origin_x_ = position.x();
      origin_y_ = position.y();
    }
    const double x = position.x() - origin_x_, y = position.y() - origin_y_;
    sum_x_ += x;
    sum_y_ += y;
    sum_xx_ += x * x;
    sum_yy_ += y * y;
    sum_xy_ += x * y;
    hull_.add(position.x(), position.y());
  }
}

RunMetrics MetricsAccumulator::result() const {
  RunMetrics m;
  m.window_start = window_start_;
  m.samples = samples_;
  m.max = max_;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < 6; ++i) {
    m.rms[i] = samples_ > 0 ? std::sqrt(sum_sq_[i] / static_cast<double>(samples_)) : nan;
    if (samples_ == 0) m.max[i] = nan;
  }
  if (!xy_area_ || samples_ == 0) {
    m.xy_hull_area = nan;
    m.xy_ellipse_area = nan;
    return m;
  }
  m.xy_hull_area = hull_.area();
  m.xy_ellipse_area = 0.0;
  if (samples_ >= 2) {
    const double n = static_cast<double>(samples_), n1 = n - 1.0;
    const double sxx = (sum_xx_ - sum_x_ * sum_x_ / n) / n1;
    const double syy = (sum_yy_ - sum_y_ * sum_y_ / n) / n1;
    const double sxy = (sum_xy_ - sum_x_ * sum_y_ / n) / n1;
    m.xy_ellipse_area = M_PI * kChi2Two95 * std::sqrt(std::max(0.0, sxx * syy - sxy * sxy));
  }
  return m;
}

}  // namespace quadrobust
