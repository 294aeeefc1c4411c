// Memory for an index's long-lived bulk arrays (its pyramids and its trees' vectors) in
// transparent huge pages.
//
// Why: at 100,000 shapes those arrays are over 1 GB that a query mostly leaves untouched for
// minutes. A kernel that monitors and reclaims cold memory (DAMON, as this project's VMs run)
// checks its pages' mappings in bursts of 15–20 ms every 0.5 s, and on a kernel without
// preemption a query woken on that core waits for the burst (docs/benchmarks.md, "Where the
// tail comes from"). In 2 MiB pages the same arrays are 512 times fewer pages: measured at
// 100,000 shapes, p99 through gRPC fell by about 5 ms while the queries' own p99 rose by
// about 2 ms (docs/benchmarks.md, "The index's arrays in huge pages"). Where the kernel offers
// no huge pages the memory is ordinary pages, and nothing else changes.
#pragma once

#include <cstddef>
#include <new>

namespace shape {

// Blocks from this size on are mapped on their own, 2 MiB aligned, with MADV_HUGEPAGE;
// smaller ones come from malloc (a huge page per small block would waste most of it).
constexpr size_t kHugePageBytes = size_t{2} << 20;

// `bytes` of uninitialised memory, aligned to 64 bytes. Throws std::bad_alloc.
void* allocateBulk(size_t bytes);
// Frees a block of allocateBulk(bytes); the same `bytes` must be given.
void freeBulk(void* block, size_t bytes) noexcept;

// Whether allocateBulk(bytes) maps its own block (and asks for huge pages).
inline bool mapsOwnBlock(size_t bytes) { return bytes >= kHugePageBytes; }

// A standard allocator over allocateBulk, for the vectors that hold an index's points.
template <class T>
struct BulkAllocator {
  using value_type = T;
  BulkAllocator() = default;
  template <class U>
  BulkAllocator(const BulkAllocator<U>&) noexcept {}
  T* allocate(size_t n) {
    if (n > static_cast<size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(allocateBulk(n * sizeof(T)));
  }
  void deallocate(T* p, size_t n) noexcept { freeBulk(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const BulkAllocator<U>&) const noexcept {
    return true;
  }
  template <class U>
  bool operator!=(const BulkAllocator<U>&) const noexcept {
    return false;
  }
};

}  // namespace shape
