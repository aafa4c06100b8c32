#include "quadrobust/sim/metrics.hpp"

#include <string>

#include "quadrobust/common/validation.hpp"
#include "quadrobust/sim/convex_hull.hpp"
#include "quadrobust/sim/metrics_accumulator.hpp"

namespace quadrobust {

double convex_hull_area(const Eigen::Ref<const Eigen::VectorXd>& x,
                        const Eigen::Ref<const Eigen::VectorXd>& y) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("convex_hull_area: x has " + std::to_string(x.size()) +
                                " points and y " + std::to_string(y.size()) +
                                "; they must have the same length");
  }
  StreamingConvexHull hull;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x(i)) || !std::isfinite(y(i))) {
      throw std::invalid_argument("convex_hull_area: point " + std::to_string(i) + " (" +
                                  format_value(x(i)) + ", " + format_value(y(i)) +
                                  ") must be finite");
    }
    hull.add(x(i), y(i));
  }
  return hull.area();
}

RunMetrics compute_metrics(const SimulationLog& log, double window_start) {
  require_finite("compute_metrics", "window_start", window_start);
  if (log.rows() != log.steps) {
    throw std::invalid_argument(
        "compute_metrics: this log keeps " +
        (log.rows() == 0 ? std::string("no series (Scenario.log_series = False)")
                         : "every " + std::to_string(log.log_every) + "th step (Scenario.log_every)") +
        "; metrics over another window than the run's own (Scenario.metrics_window_start = " +
        format_value(log.metrics.window_start) +
        " s) need the full-rate series: rerun with log_every = 1 and log_series = True, or set "
        "metrics_window_start before the run");
  }
  MetricsAccumulator acc(window_start, log.hover_reference);
  for (long k = 0; k < log.rows(); ++k) {
    acc.add(log.time(k), log.position.row(k).transpose(), log.reference_position.row(k).transpose(),
            log.euler.row(k).transpose(), log.euler_reference.row(k).transpose());
  }
  if (acc.samples() == 0) {
    throw std::invalid_argument("compute_metrics: no samples at t >= window_start (" +
                                format_value(window_start) + " s); the run has " +
                                std::to_string(log.steps) + " steps (" +
                                format_value(static_cast<double>(log.steps) * log.dt) + " s)");
  }
  return acc.result();
}

RunMetrics run_metrics(const SimulationLog& log) {
  if (log.metrics.samples == 0) {
    throw std::invalid_argument("run metrics: no samples at t >= Scenario.metrics_window_start (" +
                                format_value(log.metrics.window_start) + " s); the run has " +
                                std::to_string(log.steps) + " steps (" +
                                format_value(static_cast<double>(log.steps) * log.dt) + " s)" +
                                (log.diverged ? ", it " + log.message : std::string()));
  }
  return log.metrics;
}

}  // namespace quadrobust
