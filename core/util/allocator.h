// Allocator settings for a process that builds and drops large matrices (eigenbases,
// descriptors, Lanczos blocks of tens of MB) many times over.
#pragma once

namespace shape {

// Makes glibc serve blocks of up to 256 MiB from the heap and keep up to 512 MiB of freed
// heap instead of mapping and unmapping each large block, in one arena per core (at least
// two) so that releaseFreeHeap() can give that heap back: glibc's default (blocks over 128 KiB,
// adjusted upwards as they are freed, each one mmap()ed and its pages zero-filled on first
// touch) spent more time in the kernel than in the arithmetic when the same sizes are
// allocated once per shape (docs/benchmarks.md, "Allocator"). Call once at the start of main;
// returns false, changing nothing, where the C library has no such settings or where
// GLIBC_TUNABLES already sets a glibc.malloc tunable (the user's settings win).
bool tuneAllocatorForLargeMatrices();

// Gives the heap's free pages back to the kernel (glibc's malloc_trim). Call after a large
// transient set of blocks is freed, such as the pyramids read from the store once the index
// holds its own copy: the kept heap above would otherwise leave them resident and untouched,
// cold memory that a reclaiming kernel walks page by page (util/huge_pages.h). Returns
// whether anything was given back.
bool releaseFreeHeap();

// Whether GLIBC_TUNABLES sets a glibc.malloc tunable (then the function above leaves it).
bool mallocTunedByEnvironment();

}  // namespace shape
