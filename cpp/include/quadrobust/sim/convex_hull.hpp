#pragma once
// The convex hull of a stream of points in the plane, kept exactly, for the hover
// "area" metric (sim/metrics.hpp) computed inside the closed loop.
//
// Exact but cheap per point. A new point inside the current hull cannot change it and is
// dropped; the inside test walks the fan of triangles from the hull's first vertex,
// starting at the triangle the previous point fell in, and a track sampled at 1 kHz
// rarely leaves its triangle between samples, so the test is a handful of cross products.
// The other points wait in a buffer that is merged with the hull by Andrew's monotone
// chain when it is full and when the area is asked for. Dropped points lie inside the
// hull of the kept ones, so the result is the hull of every point added, whatever the
// order or the buffer size; the area is summed from the hull's lexicographically
// smallest vertex, so a batch of points and the same points streamed give the same bits.
//
// The hull of a hover track has a few hundred vertices at most; after construction
// nothing is allocated until the hull outgrows its reserve (it still comes out right,
// only then a vector grows). Non-finite points are rejected (they have no order).

#include <cstddef>
#include <vector>

namespace quadrobust {

class StreamingConvexHull {
 public:
  /// `buffer` points wait between merges; `hull_reserve` vertices are reserved.
  explicit StreamingConvexHull(std::size_t buffer = 2048, std::size_t hull_reserve = 4096);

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
  void merge();  ///< hull := hull(hull + pending); pending emptied
  /// p inside or on the hull (false while the hull has no area).
  bool inside(const Point& p);
  /// Hull of `points` (sorted and deduplicated in place) into `hull`, counter-clockwise
  /// from the smallest point, collinear points dropped.
  static void monotone_chain(std::vector<Point>& points, std::vector<Point>& hull);
  /// The same for points already in lexicographic order (duplicates allowed).
  static void monotone_chain_sorted(std::vector<Point>& points, std::vector<Point>& hull);

  std::size_t buffer_;
  std::vector<Point> hull_;
  std::vector<Point> pending_;
  std::vector<Point> work_;    ///< the hull's vertices in lexicographic order (merge scratch)
  std::vector<Point> merged_;  ///< those and the waiting points, merged (merge scratch)
  std::size_t wedge_ = 1;  ///< fan triangle (hull_[0], hull_[i], hull_[i+1]) of the last test
};

}  // namespace quadrobust
