// libFuzzer entry point for the geodesic channel on what a client can send: the first byte
// picks the declared format ("", off, obj, ply, stl), the second the kernel's face budget
// (4 to 259, so that small inputs are simplified too), the rest is the mesh. A mesh that reads
// and prepares as an ingest prepares it gets its geodesic magnitudes, which must be what a
// shape's vector can hold: at most `terms` of them, each finite and positive, descending,
// from a kernel of at most max(budget, 64) vertices. Only shape::Error may leave; any other
// exception, a crash, a sanitizer report, a hang or an allocation over libFuzzer's limit is a
// finding, and so is a magnitude that breaks those rules (abort). Plain C++ (no libFuzzer
// header), so that a gcc build links this file into the replay test as well.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "descriptors/geodesic_spectrum.h"
#include "mesh/prepare_mesh.h"
#include "util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  static const char* const kFormats[] = {"", "off", "obj", "ply", "stl"};
  const std::string format = kFormats[data[0] % 5];
  shape::GeodesicSpectrumOptions options;
  options.terms = 100;
  options.max_faces = 4 + data[1];
  const std::string bytes(reinterpret_cast<const char*>(data) + 2, size - 2);
  shape::ReadLimits limits;  // small, so that a finding is about the code, not the limits
  limits.max_vertices = 20000;
  limits.max_faces = 40000;
  try {
    const shape::PreparedMesh pm = shape::loadMeshFromBytes(bytes, format, {}, limits);
    const Eigen::VectorXd mu = shape::geodesicSpectrum(pm.mesh, options);
    if (mu.size() > options.terms) std::abort();
    for (Eigen::Index i = 0; i < mu.size(); ++i)
      if (!std::isfinite(mu[i]) || !(mu[i] > 0) || (i > 0 && mu[i] > mu[i - 1])) std::abort();
  } catch (const shape::Error&) {
  }
  return 0;
}
