#include "request_checks.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "bof/pyramid.h"
#include "bof/vocabulary.h"
#include "util/error.h"

namespace shape {
namespace {

[[noreturn]] void invalid(const std::string& message) {
  throw Error(ErrorCode::kInvalidArgument, message);
}

void checkRange(const char* field, int64_t value, int64_t lo, int64_t hi, bool zero_ok) {
  if ((zero_ok && value == 0) || (value >= lo && value <= hi)) return;
  invalid(std::string(field) + " must be " + (zero_ok ? "0 (the default) or " : "") +
          std::to_string(lo) + ".." + std::to_string(hi) + ", got " + std::to_string(value));
}

void checkBytes(const char* field, const std::string& value, size_t most) {
  if (value.size() > most)
    invalid(std::string(field) + " is " + std::to_string(value.size()) +
            " bytes, longer than the limit of " + std::to_string(most));
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

void checkFormat(const std::string& format, const char* field) {
  if (format.empty()) return;
  const std::string f = lower(format);
  if (f == "off" || f == "obj" || f == "ply" || f == "stl") return;
  invalid(std::string(field) + " must be empty (detect) or off, obj, ply, stl; got '" +
          format.substr(0, 16) + (format.size() > 16 ? "...'" : "'"));
}

void checkHeader(const v1::ShapeHeader& h) {
  if (h.name().empty()) invalid("a shape's header needs a name");
  checkBytes("name", h.name(), kMaxNameBytes);
  if (h.name().find('\0') != std::string::npos) invalid("name must not contain NUL bytes");
  checkFormat(h.format(), "format");
  checkBytes("label", h.label(), kMaxLabelBytes);
  if (h.metadata_size() > kMaxMetadataEntries)
    invalid("metadata has " + std::to_string(h.metadata_size()) + " entries, more than " +
            std::to_string(kMaxMetadataEntries));
  for (const auto& [k, v] : h.metadata()) {
    if (k.empty()) invalid("metadata keys must not be empty");
    checkBytes("a metadata key", k, kMaxMetadataKeyBytes);
    checkBytes("a metadata value", v, kMaxMetadataValueBytes);
  }
}

void checkId(int64_t id, const char* field) {
  if (id <= 0)
    invalid(std::string(field) + " must be a positive shape id, got " + std::to_string(id));
}

void checkMeshSize(size_t bytes, const std::string& name, const RequestLimits& limits) {
  if (static_cast<int64_t>(bytes) > limits.max_mesh_bytes)
    throw Error(ErrorCode::kResourceExhausted,
                "'" + name.substr(0, 64) + "' is larger than the limit of " +
                    std::to_string(limits.max_mesh_bytes) + " bytes (server flag --max-mesh-mb)");
}

int checkQuery(const v1::QueryRequest& r, const RequestLimits& limits) {
  checkRange("top_k", r.top_k(), 1, kMaxTopK, true);
  switch (r.target_case()) {
    case v1::QueryRequest::kId:
      checkId(r.id(), "id");
      break;
    case v1::QueryRequest::kMesh:
      if (r.mesh().empty()) invalid("the query mesh is empty (no bytes sent)");
      checkMeshSize(r.mesh().size(), "the query mesh", limits);
      checkFormat(r.format(), "format");
      break;
    default:
      invalid("a query needs either an id or a mesh");
  }
  return r.top_k() == 0 ? 10 : r.top_k();
}

int checkList(const v1::ListRequest& r) {
  checkRange("page_size", r.page_size(), 1, kMaxPageSize, true);
  if (r.after_id() < 0)
    invalid("after_id must be 0 or a shape id, got " + std::to_string(r.after_id()));
  checkBytes("label", r.label(), kMaxLabelBytes);
  return r.page_size() == 0 ? 100 : r.page_size();
}

TrainParams trainParamsOf(const v1::TrainRequest& r) {
  if (r.activate_id() < 0) invalid("activate_id must be 0 or a vocabulary id");
  TrainParams p;
  if (r.activate_id() > 0) {  // the other fields are not used
    p.activate_id = r.activate_id();
    return p;
  }
  checkRange("vocabulary_size", r.vocabulary_size(), kMinVocabularySize, kMaxVocabularySize, true);
  if (r.has_levels()) checkRange("levels", r.levels(), 0, kMaxLevels, false);
  if (r.has_spectrum()) checkRange("spectrum", r.spectrum(), 0, kMaxSpectrum, false);
  if (r.has_geodesic()) checkRange("geodesic", r.geodesic(), 0, kMaxGeodesic, false);
  checkRange("restarts", r.restarts(), 1, kMaxRestarts, true);
  checkRange("max_samples", r.max_samples(), 1, kMaxTrainSamples, true);
  if (r.vocabulary_size()) p.vocabulary_size = r.vocabulary_size();
  if (!r.coding().empty()) p.coding = parseCoding(r.coding());
  if (r.has_levels()) p.levels = r.levels();
  if (r.has_spectrum()) p.spectrum = r.spectrum();
  if (r.has_geodesic()) p.geodesic = r.geodesic();
  if (!r.combine().empty()) p.combine = parseCombine(r.combine());
  if (!r.distance().empty()) p.distance = parseHistogramDistance(r.distance());
  if (r.seed()) p.seed = r.seed();
  if (r.restarts()) p.restarts = r.restarts();
  if (r.max_samples()) p.max_samples = r.max_samples();
  return p;
}

FsgOptions fsgOptionsOf(const v1::FsgParams& p, int* eigenpairs) {
  FsgOptions o;
  if (p.scales_size() > kMaxFsgScales)
    invalid("fsg.scales has " + std::to_string(p.scales_size()) + " entries, more than " +
            std::to_string(kMaxFsgScales));
  for (double s : p.scales())
    if (!(s > 0 && s <= 1)) invalid("fsg.scales must lie in (0, 1], got " + std::to_string(s));
  if (p.scales_size() > 0) o.scales.assign(p.scales().begin(), p.scales().end());
  checkRange("fsg.samples", p.samples(), 2, kMaxFsgSamples, true);
  if (p.samples() != 0) o.samples = p.samples();
  checkRange("fsg.eigenpairs", p.eigenpairs(), kMinEigenpairs, kMaxEigenpairs, true);
  *eigenpairs = p.eigenpairs() == 0 ? 100 : p.eigenpairs();
  return o;
}

int checkRegister(const v1::RegisterRequest& r) {
  checkId(r.id(), "id");
  if (r.vertex() < 0)
    invalid("vertex must be a vertex number of the file, got " + std::to_string(r.vertex()));
  checkRange("top", r.top(), 1, kMaxRegisterTop, true);
  return r.top() == 0 ? 10 : r.top();
}

int checkCorrespond(const v1::CorrespondRequest& r) {
  checkId(r.id_a(), "id_a");
  checkId(r.id_b(), "id_b");
  checkRange("points", r.points(), 1, kMaxCorrespondPoints, true);
  if (r.dense() && r.by_descriptor())
    invalid("by_descriptor chooses how sparse points are matched; it cannot go with dense");
  return r.points() == 0 ? 50 : r.points();
}

SegmentOptions segmentOptionsOf(const v1::SegmentRequest& r) {
  checkId(r.id(), "id");
  checkRange("k", r.k(), 2, kMaxSegments, true);
  const double w = r.coordinate_weight();
  if (!(std::isfinite(w) && w >= 0 && w <= kMaxCoordinateWeight))
    invalid("coordinate_weight must be 0 (the default, 1) or a finite weight up to " +
            std::to_string(static_cast<int>(kMaxCoordinateWeight)) + ", got " + std::to_string(w));
  SegmentOptions o;
  if (r.k() != 0) o.k = r.k();
  if (r.seed() != 0) o.seed = r.seed();
  if (w != 0) o.coordinate_weight = w;
  return o;
}

}  // namespace shape
