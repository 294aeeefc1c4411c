// libFuzzer entry point for the mesh reader. The first byte picks the declared format
// ("", off, obj, ply, stl), the rest is the content; a mesh that reads is repaired too.
// Only shape::Error may leave the reader: any other exception, a crash, a sanitizer report,
// a hang or an allocation over libFuzzer's limit is a finding. Plain C++ (no libFuzzer
// header), so that a gcc build links this file into the replay test as well.
#include <cstddef>
#include <cstdint>
#include <string>

#include "mesh/read_mesh.h"
#include "mesh/repair_mesh.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static const char* const kFormats[] = {"", "off", "obj", "ply", "stl"};
  const std::string format = kFormats[data[0] % 5];
  const std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  shape::ReadLimits limits;  // small, so that a finding is about the code, not the limits
  limits.max_vertices = 200000;
  limits.max_faces = 400000;
  try {
    shape::ReadReport report;
    const shape::Mesh mesh = shape::readMeshFromBytes(bytes, format, &report, limits);
    shape::repairMesh(mesh);
  } catch (const shape::Error&) {
  }
  return 0;
}
