// Content hashes: FNV-1a 64, as 16 lower-case hex digits. Not cryptographic: stores compare
// the bytes themselves before calling two meshes the same.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace shape {

// `h` continues a hash: fnv1a64(b, fnv1a64(a)) is the hash of a then b.
inline uint64_t fnv1a64(std::string_view bytes, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

inline std::string contentHash(const std::string& bytes) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(fnv1a64(bytes)));
  return buf;
}

}  // namespace shape
