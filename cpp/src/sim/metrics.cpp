#include "quadrobust/sim/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {
constexpr double kDeg = 180.0 / M_PI;
// chi-square quantile, 2 degrees of freedom, 95 %: -2 ln(0.05)
constexpr double kChi2Two95 = 5.991464547107979;
}  // namespace

double convex_hull_area(const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::Ref<const Eigen::VectorXd>& y) {
  // Andrew's monotone chain, then the shoelace formula.
  std::vector<std::pair<double, double>> p(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i) p[static_cast<std::size_t>(i)] = {x(i), y(i)};
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return 0.0;
  auto cross = [](const auto& o, const auto& a, const auto& b) {
    return (a.first - o.first) * (b.second - o.second) - (a.second - o.second) * (b.first - o.first);
  };
  std::vector<std::pair<double, double>> hull(2 * p.size());
  std::size_t k = 0;
  for (const auto& q : p) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], q) <= 0) --k;
    hull[k++] = q;
  }
  for (std::size_t i = p.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  hull.resize(k - 1);
  double twice_area = 0.0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const auto& a = hull[i];
    const auto& b = hull[(i + 1) % hull.size()];
    twice_area += a.first * b.second - b.first * a.second;
  }
  return 0.5 * std::abs(twice_area);
}

RunMetrics compute_metrics(const SimulationLog& log, double window_start) {
  require_finite("compute_metrics", "window_start", window_start);
  long first = 0;
  while (first < log.steps && log.time(first) < window_start) ++first;
  const long n = log.steps - first;
  if (n <= 0) {
    throw std::invalid_argument("compute_metrics: no samples at t >= window_start (" +
                                format_value(window_start) + " s); the run has " +
                                std::to_string(log.steps) + " steps");
  }
  RunMetrics m;
  m.window_start = window_start;
  m.samples = n;
  std::array<double, 6> sum_sq{};
  for (long k = first; k < log.steps; ++k) {
    std::array<double, 6> e{};
    for (int i = 0; i < 3; ++i) {
      e[static_cast<std::size_t>(i)] = log.reference_position(k, i) - log.position(k, i);
      double a = log.euler_reference(k, i) - log.euler(k, i);
      if (i == 2) a = std::remainder(a, 2.0 * M_PI);
      e[static_cast<std::size_t>(3 + i)] = a * kDeg;
    }
    for (std::size_t i = 0; i < 6; ++i) {
      sum_sq[i] += e[i] * e[i];
      m.max[i] = std::max(m.max[i], std::abs(e[i]));
    }
  }
  for (std::size_t i = 0; i < 6; ++i) m.rms[i] = std::sqrt(sum_sq[i] / static_cast<double>(n));

  const Eigen::VectorXd x = log.position.col(0).segment(first, n);
  const Eigen::VectorXd y = log.position.col(1).segment(first, n);
  m.xy_hull_area = convex_hull_area(x, y);
  if (n >= 2) {
    const double mx = x.mean(), my = y.mean();
    const double sxx = (x.array() - mx).square().sum() / static_cast<double>(n - 1);
    const double syy = (y.array() - my).square().sum() / static_cast<double>(n - 1);
    const double sxy = ((x.array() - mx) * (y.array() - my)).sum() / static_cast<double>(n - 1);
    m.xy_ellipse_area = M_PI * kChi2Two95 * std::sqrt(std::max(0.0, sxx * syy - sxy * sxy));
  }
  return m;
}

}  // namespace quadrobust
