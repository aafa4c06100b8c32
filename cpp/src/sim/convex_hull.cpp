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
  work_.reserve(hull_reserve);
  merged_.reserve(buffer_ + hull_reserve);
}

void StreamingConvexHull::add(double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) {
    throw std::invalid_argument("StreamingConvexHull.add: the point (" + format_value(x) + ", " +
                                format_value(y) + ") must be finite");
  }
  const Point p{x, y};
  if (inside(p)) return;
  pending_.push_back(p);
  if (pending_.size() >= buffer_) merge();
}

bool StreamingConvexHull::inside(const Point& p) {
  const std::size_t n = hull_.size();
  if (n < 3) return false;
  const Point& o = hull_[0];
  // Outside the angle the polygon spans at its first vertex: outside.
  if (cross(o, hull_[1], p) < 0 || cross(o, hull_[n - 1], p) > 0) return false;
  // The fan triangle (o, hull_[i], hull_[i+1]) whose angle holds p, walked to from the last one.
  std::size_t i = wedge_;
  while (i > 1 && cross(o, hull_[i], p) < 0) --i;
  while (i + 2 < n && cross(o, hull_[i + 1], p) > 0) ++i;
  wedge_ = i;
  return cross(hull_[i], hull_[i + 1], p) >= 0;  // on the inner side of the hull's edge
}

void StreamingConvexHull::monotone_chain(std::vector<Point>& points, std::vector<Point>& hull) {
  std::sort(points.begin(), points.end());
  monotone_chain_sorted(points, hull);
}

void StreamingConvexHull::monotone_chain_sorted(std::vector<Point>& points, std::vector<Point>& hull) {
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
  // The hull's vertices in lexicographic order without a sort: counter-clockwise from the
  // smallest, they rise along the lower chain to the largest and fall back along the upper
  // one, so the two chains are merged. Only the waiting points are sorted.
  std::sort(pending_.begin(), pending_.end());
  std::size_t top = 0;  // the largest vertex ends the lower chain
  for (std::size_t i = 1; i < hull_.size(); ++i) {
    if (hull_[top] < hull_[i]) top = i;
  }
  work_.clear();
  if (!hull_.empty()) {
    std::size_t lo = 0, hi = hull_.size();  // lower chain [0, top], upper chain reversed (top, n)
    while (lo <= top || hi > top + 1) {
      const bool take_lower = hi <= top + 1 || (lo <= top && hull_[lo] < hull_[hi - 1]);
      work_.push_back(take_lower ? hull_[lo++] : hull_[--hi]);
    }
  }
  merged_.resize(work_.size() + pending_.size());  // within its reserve: no allocation
  std::merge(work_.begin(), work_.end(), pending_.begin(), pending_.end(), merged_.begin());
  pending_.clear();
  monotone_chain_sorted(merged_, hull_);
  wedge_ = 1;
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
