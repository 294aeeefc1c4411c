#include "util/allocator.h"

#include <algorithm>
#include <cstdlib>  // defines __GLIBC__ on glibc
#include <cstring>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace shape {

bool mallocTunedByEnvironment() {
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  return tunables && std::strstr(tunables, "glibc.malloc.");
}

bool releaseFreeHeap() {
#if defined(__GLIBC__)
  return malloc_trim(0) == 1;
#else
  return false;
#endif
}

bool tuneAllocatorForLargeMatrices() {
#if defined(__GLIBC__)
  if (mallocTunedByEnvironment()) return false;  // the user's choice
  constexpr int kMmapThreshold = 256 << 20;
  constexpr int kTrimThreshold = 512 << 20;
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1;
  // One arena per core instead of glibc's eight: malloc_trim gives back the free pages inside
  // every arena, but of the heaps' tops only the main arena's; each other arena keeps the top
  // of its heap (up to 64 MiB, never shrunk under the trim threshold above) resident.
  const int arenas = static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
  const bool arenas_ok = mallopt(M_ARENA_MAX, arenas) == 1;
  return mmap_ok && trim_ok && arenas_ok;
#else
  return false;
#endif
}

}  // namespace shape
