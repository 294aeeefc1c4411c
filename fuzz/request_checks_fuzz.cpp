// libFuzzer target: the decoding and validation of every heavy request, as the service runs
// them before any work. The first byte picks the message type, the rest is its wire form. A
// request that passes its checks and carries a mesh has the mesh read (with the server's
// limits) and repaired, as an ingest or a query by mesh would. Only shape::Error may come
// out; anything else (another exception, a crash, a sanitizer report) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "mesh/read_mesh.h"
#include "mesh/repair_mesh.h"
#include "request_checks.h"
#include "util/error.h"

namespace {

void readMeshLikeTheServer(const std::string& bytes, const std::string& format) {
  shape::ReadLimits limits;
  limits.max_vertices = 200000;
  shape::ReadReport report;
  const shape::Mesh raw = shape::readMeshFromBytes(bytes, format, &report, limits);
  shape::repairMesh(raw);
}

template <class M>
bool parse(M* message, const uint8_t* data, size_t size) {
  return message->ParseFromArray(data, static_cast<int>(size));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t kind = data[0] % 8;
  ++data;
  --size;
  const shape::RequestLimits limits{1 << 20};
  try {
    switch (kind) {
      case 0: {
        shape::v1::IngestChunk m;
        if (!parse(&m, data, size)) return 0;
        shape::checkHeader(m.header());
        shape::checkMeshSize(m.data().size(), m.header().name(), limits);
        readMeshLikeTheServer(m.data(), m.header().format());
        break;
      }
      case 1: {
        shape::v1::QueryRequest m;
        if (!parse(&m, data, size)) return 0;
        shape::checkQuery(m, limits);
        if (m.target_case() == shape::v1::QueryRequest::kMesh)
          readMeshLikeTheServer(m.mesh(), m.format());
        break;
      }
      case 2: {
        shape::v1::TrainRequest m;
        if (!parse(&m, data, size)) return 0;
        shape::trainParamsOf(m);
        break;
      }
      case 3: {
        shape::v1::RegisterRequest m;
        if (!parse(&m, data, size)) return 0;
        int k = 0;
        shape::checkRegister(m);
        shape::fsgOptionsOf(m.fsg(), &k);
        break;
      }
      case 4: {
        shape::v1::CorrespondRequest m;
        if (!parse(&m, data, size)) return 0;
        int k = 0;
        shape::checkCorrespond(m);
        shape::fsgOptionsOf(m.fsg(), &k);
        break;
      }
      case 5: {
        shape::v1::SegmentRequest m;
        if (!parse(&m, data, size)) return 0;
        int k = 0;
        shape::segmentOptionsOf(m);
        shape::fsgOptionsOf(m.fsg(), &k);
        break;
      }
      case 6: {
        shape::v1::ListRequest m;
        if (!parse(&m, data, size)) return 0;
        shape::checkList(m);
        break;
      }
      default: {
        shape::v1::DeleteRequest m;
        if (!parse(&m, data, size)) return 0;
        shape::checkId(m.id(), "id");
        break;
      }
    }
  } catch (const shape::Error&) {
  }
  return 0;
}
