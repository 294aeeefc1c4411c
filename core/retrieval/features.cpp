#include "retrieval/features.h"

#include <algorithm>
#include <sstream>
#include <utility>

#include "bof/fused_pyramid.h"
#include "bof/spectrum_channel.h"
#include "descriptors/geodesic_spectrum.h"
#include "util/error.h"
#include "util/timer.h"

namespace shape {

ReadLimits readLimitsOf(const ShapeLimits& limits) {
  ReadLimits r;
  r.max_vertices = limits.max_vertices;
  // A closed mesh has about twice as many faces as vertices; polygons split into more.
  r.max_faces = 8ll * limits.max_vertices;
  return r;
}

namespace {

// readShapeMesh, and with a `collection` (a query by mesh) the mesh prepared again from the
// same parse, simplified to queryTargetFaces faces, when that picks it (*simplified_from:
// its faces before).
PreparedMesh readShapeMeshFor(const std::string& bytes, const std::string& format,
                              const std::string& name, const RetrievalOptions& options,
                              const ShapeLimits& limits, const CollectionResolution& collection,
                              int* simplified_from) {
  if (bytes.empty()) throw Error(ErrorCode::kInvalidMesh, "the mesh is empty (no bytes sent)");
  if (static_cast<int64_t>(bytes.size()) > limits.max_mesh_bytes)
    throw Error(ErrorCode::kResourceExhausted,
                "the mesh is " + std::to_string(bytes.size()) + " bytes, above the limit of " +
                    std::to_string(limits.max_mesh_bytes) + " (server flag --max-mesh-mb)");
  ReadReport read;
  const Mesh raw = readMeshFromBytes(bytes, format.empty() ? formatFromPath(name) : format, &read,
                                     readLimitsOf(limits));
  auto prepare = [&](const PrepareOptions& how) {
    PreparedMesh pm = prepareMesh(raw, how);
    pm.read = read;
    if (pm.mesh.numVertices() > limits.max_vertices)
      throw Error(ErrorCode::kResourceExhausted,
                  "the mesh has " + std::to_string(pm.mesh.numVertices()) +
                      " vertices, above the limit of " + std::to_string(limits.max_vertices) +
                      " (server flag --max-vertices; or simplify it first)");
    if (pm.mesh.numVertices() < kMinShapeVertices)
      throw Error(ErrorCode::kInvalidMesh, "the mesh has " + std::to_string(pm.mesh.numVertices()) +
                                               " vertices after repair; a shape needs at least " +
                                               std::to_string(kMinShapeVertices) +
                                               " (e.g. a tetrahedron)");
    return pm;
  };
  PreparedMesh pm = prepare(options.prepare);
  if (const int target = queryTargetFaces(pm.mesh, options, collection)) {
    // Simplified as an ingest under --faces `target` would be.
    PrepareOptions at = options.prepare;
    at.target_faces = target;
    *simplified_from = pm.mesh.numFaces();
    pm = prepare(at);
  }
  return pm;
}

}  // namespace

PreparedMesh readShapeMesh(const std::string& bytes, const std::string& format,
                           const std::string& name, const RetrievalOptions& options,
                           const ShapeLimits& limits) {
  int unused = 0;
  return readShapeMeshFor(bytes, format, name, options, limits, {}, &unused);
}

Eigenbasis computeShapeSpectrum(const Mesh& mesh, const RetrievalOptions& options,
                                const Cancellation& cancel) {
  EigenOptions eigen = eigenOptionsFor(options, mesh);
  for (;;) {
    Eigenbasis basis = computeEigenbasis(mesh, eigen, cancel);
    const int kept = resolvedEigenpairs(basis.values, options, mesh);
    // Every computed eigenvalue resolved, below the cap: Weyl's prediction fell short.
    if (kept == basis.size() && basis.size() < options.eigen.k &&
        basis.size() < mesh.numVertices() - 1 && options.edges_per_wavelength > 0) {
      eigen.k = std::min(options.eigen.k, 2 * eigen.k);
      continue;
    }
    if (kept < basis.size()) {
      basis.values.conservativeResize(kept);
      basis.vectors.conservativeResize(Eigen::NoChange, kept);
    }
    return basis;
  }
}

Eigenbasis cachedShapeSpectrum(const std::string& bytes, const std::string& path,
                               const RetrievalOptions& options, const SpectrumCache& cache,
                               bool* cache_hit, const Cancellation& cancel, Mesh* prepared) {
  EigenOptions keyed = options.eigen;
  keyed.k = options.eigen.k * 1000003 + static_cast<int>(options.k_fraction * 1e6);
  std::ostringstream rule;
  if (options.edges_per_wavelength > 0)
    rule << "edges_per_wavelength=" << options.edges_per_wavelength;
  const std::string key = SpectrumCache::key(bytes, options.prepare, keyed, rule.str());
  if (auto cached = cache.load(key)) {
    if (cache_hit) *cache_hit = true;
    return *cached;
  }
  if (cache_hit) *cache_hit = false;
  try {
    PreparedMesh pm = loadMeshFromBytes(bytes, formatFromPath(path), options.prepare);
    Eigenbasis b = computeShapeSpectrum(pm.mesh, options, cancel);
    cache.store(key, b);
    if (prepared) *prepared = std::move(pm.mesh);
    return b;
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled) throw;
    throw Error(e.code(), path + ": " + e.what());
  }
}

Eigen::VectorXd shapeGeodesicSpectrum(const Mesh& mesh, const RetrievalOptions& options) {
  if (options.geodesic_faces <= 0) return {};
  GeodesicSpectrumOptions g;
  g.terms = kGeodesicTerms;
  g.max_faces = options.geodesic_faces;
  return geodesicSpectrum(mesh, g);
}

Eigen::VectorXd cachedGeodesicSpectrum(const std::string& bytes, const std::string& path,
                                       const RetrievalOptions& options, const SpectrumCache& cache,
                                       const Mesh* prepared) {
  if (options.geodesic_faces <= 0) return {};
  std::ostringstream rule;
  rule << "geodesic|faces=" << options.geodesic_faces << "|terms=" << kGeodesicTerms
       << "|shortcuts";
  const std::string key = SpectrumCache::key(bytes, options.prepare, EigenOptions{}, rule.str());
  if (auto cached = cache.loadVector(key)) return *cached;
  try {
    Eigen::VectorXd g;
    if (prepared) {
      g = shapeGeodesicSpectrum(*prepared, options);
    } else {
      const PreparedMesh pm = loadMeshFromBytes(bytes, formatFromPath(path), options.prepare);
      g = shapeGeodesicSpectrum(pm.mesh, options);
    }
    cache.storeVector(key, g);
    return g;
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled) throw;
    throw Error(e.code(), path + ": " + e.what());
  }
}

Eigen::MatrixXd pointDescriptor(const Eigenbasis& basis, const RetrievalOptions& options,
                                const Cancellation& cancel) {
  if (options.use_fsg) return fsgDescriptor(basis, options.fsg, cancel);
  if (options.fused.empty()) return computeDescriptor(basis, options.descriptor);
  std::vector<Eigen::MatrixXd> parts;
  Eigen::Index width = 0;
  for (const DescriptorOptions& d : channelOptions(options)) {
    parts.push_back(computeDescriptor(basis, d));
    width += parts.back().cols();
  }
  Eigen::MatrixXd all(parts[0].rows(), width);
  Eigen::Index c0 = 0;
  for (const auto& p : parts) {
    all.middleCols(c0, p.cols()) = p;
    c0 += p.cols();
  }
  return all;
}

ShapeFeatures computeShapeFeatures(const Eigenbasis& basis, const RetrievalOptions& options,
                                   bool keep_vectors, const Cancellation& cancel) {
  ShapeFeatures f;
  f.descriptor = pointDescriptor(basis, options, cancel);
  f.eigenvalues = basis.values;
  f.phi2 = secondEigenvector(basis);
  f.mass = basis.mass;
  f.max_residual = basis.max_residual;
  if (keep_vectors) f.vectors = basis.vectors;
  return f;
}

int queryTargetFaces(const Mesh& query, const RetrievalOptions& options,
                     const CollectionResolution& collection) {
  if (collection.faces <= 0 || collection.vertices <= 0) return 0;
  if (query.numFaces() <=
      2 * static_cast<int64_t>(std::max(collection.faces, collection.faces_high)))
    return 0;
  if (eigenpairsForVertices(options, query.numVertices()) <=
      eigenpairsForVertices(options, collection.vertices))
    return 0;
  return collection.faces;
}

ShapeExtraction extractShape(const std::string& bytes, const std::string& format,
                             const std::string& name, const RetrievalOptions& options,
                             const ShapeLimits& limits, bool keep_vectors,
                             const Cancellation& cancel, const CollectionResolution& collection) {
  Stopwatch watch;
  ShapeExtraction out;
  PreparedMesh pm =
      readShapeMeshFor(bytes, format, name, options, limits, collection, &out.simplified_from);
  out.seconds["read"] = watch.lap();
  cancel.check("reading the mesh");
  out.format = pm.read.format;
  out.vertices = pm.mesh.numVertices();
  out.faces = pm.mesh.numFaces();
  out.repairs = pm.repairs;
  out.triangulated = pm.read.polygons_triangulated;
  const Eigenbasis basis = computeShapeSpectrum(pm.mesh, options, cancel);
  out.seconds["spectrum"] = watch.lap();
  cancel.check("the spectrum");
  out.features = computeShapeFeatures(basis, options, keep_vectors, cancel);
  cancel.check("the descriptor");
  out.seconds["descriptor"] = watch.lap();
  out.features.geodesic = shapeGeodesicSpectrum(pm.mesh, options);
  cancel.check("the geodesic spectrum");
  out.seconds["geodesic"] = watch.lap();
  return out;
}

Eigen::VectorXd shapePyramid(const ShapeFeatures& f, const Vocabulary& vocabulary, Coding coding,
                             const PyramidOptions& pyramid, bool area_weighted) {
  Eigen::VectorXd p = fusedPyramid(f.descriptor, f.phi2, area_weighted ? &f.mass : nullptr,
                                   vocabulary, coding, pyramid.levels);
  if (pyramid.spectrum <= 0 && pyramid.geodesic <= 0) return p;
  const Eigen::VectorXd s =
      spectrumEntries(f.eigenvalues, pyramid.spectrum, vocabulary.spectrum_weight);
  const Eigen::VectorXd g =
      geodesicEntries(f.geodesic, pyramid.geodesic, vocabulary.geodesic_weight);
  Eigen::VectorXd out(p.size() + s.size() + g.size());
  out << p, s, g;
  return out;
}

}  // namespace shape
