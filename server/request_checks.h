// The bounds of every request field (documented in proto/shape_retrieval.proto), checked
// before any work, and the decoding of request fields into the core's option structs.
// Each function throws Error(kInvalidArgument) naming the field, its value and its range,
// or Error(kResourceExhausted) for a size above a server limit. No gRPC here (only the
// generated message types), so the fuzzers call the same code the service does.
#pragma once

#include <cstdint>
#include <string>

#include "collection/collection.h"
#include "fsg/fsg_apps.h"
#include "fsg/fsg_descriptor.h"
#include "shape_retrieval.pb.h"

namespace shape {

struct RequestLimits {
  int64_t max_mesh_bytes = 64ll << 20;  // --max-mesh-mb
};

// The bounds themselves (the proto's comments repeat them).
constexpr size_t kMaxNameBytes = 1024;
constexpr size_t kMaxLabelBytes = 256;
constexpr int kMaxMetadataEntries = 64;
constexpr size_t kMaxMetadataKeyBytes = 128;
constexpr size_t kMaxMetadataValueBytes = 4096;
constexpr int kMaxTopK = 10000;
constexpr int kMaxPageSize = 1000;
constexpr int kMaxFsgScales = 8;
constexpr int kMaxFsgSamples = 256;
constexpr int kMinEigenpairs = 3;
constexpr int kMaxEigenpairs = 300;
constexpr int kMaxRegisterTop = 10000;
constexpr int kMaxCorrespondPoints = 10000;
constexpr int kMaxSegments = 64;
constexpr double kMaxCoordinateWeight = 1e6;
constexpr int kMinVocabularySize = 2;
constexpr int kMaxVocabularySize = 4096;
constexpr int kMaxLevels = 7;
constexpr int kMaxSpectrum = 1000;            // spectrum channel terms
constexpr int kMaxGeodesic = kGeodesicTerms;  // geodesic channel terms
constexpr int kMaxRestarts = 100;
constexpr int kMaxTrainSamples = 10000000;

// Name (1..1024 bytes), format ("", off, obj, ply, stl), label, metadata.
void checkHeader(const v1::ShapeHeader& header);
// A mesh format field: "" or off/obj/ply/stl (any case).
void checkFormat(const std::string& format, const char* field);
// A stored shape's id (positive).
void checkId(int64_t id, const char* field);
// A mesh's byte count against --max-mesh-mb.
void checkMeshSize(size_t bytes, const std::string& name, const RequestLimits& limits);

// The top_k of a query (0 = 10) after its checks.
int checkQuery(const v1::QueryRequest& request, const RequestLimits& limits);
// The page size of a List (0 = 100) after its checks.
int checkList(const v1::ListRequest& request);
TrainParams trainParamsOf(const v1::TrainRequest& request);

// FSG options and eigenpairs (0 = 100) of a request, after their checks.
FsgOptions fsgOptionsOf(const v1::FsgParams& params, int* eigenpairs);
// The number of vertices listed per scale (0 = 10).
int checkRegister(const v1::RegisterRequest& request);
// The number of sample points (0 = 50); dense with by_descriptor is refused.
int checkCorrespond(const v1::CorrespondRequest& request);
SegmentOptions segmentOptionsOf(const v1::SegmentRequest& request);

}  // namespace shape
