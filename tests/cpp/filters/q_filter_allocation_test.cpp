// QFilter::update, reset and the steady-state paths allocate nothing. This file
// replaces the global operator new/delete of the filters test executable with
// counting versions (one executable per test area, so no other area is affected).
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "quadrobust/filters/q_filter.hpp"

namespace {
std::atomic<long> g_allocations{0};

void* counted_alloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted_alloc(n); }
void* operator new[](std::size_t n) { return counted_alloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace quadrobust {
namespace {

TEST(QFilterAllocation, CounterSeesAllocations) {
  const long before = g_allocations.load();
  auto* v = new double[3];
  delete[] v;
  EXPECT_GT(g_allocations.load(), before);  // the hook works
}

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
