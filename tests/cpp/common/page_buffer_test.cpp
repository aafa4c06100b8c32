#include "quadrobust/common/page_buffer.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <utility>

namespace quadrobust {
namespace {

// Both paths: the heap (under 2 MiB) and the huge-page mapping (at and above).
TEST(PageBuffer, IsAlignedWritableAndAtLeastTheRequest) {
  for (std::size_t bytes : {std::size_t{1}, std::size_t{1000}, std::size_t{(2u << 20) - 8},
                            std::size_t{2u << 20}, std::size_t{12'000'001}}) {
    const PageBuffer b(bytes);
    ASSERT_NE(b.data(), nullptr) << bytes;
    EXPECT_GE(b.size(), bytes);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.data()) % 64, 0u) << bytes;
    std::memset(b.data(), 0xAB, b.size());  // every byte is writable
    EXPECT_EQ(static_cast<const unsigned char*>(b.data())[b.size() - 1], 0xAB);
  }
}

// A released mapped block serves its thread's next request that fits (a sweep maps its
// log once); one that does not fit gets a fresh block.
TEST(PageBuffer, ThreadReusesItsLastReleasedBlock) {
  void* first = nullptr;
  {
    const PageBuffer a(5u << 20);
    first = a.data();
  }
  const PageBuffer b(4u << 20);
  EXPECT_EQ(b.data(), first);
  EXPECT_GE(b.size(), std::size_t{5u << 20});
  const PageBuffer c(5u << 20);  // the spare is in use by b
  EXPECT_NE(c.data(), first);
}

TEST(PageBuffer, EmptyByDefaultAndForZeroBytes) {
  EXPECT_EQ(PageBuffer().data(), nullptr);
  EXPECT_EQ(PageBuffer(0).size(), 0u);
}

TEST(PageBuffer, MoveHandsTheSameMemoryOver) {
  PageBuffer a(3u << 20);
  static_cast<unsigned char*>(a.data())[5] = 7;
  void* const where = a.data();
  PageBuffer b(std::move(a));
  EXPECT_EQ(b.data(), where);
  EXPECT_EQ(a.data(), nullptr);  // NOLINT(bugprone-use-after-move): documented state
  PageBuffer c(100);
  c = std::move(b);
  EXPECT_EQ(c.data(), where);
  EXPECT_EQ(static_cast<unsigned char*>(c.data())[5], 7);
}

}  // namespace
}  // namespace quadrobust
