#include "quadrobust/common/page_buffer.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <utility>

namespace quadrobust {
namespace {

bool all_zero(const PageBuffer& b) {
  const auto* p = static_cast<const unsigned char*>(b.data());
  for (std::size_t i = 0; i < b.size(); ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// Both paths: the heap (under 2 MiB) and the huge-page mapping (at and above).
TEST(PageBuffer, IsZeroedAlignedAndAtLeastTheRequest) {
  for (std::size_t bytes : {std::size_t{1}, std::size_t{1000}, std::size_t{(2u << 20) - 8},
                            std::size_t{2u << 20}, std::size_t{12'000'001}}) {
    const PageBuffer b(bytes);
    ASSERT_NE(b.data(), nullptr) << bytes;
    EXPECT_GE(b.size(), bytes);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.data()) % 64, 0u) << bytes;
    EXPECT_TRUE(all_zero(b)) << bytes;
    std::memset(b.data(), 0xAB, b.size());  // every byte is writable
  }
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
