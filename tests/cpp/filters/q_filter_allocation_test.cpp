// QFilter::update, reset and the steady-state paths allocate nothing. This file
// replaces (counting_allocator.hpp) the global operator new/delete of the filters test executable with
// counting versions (one executable per test area, so no other area is affected).
#include <gtest/gtest.h>

#include <cmath>

#include "counting_allocator.hpp"
#include "quadrobust/filters/q_filter.hpp"

namespace {
using quadrobust::testing::g_allocations;
}  // namespace

namespace quadrobust {
namespace {

TEST(QFilterAllocation, UpdateAndResetAllocateNothing) {
  QFilterParams thesis;
  thesis.n_bandpass = 5;
  QFilterParams notch = thesis;
  notch.kind = QFilterKind::notch;
  QFilterParams binomial;
  binomial.kind = QFilterKind::binomial;
  binomial.order = 4;
  for (const QFilterParams& p : {thesis, notch, binomial}) {
    for (bool derivative : {false, true}) {
      QFilter q(p, 1e-3, derivative);  // construction may allocate
      double sink = 0.0;
      const long before = g_allocations.load();
      for (int n = 0; n < 10000; ++n) sink += q.update(std::sin(0.01 * n));
      q.reset(1.0);
      sink += q.update(1.0);
      q.reset();
      EXPECT_EQ(g_allocations.load(), before) << to_string(p.kind) << " derivative " << derivative;
      EXPECT_TRUE(std::isfinite(sink));
    }
  }
}

}  // namespace
}  // namespace quadrobust
