#pragma once
// A zero-initialised block of memory taken straight from the operating system, for
// the large per-run buffers the closed loop writes once per step (the simulation log).
//
// Why not the heap: a 20 s log is ~12 MB. From malloc it arrives as fresh 4 KiB pages,
// and the kernel's per-page work (fault or populate, page-table entry, cgroup charge,
// unmap at free) was 13-15 % of a chapter 6 closed-loop run on the 2-core VM (perf
// record: ~16 % of samples in the kernel). Here the block is mapped with mmap, aligned
// to 2 MiB and marked MADV_HUGEPAGE, so where transparent huge pages are available
// ("always" or "madvise" in /sys/kernel/mm/transparent_hugepage/enabled) the kernel
// backs it with ~6 huge pages instead of ~3000 small ones, and it is pre-faulted in one
// madvise(MADV_POPULATE_WRITE) call so the loop never faults. Blocks under 2 MiB come
// from the heap, zeroed (a huge page would cost more than it saves). Where any of this is
// unavailable (no THP, Linux < 5.14, not Linux) the block is still valid, zeroed
// memory: only the timing differs, never the numbers.

#include <cstddef>

namespace quadrobust {

class PageBuffer {
 public:
  PageBuffer() = default;
  /// At least `bytes` bytes of zeroed memory, aligned to at least 64 bytes.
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
