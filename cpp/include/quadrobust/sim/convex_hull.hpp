#pragma once
// The convex hull of a stream of points in the plane, kept exactly, for the hover
// "area" metric (sim/metrics.hpp) computed inside the closed loop.
//
// Exact but cheap per point: a new point inside the polygon spanned by the current
// hull's extreme points in eight directions (a sub-polygon of the hull, so such a point
// cannot change it) is dropped after at most eight cross products; the others wait in a
// fixed buffer that is merged with the hull by Andrew's monotone chain when it is full
// and when the area is asked for. The result is the hull of every point added, whatever
// the order or the buffer size, and the area is summed from its lexicographically
// smallest vertex, so a batch of points and the same points streamed give the same bits.
//
// The hull of a hover track has a few hundred vertices at most; after construction
// nothing is allocated until the hull outgrows its reserve (it still comes out right,
// only then a vector grows). Non-finite points are rejected (they have no order).

#include <array>
#include <cstddef>
#include <vector>

namespace quadrobust {

class StreamingConvexHull {
 public:
  /// `buffer` points wait between merges; `hull_reserve` vertices are reserved.
  explicit StreamingConvexHull(std::size_t buffer = 4096, std::size_t hull_reserve = 4096);

  /// Throws std::invalid_argument for a non-finite coordinate.
  void add(double x, double y);
  /// Area of the hull of every point added [units^2]; 0 for fewer than 3 distinct,
  /// non-collinear points.
  double area() const;
  /// Vertices of the hull so far (after merging what waits), counter-clockwise.
  std::size_t vertices() const;

  struct Point {
    double x, y;
    bool operator<(const Point& o) const { return x < o.x || (x == o.x && y < o.y); }
    bool operator==(const Point& o) const { return x == o.x && y == o.y; }
  };

 private:
  void merge();                      ///< hull := hull(hull + pending); pending emptied
  void update_filter();              ///< the extreme-point polygon of the current hull
  bool inside_filter(const Point& p) const;
  /// Hull of `points` (sorted and deduplicated in place) into `hull`, counter-clockwise
  /// from the smallest point, collinear points dropped.
  static void monotone_chain(std::vector<Point>& points, std::vector<Point>& hull);

  std::size_t buffer_;
  std::vector<Point> hull_;
  std::vector<Point> pending_;
  std::vector<Point> work_;
  std::array<Point, 8> filter_{};
  int filter_size_ = 0;
};

}  // namespace quadrobust
