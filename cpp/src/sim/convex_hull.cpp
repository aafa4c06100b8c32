#include "quadrobust/sim/convex_hull.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "quadrobust/common/validation.hpp"

namespace quadrobust {

namespace {

using Point = StreamingConvexHull::Point;

/// > 0 when o -> a -> b turns counter-clockwise.
double cross(const Point& o, const Point& a, const Point& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

double shoelace_area(const std::vector<Point>& hull) {
  double twice_area = 0.0;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Point& a = hull[i];
    const Point& b = hull[(i + 1) % hull.size()];
    twice_area += a.x * b.y - b.x * a.y;
  }
  return 0.5 * std::abs(twice_area);
}

}  // namespace

StreamingConvexHull::StreamingConvexHull(std::size_t buffer, std::size_t hull_reserve)
    : buffer_(std::max<std::size_t>(buffer, 1)) {
  hull_.reserve(hull_reserve);
  pending_.reserve(buffer_);
  work_.reserve(buffer_ + hull_reserve);
}

void StreamingConvexHull::add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) {
    throw std::invalid_argument("StreamingConvexHull.add: the point (" + format_value(x) + ", " +
                                format_value(y) + ") must be finite");
  }
  const Point p{x, y};
  if (inside_filter(p)) return;
  pending_.push_back(p);
  if (pending_.size() >= buffer_) merge();
}

void StreamingConvexHull::monotone_chain(std::vector<Point>& points, std::vector<Point>& hull) {
  std::sort(points.begin(), points.end());
  points.erase(std::unique(points.begin(), points.end()), points.end());
  hull.clear();
  if (points.size() < 3) {
    hull = points;
    return;
  }
  hull.resize(2 * points.size());
  std::size_t k = 0;
  for (const Point& q : points) {  // lower hull
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], q) <= 0) --k;
    hull[k++] = q;
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {  // upper hull
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);  // the last point is the first again
}

void StreamingConvexHull::merge() {
  if (pending_.empty()) return;
  work_.assign(hull_.begin(), hull_.end());
  work_.insert(work_.end(), pending_.begin(), pending_.end());
  pending_.clear();
  monotone_chain(work_, hull_);
  update_filter();
}

void StreamingConvexHull::update_filter() {
  // The hull's extreme vertices along +-x, +-y, +-(x + y), +-(x - y), in the hull's own
  // (counter-clockwise) order: a convex polygon inside the hull.
  filter_size_ = 0;
  if (hull_.size() < 3) return;
  std::array<std::size_t, 8> best{};
  std::array<double, 8> score;
  score.fill(-INFINITY);
  for (std::size_t i = 0; i < hull_.size(); ++i) {
    const Point& p = hull_[i];
    const double s[8] = {p.x, -p.x, p.y, -p.y, p.x + p.y, -p.x - p.y, p.x - p.y, p.y - p.x};
    for (std::size_t d = 0; d < 8; ++d) {
      if (s[d] > score[d]) {
        score[d] = s[d];
        best[d] = i;
      }
    }
  }
  std::sort(best.begin(), best.end());
  const auto end = std::unique(best.begin(), best.end());
  for (auto it = best.begin(); it != end; ++it) filter_[static_cast<std::size_t>(filter_size_++)] = hull_[*it];
  if (filter_size_ < 3) filter_size_ = 0;
}

bool StreamingConvexHull::inside_filter(const Point& p) const {
  if (filter_size_ == 0) return false;
  for (int i = 0; i < filter_size_; ++i) {
    const Point& a = filter_[static_cast<std::size_t>(i)];
    const Point& b = filter_[static_cast<std::size_t>((i + 1) % filter_size_)];
    if (cross(a, b, p) < 0) return false;  // strictly right of a counter-clockwise edge
  }
  return true;  // inside or on the polygon, so inside or on the hull
}

double StreamingConvexHull::area() const {
  std::vector<Point> points(hull_);
  points.insert(points.end(), pending_.begin(), pending_.end());
  std::vector<Point> hull;
  monotone_chain(points, hull);
  return hull.size() < 3 ? 0.0 : shoelace_area(hull);
}

std::size_t StreamingConvexHull::vertices() const {
  std::vector<Point> points(hull_);
  points.insert(points.end(), pending_.begin(), pending_.end());
  std::vector<Point> hull;
  monotone_chain(points, hull);
  return hull.size();
}

}  // namespace quadrobust
