// From a mesh to what its histograms are made of, the one path that the service's ingest and
// query, and the data-set evaluation, all take: mesh file → prepared mesh → spectrum →
// features → pyramid.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>

#include "bof/vocabulary.h"
#include "mesh/mesh.h"
#include "mesh/prepare_mesh.h"
#include "retrieval/options.h"
#include "retrieval/spectrum_cache.h"
#include "spectral/eigenbasis.h"
#include "util/cancel.h"

namespace shape {

// What a shape's histograms need, under any vocabulary: stored by the collection at ingest.
struct ShapeFeatures {
  Eigen::VectorXd eigenvalues;
  Eigen::VectorXd phi2;        // #V: orders the vertices for the pyramid's partitions
  Eigen::VectorXd mass;        // #V lumped mass (area weighting)
  Eigen::MatrixXd descriptor;  // #V by d: the channels side by side
  Eigen::MatrixXd vectors;     // #V by k; empty unless the whole spectrum is kept
  // The geodesic channel's magnitudes (descriptors/geodesic_spectrum.h), up to
  // kGeodesicTerms, largest first; empty when the options compute none.
  Eigen::VectorXd geodesic;
  double max_residual = 0;
};

// What a client's mesh may be.
struct ShapeLimits {
  int64_t max_mesh_bytes = 64ll << 20;  // larger files: Error(kResourceExhausted)
  int max_vertices = 250000;            // more vertices: Error(kResourceExhausted)
};

// A spectrum, φ_2 partitions and point signatures need more than a single flat piece.
constexpr int kMinShapeVertices = 4;

// The reader's limits for a client's mesh file (faces bounded at 8 per vertex).
ReadLimits readLimitsOf(const ShapeLimits& limits);

// A client's mesh file as a shape, read within the limits and prepared as the options say:
// the format is `format`, else the name's extension, else the content's. Throws
// Error(kInvalidMesh) for no bytes, a broken mesh, or fewer than kMinShapeVertices after
// repair; Error(kResourceExhausted) above the limits (before the body is parsed when a header
// announces the counts).
PreparedMesh readShapeMesh(const std::string& bytes, const std::string& format,
                           const std::string& name, const RetrievalOptions& options,
                           const ShapeLimits& limits);

// The eigenbasis the options ask for on an already prepared (repaired, unit-area) mesh: at
// most eigen.k eigenpairs, cut to those the mesh resolves (resolvedEigenpairs). Throws what
// computeEigenbasis throws.
Eigenbasis computeShapeSpectrum(const Mesh& mesh, const RetrievalOptions& options,
                                const Cancellation& cancel = {});

// computeShapeSpectrum of a mesh file's bytes, from the cache when there. `path` names the
// file in messages (every Error but kCancelled gets it as a prefix). On a miss, *prepared (when
// given) gets the prepared mesh the spectrum was computed on; on a hit it is left as it is.
Eigenbasis cachedShapeSpectrum(const std::string& bytes, const std::string& path,
                               const RetrievalOptions& options, const SpectrumCache& cache,
                               bool* cache_hit = nullptr, const Cancellation& cancel = {},
                               Mesh* prepared = nullptr);

// The point signature the options name (#V by d), fused channels side by side; the FSG
// descriptor with use_fsg. `cancel` reaches the FSG descriptor (the others take milliseconds).
Eigen::MatrixXd pointDescriptor(const Eigenbasis& basis, const RetrievalOptions& options,
                                const Cancellation& cancel = {});

// Magnitudes a shape keeps for the geodesic channel (a vector uses up to pyramid.geodesic).
constexpr int kGeodesicTerms = 100;

// The geodesic channel's magnitudes of a prepared mesh (geodesicSpectrum on a copy with at
// most options.geodesic_faces faces); empty when geodesic_faces is 0.
Eigen::VectorXd shapeGeodesicSpectrum(const Mesh& mesh, const RetrievalOptions& options);

// shapeGeodesicSpectrum of a mesh file's bytes, from the cache when there (`path` as in
// cachedShapeSpectrum). On a miss it is computed on `prepared` when given (the bytes prepared
// with options.prepare, as cachedShapeSpectrum gives it), else the bytes are read again.
Eigen::VectorXd cachedGeodesicSpectrum(const std::string& bytes, const std::string& path,
                                       const RetrievalOptions& options, const SpectrumCache& cache,
                                       const Mesh* prepared = nullptr);

// A shape's features from its eigenbasis: the point descriptor, φ_2, the masses and the
// eigenvalues (the eigenvectors too when keep_vectors); not the geodesic magnitudes, which
// need the mesh.
ShapeFeatures computeShapeFeatures(const Eigenbasis& basis, const RetrievalOptions& options,
                                   bool keep_vectors = false, const Cancellation& cancel = {});

// A client's mesh file made ready to commit: what the reader and the repairs did, and the
// features. Everything an ingest computes before it takes the store's write lock; what an
// extraction worker (shape-server --role worker) computes for a primary.
struct ShapeExtraction {
  std::string format;           // the format that was read ("off", "obj", ...)
  int vertices = 0, faces = 0;  // after repair (and after a query's simplification)
  int simplified_from = 0;      // a query simplified to the collection's size: its faces before
  MeshRepairs repairs;
  int triangulated = 0;  // polygons split into triangles by the reader
  ShapeFeatures features;
  std::map<std::string, double> seconds;  // read, spectrum, descriptor
};

// The size of the shapes a query by mesh is ranked against, as prepared: the medians of their
// vertex and face counts and the 90th percentile of their face counts (0 when there are none).
struct CollectionResolution {
  int vertices = 0, faces = 0;
  int faces_high = 0;
};

// The face count to simplify a prepared query mesh to, so that it is compared at the
// collection's resolution, or 0 to compare it as sent. A mesh gets eigenpairs by its vertex
// count (k_fraction) and the signatures' scales follow the last of them, so a much finer copy
// of a surface gets other signatures than the collection's copies. The query is simplified to
// the collection's median face count when it has more than twice the faces of nine in ten of
// its shapes (faces_high) and eigenpairsForVertices gives it more eigenpairs than the median
// shape (never when both reach the cap, eigen.k).
int queryTargetFaces(const Mesh& query, const RetrievalOptions& options,
                     const CollectionResolution& collection);

// readShapeMesh, computeShapeSpectrum and computeShapeFeatures in one: a client's mesh file
// to what a collection stores of it. With a `collection` (a query by mesh), a query that
// queryTargetFaces picks is prepared again from the same parse, simplified to that many faces
// (as --faces does), and simplified_from says so. Deterministic: the same bytes and options give
// the same doubles bit for bit on any machine running the same build. Throws what those throw.
ShapeExtraction extractShape(const std::string& bytes, const std::string& format,
                             const std::string& name, const RetrievalOptions& options,
                             const ShapeLimits& limits, bool keep_vectors,
                             const Cancellation& cancel = {},
                             const CollectionResolution& collection = {});

// The vector of a shape's features under a vocabulary: the pyramid (fusedPyramid), then the
// spectrum channel's entries when pyramid.spectrum > 0 (weighted by the vocabulary's
// spectrum_weight) and the geodesic channel's when pyramid.geodesic > 0 (geodesic_weight).
Eigen::VectorXd shapePyramid(const ShapeFeatures& features, const Vocabulary& vocabulary,
                             Coding coding, const PyramidOptions& pyramid, bool area_weighted);

}  // namespace shape
