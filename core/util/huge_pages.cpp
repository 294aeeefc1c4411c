#include "util/huge_pages.h"

#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>

namespace shape {

namespace {
constexpr size_t kAlign = 64;

size_t roundUp(size_t n, size_t to) { return (n + to - 1) / to * to; }
}  // namespace

void* allocateBulk(size_t bytes) {
  if (bytes == 0) bytes = 1;
  if (!mapsOwnBlock(bytes)) {
    void* p = std::aligned_alloc(kAlign, roundUp(bytes, kAlign));
    if (!p) throw std::bad_alloc();
    return p;
  }
  // Map one huge page more than needed, keep the 2 MiB aligned part, unmap the rest: the
  // kernel can back only aligned 2 MiB ranges with huge pages.
  const size_t size = roundUp(bytes, kHugePageBytes);
  void* raw = mmap(nullptr, size + kHugePageBytes, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto start = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t aligned = roundUp(start, kHugePageBytes);
  if (aligned > start) munmap(raw, aligned - start);
  const size_t tail = (start + size + kHugePageBytes) - (aligned + size);
  if (tail > 0) munmap(reinterpret_cast<void*>(aligned + size), tail);
  void* block = reinterpret_cast<void*>(aligned);
#ifdef MADV_HUGEPAGE
  madvise(block, size, MADV_HUGEPAGE);  // a kernel without huge pages refuses: ordinary pages
#endif
  return block;
}

void freeBulk(void* block, size_t bytes) noexcept {
  if (!block) return;
  if (bytes == 0) bytes = 1;
  if (!mapsOwnBlock(bytes)) {
    std::free(block);
    return;
  }
  munmap(block, roundUp(bytes, kHugePageBytes));
}

}  // namespace shape
