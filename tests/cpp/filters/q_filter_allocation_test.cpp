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

TEST(QFilterAllocation, RetuneSequencesAllocateNothing) {
  // Thesis (its order changes on the way: 2 sigma = 30 merges corners at w0 = 15), notch,
  // Q and s Q, including a filter copied from the design cache's prototype and a user's
  // copy of that (capacity must survive both copies).
  QFilterParams thesis;
  thesis.n_bandpass = 5;
  thesis.bandwidth = 30.0;
  thesis.lower_corner_floor = 1.0;
  QFilterParams notch;
  notch.kind = QFilterKind::notch;
  notch.n_bandpass = 5;
  notch.bandwidth = 10.0;
  QFilterParams wide = thesis;
  wide.n_bandpass = 20;
  wide.fundamental = 7.0;
  wide.bandwidth = 10.0;
  wide.lower_corner_floor = 0.5;
  const double sequence[] = {15.5, 15.0, 7.5, 14.0, 15.0, 22.0, 12.0, 15.0};
  for (const QFilterParams& p : {thesis, notch, wide}) {
    for (bool derivative : {false, true}) {
      QFilter designed(p, 1e-3, derivative);
      QFilter cached(p, 1e-3, derivative);  // a cache hit (cache on by default)
      QFilter copied = cached;
      for (QFilter* q : {&designed, &cached, &copied}) {
        double sink = 0.0;
        const long before = g_allocations.load();
        for (int round = 0; round < 3; ++round) {
          for (double w0 : sequence) {
            q->retune(w0 * p.fundamental / 15.0);
            for (int n = 0; n < 10; ++n) sink += q->update(std::sin(0.01 * n));
          }
        }
        EXPECT_EQ(g_allocations.load(), before) << to_string(p.kind) << " derivative " << derivative;
        EXPECT_TRUE(std::isfinite(sink));
      }
    }
  }
}

}  // namespace
}  // namespace quadrobust
