// The streaming convex hull against geometry with known areas and against the batch
// hull of the same points, whatever the buffer size and order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "expect_invalid.hpp"
#include "quadrobust/sim/convex_hull.hpp"
#include "quadrobust/sim/metrics.hpp"

namespace quadrobust {
namespace {

TEST(StreamingConvexHull, KnownAreas) {
  StreamingConvexHull square;
  for (double x : {0.0, 1.0}) {
    for (double y : {0.0, 1.0}) square.add(x, y);
  }
  square.add(0.5, 0.5);  // inside
  square.add(1.0, 0.5);  // on an edge
  EXPECT_DOUBLE_EQ(square.area(), 1.0);
  EXPECT_EQ(square.vertices(), 4u);

  // 10 000 points on a circle of radius 2: the regular 10 000-gon's area.
  StreamingConvexHull circle(64);
  const int n = 10000;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    circle.add(2.0 * std::cos(a), 2.0 * std::sin(a));
  }
  EXPECT_NEAR(circle.area(), 0.5 * n * 4.0 * std::sin(2.0 * M_PI / n), 1e-9);

  StreamingConvexHull line;
  for (int i = 0; i < 100; ++i) line.add(i, 2.0 * i);  // collinear: no area
  EXPECT_EQ(line.area(), 0.0);
  StreamingConvexHull two;
  two.add(1.0, 1.0);
  two.add(1.0, 1.0);
  two.add(2.0, 3.0);
  EXPECT_EQ(two.area(), 0.0);
}

TEST(StreamingConvexHull, SameHullForAnyBufferAndOrder) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  std::vector<std::pair<double, double>> walk;  // a random walk, like a hover track
  double x = 0.0, y = 0.0;
  for (int i = 0; i < 20000; ++i) {
    x += 1e-3 * normal(rng);
    y += 1e-3 * normal(rng);
    walk.emplace_back(x, y);
  }
  StreamingConvexHull one_batch(walk.size() + 1);
  for (const auto& p : walk) one_batch.add(p.first, p.second);
  const double reference = one_batch.area();
  ASSERT_GT(reference, 0.0);
  for (std::size_t buffer : {std::size_t{1}, std::size_t{7}, std::size_t{512}, std::size_t{4096}}) {
    StreamingConvexHull streamed(buffer);
    for (const auto& p : walk) streamed.add(p.first, p.second);
    EXPECT_EQ(streamed.area(), reference) << buffer;
    EXPECT_EQ(streamed.vertices(), one_batch.vertices()) << buffer;
  }
  std::shuffle(walk.begin(), walk.end(), rng);
  StreamingConvexHull shuffled(256);
  for (const auto& p : walk) shuffled.add(p.first, p.second);
  EXPECT_NEAR(shuffled.area(), reference, 1e-15 * reference);
}

TEST(StreamingConvexHull, RejectsNonFinitePoints) {
  StreamingConvexHull hull;
  EXPECT_INVALID(hull.add(NAN, 0.0), "finite");
  EXPECT_INVALID(hull.add(0.0, INFINITY), "finite");
}

TEST(ConvexHullArea, ChecksItsArguments) {
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, 0.0, 1.0);
  const Eigen::VectorXd y = Eigen::VectorXd::Zero(4);
  EXPECT_INVALID(convex_hull_area(x, y), "same length");
  Eigen::VectorXd bad = Eigen::VectorXd::LinSpaced(5, 0.0, 1.0);
  bad(2) = NAN;
  EXPECT_INVALID(convex_hull_area(x, bad), "point 2");
}

}  // namespace
}  // namespace quadrobust
