#pragma once
// A block of memory for the large per-run buffers the closed loop writes once per
// step (the simulation log), taken from the operating system rather than the heap.
//
// Why not the heap: a 20 s log is ~12 MB. From malloc it arrives as fresh 4 KiB pages,
// and the kernel's per-page work (fault or populate, page-table entry, cgroup charge,
// zeroing, unmap at free) was ~16 % of the samples of a chapter 6 closed-loop run on the
// 2-core VM (perf record). Here a block of 2 MiB or more is
//  - mapped with mmap, aligned to 2 MiB and marked MADV_HUGEPAGE, so that where
//    transparent huge pages are available ("always" or "madvise" in
//    /sys/kernel/mm/transparent_hugepage/enabled) ~6 huge pages back it instead of
//    ~3000 small ones,
//  - pre-faulted in one madvise(MADV_POPULATE_WRITE) call, so the loop never faults,
//  - on release kept by its thread (one block per thread, up to 64 MiB) for that
//    thread's next request that fits, so a sweep of runs maps its log once.
// Smaller blocks come from the heap. Where any of this is unavailable (no THP,
// Linux < 5.14, not Linux) the block is ordinary memory: only the timing differs,
// never the numbers.
//
// The contents of a new block are unspecified (a fresh mapping is zero, a reused one
// holds what its last owner wrote): the log writes every row it shows.

#include <cstddef>

namespace quadrobust {

class PageBuffer {
 public:
  PageBuffer() = default;
  /// At least `bytes` bytes, aligned to at least 64 bytes, contents unspecified.
  /// Throws std::bad_alloc if the system has no memory for it.
  explicit PageBuffer(std::size_t bytes);
  ~PageBuffer();
  PageBuffer(PageBuffer&& other) noexcept;
  PageBuffer& operator=(PageBuffer&& other) noexcept;
  PageBuffer(const PageBuffer&) = delete;
  PageBuffer& operator=(const PageBuffer&) = delete;

  void* data() const { return data_; }
  std::size_t size() const { return size_; }  ///< usable bytes (>= the request)

 private:
  void release() noexcept;
  void* data_ = nullptr;
  std::size_t size_ = 0;
  bool mapped_ = false;  ///< from mmap (else from the heap)
};

}  // namespace quadrobust
