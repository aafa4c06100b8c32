#pragma once
// Counts the heap allocations of one test executable, so a test can assert that a
// hot-loop call allocates nothing. Include it in exactly ONE source file of an area's
// executable (the hook is program-wide; each area is its own executable, so the other
// areas are unaffected). Another file of the same executable reads the count with
// `#define QUADROBUST_ALLOCATION_COUNT_ONLY` before the include (the counter, no hook).
//
// Normally the global operator new/delete are replaced with counting versions. Under
// AddressSanitizer (QUADROBUST_SANITIZE=address) the sanitizer's allocator stays in
// charge, so its checks of new/delete pairs keep working, and the count comes from the
// allocator's own hook, which sees every malloc and every operator new.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// The sanitizers that bring their own allocator: GCC says so with __SANITIZE_*__, Clang
// with __has_feature.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define QUADROBUST_SANITIZER_OWNS_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define QUADROBUST_SANITIZER_OWNS_MALLOC 1
#endif
#endif

namespace quadrobust::testing {
inline std::atomic<long> g_allocations{0};

/// Heap allocations so far in this executable.
inline long allocation_count() { return g_allocations.load(std::memory_order_relaxed); }

inline void count_allocation() { g_allocations.fetch_add(1, std::memory_order_relaxed); }
}  // namespace quadrobust::testing

#if !defined(QUADROBUST_ALLOCATION_COUNT_ONLY)

#if defined(QUADROBUST_SANITIZER_OWNS_MALLOC)
// Exported by the sanitizer runtimes (compiler-rt's sanitizer/allocator_interface.h, which
// GCC does not install): called on every allocation and free of the sanitizer's allocator.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace quadrobust::testing {
inline void on_sanitizer_malloc(const volatile void*, std::size_t) { count_allocation(); }
inline void on_sanitizer_free(const volatile void*) {}
inline const int g_sanitizer_hooks = __sanitizer_install_malloc_and_free_hooks(on_sanitizer_malloc, on_sanitizer_free);
}  // namespace quadrobust::testing
#else
namespace quadrobust::testing {
inline void* counted_alloc(std::size_t n) {
  count_allocation();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace quadrobust::testing

void* operator new(std::size_t n) { return quadrobust::testing::counted_alloc(n); }
void* operator new[](std::size_t n) { return quadrobust::testing::counted_alloc(n); }
// This operator new is malloc, so free is its match; GCC, when it does not inline the new
// (at -O1), takes free for a mismatch and says so.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif

// The hook itself works in every executable that includes it.
TEST(CountingAllocator, SeesAllocations) {
#if defined(QUADROBUST_SANITIZER_OWNS_MALLOC)
  ASSERT_NE(quadrobust::testing::g_sanitizer_hooks, 0) << "the sanitizer runtime refused the allocation hook";
#endif
  const long before = quadrobust::testing::allocation_count();
  // Stored in a volatile, the pointer escapes: the compiler may not drop the pair
  // (it may drop an unused new/delete pair, and does at -O1).
  double* volatile v = new double[3];
  delete[] v;
  EXPECT_GT(quadrobust::testing::allocation_count(), before);
}
#endif  // !QUADROBUST_ALLOCATION_COUNT_ONLY
