#pragma once
// Replaces the global operator new/delete of one test executable with counting
// versions, so a test can assert that a hot-loop call allocates nothing. Include it in
// exactly ONE source file of an area's executable (the replacement is program-wide;
// each area is its own executable, so the other areas are unaffected).

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace quadrobust::testing {
inline std::atomic<long> g_allocations{0};

/// operator new calls so far in this executable.
inline long allocation_count() { return g_allocations.load(std::memory_order_relaxed); }

inline void* counted_alloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace quadrobust::testing

void* operator new(std::size_t n) { return quadrobust::testing::counted_alloc(n); }
void* operator new[](std::size_t n) { return quadrobust::testing::counted_alloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

// The hook itself works in every executable that includes it.
TEST(CountingAllocator, SeesAllocations) {
  const long before = quadrobust::testing::allocation_count();
  auto* v = new double[3];
  delete[] v;
  EXPECT_GT(quadrobust::testing::allocation_count(), before);
}
