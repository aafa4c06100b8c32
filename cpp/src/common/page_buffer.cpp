#include "quadrobust/common/page_buffer.hpp"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace quadrobust {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;  // x86-64 and arm64 (4 KiB base pages)
constexpr std::size_t kSmallPage = 4096;
constexpr std::size_t kCacheLine = 64;
}  // namespace

PageBuffer::PageBuffer(std::size_t bytes) {
  if (bytes == 0) return;
#if defined(__linux__) && defined(MAP_ANONYMOUS)
  if (bytes >= kHugePage) {
    // Map one huge page more than needed, so that a 2 MiB-aligned start exists inside,
    // and unmap the unaligned head and tail: the kernel backs only aligned 2 MiB ranges
    // with huge pages (a tail shorter than that keeps small pages).
    const std::size_t rounded = (bytes + kSmallPage - 1) & ~(kSmallPage - 1);
    const std::size_t request = rounded + kHugePage;
    void* raw = mmap(nullptr, request, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw != MAP_FAILED) {
      const auto first = reinterpret_cast<std::uintptr_t>(raw);
      const std::uintptr_t aligned = (first + kHugePage - 1) & ~(kHugePage - 1);
      const std::size_t head = aligned - first;
      const std::size_t tail = request - head - rounded;
      if (head > 0) munmap(raw, head);
      if (tail > 0) munmap(reinterpret_cast<void*>(aligned + rounded), tail);
      data_ = reinterpret_cast<void*>(aligned);
      size_ = rounded;
      mapped_ = true;
#if defined(MADV_HUGEPAGE)
      madvise(data_, size_, MADV_HUGEPAGE);  // advice: a refusal leaves small pages
#endif
#if defined(MADV_POPULATE_WRITE)
      madvise(data_, size_, MADV_POPULATE_WRITE);  // fails harmlessly before Linux 5.14
#endif
      return;  // anonymous mappings are zero-filled
    }
  }
#endif
  // Small blocks (where a huge page would cost more than it saves) and the portable
  // fallback: zeroed, cache-line aligned heap memory; the memset also maps its pages.
  const std::size_t padded = (bytes + kCacheLine - 1) & ~(kCacheLine - 1);
  data_ = std::aligned_alloc(kCacheLine, padded);
  if (data_ == nullptr) throw std::bad_alloc();
  std::memset(data_, 0, padded);
  size_ = padded;
}

PageBuffer::~PageBuffer() { release(); }

PageBuffer::PageBuffer(PageBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      mapped_(std::exchange(other.mapped_, false)) {}

PageBuffer& PageBuffer::operator=(PageBuffer&& other) noexcept {
  if (this != &other) {
    release();
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    mapped_ = std::exchange(other.mapped_, false);
  }
  return *this;
}

void PageBuffer::release() noexcept {
#if defined(__linux__) && defined(MAP_ANONYMOUS)
  if (mapped_) {
    munmap(data_, size_);
  } else
#endif
  {
    std::free(data_);
  }
  data_ = nullptr;
  size_ = 0;
  mapped_ = false;
}

}  // namespace quadrobust
