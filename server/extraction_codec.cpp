#include "extraction_codec.h"

#include <cstring>

#include "util/error.h"

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the extraction wire form copies doubles as they are in memory: little-endian only"
#endif

namespace shape {
namespace {

constexpr int kMaxColumns = 100000;

void append(std::string& out, const double* p, Eigen::Index n) {
  out.append(reinterpret_cast<const char*>(p), static_cast<size_t>(n) * sizeof(double));
}

// Copies n doubles from data at *at into p, advancing *at.
void take(const std::string& data, size_t* at, double* p, Eigen::Index n) {
  const size_t bytes = static_cast<size_t>(n) * sizeof(double);
  if (*at + bytes > data.size())
    throw Error(ErrorCode::kInternal, "the worker's reply is shorter than its summary says");
  if (bytes) std::memcpy(p, data.data() + *at, bytes);
  *at += bytes;
}

}  // namespace

v1::ExtractSummary extractionSummary(const ShapeExtraction& x) {
  v1::ExtractSummary s;
  s.set_format(x.format);
  s.set_vertices(x.vertices);
  s.set_faces(x.faces);
  s.set_simplified_from(x.simplified_from);
  v1::Repairs* r = s.mutable_repairs();
  r->set_duplicate_vertices(x.repairs.duplicate_vertices);
  r->set_unreferenced_vertices(x.repairs.unreferenced_vertices);
  r->set_degenerate_faces(x.repairs.degenerate_faces);
  r->set_duplicate_faces(x.repairs.duplicate_faces);
  r->set_components(x.repairs.components);
  r->set_triangulated(x.triangulated);
  const ShapeFeatures& f = x.features;
  s.set_eigenvalues(static_cast<int>(f.eigenvalues.size()));
  s.set_descriptor_columns(static_cast<int>(f.descriptor.cols()));
  s.set_vector_columns(static_cast<int>(f.vectors.cols()));
  s.set_max_residual(f.max_residual);
  s.set_geodesic(static_cast<int>(f.geodesic.size()));
  for (const auto& [k, v] : x.seconds) (*s.mutable_seconds())[k] = v;
  s.set_data_bytes(static_cast<int64_t>(sizeof(double) * (f.eigenvalues.size() + f.phi2.size() +
                                                          f.mass.size() + f.descriptor.size() +
                                                          f.vectors.size() + f.geodesic.size())));
  return s;
}

std::string extractionData(const ShapeExtraction& x) {
  const ShapeFeatures& f = x.features;
  if (f.phi2.size() != x.vertices || f.mass.size() != x.vertices ||
      f.descriptor.rows() != x.vertices || (f.vectors.size() && f.vectors.rows() != x.vertices))
    throw Error(ErrorCode::kInternal, "an extraction's features do not have one row per vertex");
  std::string out;
  out.reserve(static_cast<size_t>(extractionSummary(x).data_bytes()));
  append(out, f.eigenvalues.data(), f.eigenvalues.size());
  append(out, f.phi2.data(), f.phi2.size());
  append(out, f.mass.data(), f.mass.size());
  append(out, f.descriptor.data(), f.descriptor.size());  // Eigen's default: column-major
  append(out, f.vectors.data(), f.vectors.size());
  append(out, f.geodesic.data(), f.geodesic.size());
  return out;
}

int64_t extractionDataBytes(const v1::ExtractSummary& s, int max_vertices) {
  auto bound = [](int64_t value, int64_t lo, int64_t hi, const char* what) {
    if (value < lo || value > hi)
      throw Error(ErrorCode::kInternal, "the worker's reply has " + std::to_string(value) + " " +
                                            what + ", outside " + std::to_string(lo) + ".." +
                                            std::to_string(hi));
  };
  bound(s.vertices(), kMinShapeVertices, max_vertices, "vertices");
  bound(s.eigenvalues(), 1, kMaxColumns, "eigenvalues");
  bound(s.descriptor_columns(), 1, kMaxColumns, "descriptor columns");
  bound(s.vector_columns(), 0, kMaxColumns, "eigenvector columns");
  bound(s.geodesic(), 0, kMaxColumns, "geodesic magnitudes");
  const int64_t v = s.vertices();
  const int64_t doubles =
      s.eigenvalues() + 2 * v + v * s.descriptor_columns() + v * s.vector_columns() + s.geodesic();
  const int64_t bytes = doubles * static_cast<int64_t>(sizeof(double));
  if (s.data_bytes() != bytes)
    throw Error(ErrorCode::kInternal, "the worker's reply announces " +
                                          std::to_string(s.data_bytes()) + " bytes of features; " +
                                          std::to_string(bytes) + " follow from its sizes");
  return bytes;
}

ShapeExtraction decodeExtraction(const v1::ExtractSummary& s, const std::string& data,
                                 int max_vertices) {
  const int64_t bytes = extractionDataBytes(s, max_vertices);
  if (static_cast<int64_t>(data.size()) != bytes)
    throw Error(ErrorCode::kInternal, "the worker sent " + std::to_string(data.size()) +
                                          " bytes of features; its summary announces " +
                                          std::to_string(bytes));
  ShapeExtraction x;
  x.format = s.format();
  x.vertices = s.vertices();
  x.faces = s.faces();
  x.simplified_from = s.simplified_from();
  x.repairs.duplicate_vertices = s.repairs().duplicate_vertices();
  x.repairs.unreferenced_vertices = s.repairs().unreferenced_vertices();
  x.repairs.degenerate_faces = s.repairs().degenerate_faces();
  x.repairs.duplicate_faces = s.repairs().duplicate_faces();
  x.repairs.components = s.repairs().components();
  x.triangulated = s.repairs().triangulated();
  for (const auto& [k, v] : s.seconds()) x.seconds[k] = v;
  ShapeFeatures& f = x.features;
  const Eigen::Index v = s.vertices();
  f.eigenvalues.resize(s.eigenvalues());
  f.phi2.resize(v);
  f.mass.resize(v);
  f.descriptor.resize(v, s.descriptor_columns());
  f.vectors.resize(s.vector_columns() ? v : 0, s.vector_columns());
  f.geodesic.resize(s.geodesic());
  f.max_residual = s.max_residual();
  size_t at = 0;
  take(data, &at, f.eigenvalues.data(), f.eigenvalues.size());
  take(data, &at, f.phi2.data(), v);
  take(data, &at, f.mass.data(), v);
  take(data, &at, f.descriptor.data(), f.descriptor.size());
  take(data, &at, f.vectors.data(), f.vectors.size());
  take(data, &at, f.geodesic.data(), f.geodesic.size());
  return x;
}

}  // namespace shape
