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

#if defined(__linux__) && defined(MAP_ANONYMOUS)
/// Blocks up to this size are kept for the next request: a log of ~110 simulated seconds
/// at 1 kHz, so a pool of worker threads holds at most 64 MiB each between runs. Longer
/// logs are rarer and dearer to hold, and go back to the system at once.
constexpr std::size_t kLargestSpare = std::size_t{64} << 20;

/// The last mapped block this thread released, kept mapped (pages and huge pages
/// intact) for its next request that fits: a sweep of runs then maps and zeroes its log
/// once instead of once per run. One per thread, so no locking.
struct SpareBlock {
  void* data = nullptr;
  std::size_t size = 0;
  bool closed = false;  ///< the thread is ending: release straight to the system
  ~SpareBlock() {
    if (data != nullptr) munmap(data, size);
    data = nullptr;
    closed = true;  // for blocks of static objects destroyed after the thread's locals
  }
};
thread_local SpareBlock spare_block;
#endif
}  // namespace

PageBuffer::PageBuffer(std::size_t bytes) {
  if (bytes == 0) return;
#if defined(__linux__) && defined(MAP_ANONYMOUS)
  if (bytes >= kHugePage) {
    if (spare_block.data != nullptr && spare_block.size >= bytes) {
      data_ = std::exchange(spare_block.data, nullptr);
      size_ = std::exchange(spare_block.size, 0);
      mapped_ = true;
      return;
    }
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
      return;
    }
  }
#endif
  // Small blocks (where a huge page would cost more than it saves) and the portable
  // fallback: cache-line aligned heap memory; the memset maps its pages now.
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
    if (size_ <= kLargestSpare && !spare_block.closed) {
      // Keep the newest block; a previous spare goes back to the system.
      if (spare_block.data != nullptr) munmap(spare_block.data, spare_block.size);
      spare_block.data = data_;
      spare_block.size = size_;
    } else {
      munmap(data_, size_);
    }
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
