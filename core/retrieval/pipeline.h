// The retrieval pipeline from meshes to distances, in stages that the evaluation command,
// the benchmarks and the service share: spectrum (cached), descriptor, vocabulary, pyramid,
// all-pairs distances.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "bof/pyramid.h"
#include "bof/vocabulary.h"
#include "descriptors/descriptor.h"
#include "fsg/fsg_descriptor.h"
#include "mesh/prepare_mesh.h"
#include "retrieval/dataset.h"
#include "retrieval/measures.h"
#include "retrieval/spectrum_cache.h"
#include "spectral/eigenbasis.h"
#include "util/cancel.h"

namespace shape {

// Every parameter of the pipeline, with the defaults a user gets.
struct RetrievalOptions {
  PrepareOptions prepare;          // decimation (0 = keep) and area normalisation
  EigenOptions eigen;              // k = 150 eigenpairs
  DescriptorOptions descriptor;    // SGWS
  // Further signatures fused with descriptor.type (late fusion): each gets its own
  // vocabulary and histograms, weighted so that every channel contributes the same mean
  // distance; a shape's vector holds them side by side in every partition. Default SIHKS.
  std::vector<DescriptorType> fused = {DescriptorType::kSihks};
  FsgOptions fsg;                  // when descriptor.type is kFsg
  VocabularyOptions vocabulary;    // 48 words
  Coding coding = Coding::kSoft;   // kernel codebook
  PyramidOptions pyramid;          // levels, level combination, per-level metric
  bool area_weighted = false;      // weight each vertex's code by its lumped mass
  // Query expansion: rank by the mean of the query's distances and those of its m nearest
  // shapes, (d(q, x) + Σ_i d(n_i, x)) / (m + 1); 0 = plain distances. Not in the paper: m = 1
  // lifts SHREC'11 DCG from 0.9948 to 0.9960 (README). A query-time option, so it is not
  // part of describeOptions().
  int query_expansion = 1;
  // Cap on k as a fraction of a shape's vertex count (0 = no cap): on coarse meshes the
  // upper spectrum is discretisation, not shape (k = 150 of 252 vertices scores DCG 0.917
  // on SHREC'11-simplified, k = 30 scores 0.992; see README). Chosen on that set.
  double k_fraction = 0.12;
  // Defaults: the best general setting measured on SHREC'11-simplified (README table).
  RetrievalOptions() {
    descriptor.sgws.resolution = 3;
    vocabulary.size = 64;
    pyramid.levels = 1;
    pyramid.combine = Combine::kSum;
    pyramid.distance = HistogramDistance::kChi2;
  }
};

// A one-line description of the options that change a histogram (stored with vocabularies).
std::string describeOptions(const RetrievalOptions& options);

// describeOptions and the query-time options (query expansion): what a ranking depends on.
std::string describeAllOptions(const RetrievalOptions& options);

// The part of describeOptions that shapes a spectrum and a point descriptor (everything
// before the vocabulary): a database holds features of one such kind only.
std::string describeFeatureOptions(const RetrievalOptions& options);

// φ_2: the first non-constant eigenvector (after every constant one on a mesh of several
// components).
Eigen::VectorXd secondEigenvector(const Eigenbasis& basis);

// The eigen options used for a mesh of n vertices (k capped by k_fraction).
EigenOptions eigenOptionsFor(const RetrievalOptions& options, int vertices);

// Spectrum of a mesh file's bytes, from the cache when there. `path` is only for messages.
// Error(kCancelled) from `cancel` passes through unchanged.
Eigenbasis spectrumOf(const std::string& bytes, const std::string& path,
                      const RetrievalOptions& options, const SpectrumCache& cache,
                      bool* cache_hit = nullptr, const Cancellation& cancel = {});

// One DescriptorOptions per channel: descriptor, then a copy for each fused type.
std::vector<DescriptorOptions> channelOptions(const RetrievalOptions& options);

// "sgws" or "sgws+sihks": descriptor.type, then the fused ones.
std::string descriptorChannelsName(const RetrievalOptions& options);
// Parses that form into descriptor.type and fused; throws Error(kInvalidArgument) for an
// unknown name, a repeated one, or fsg fused with anything.
void setDescriptorChannels(RetrievalOptions& options, const std::string& names);

// Columns of each descriptor channel ({} for FSG alone, whose width varies).
std::vector<int> channelDimensions(const RetrievalOptions& options);

// The point signature the options name, FSG included (#V by d); fused channels side by side.
// `cancel` reaches the FSG descriptor (the others take milliseconds).
Eigen::MatrixXd pointDescriptor(const Eigenbasis& basis, const RetrievalOptions& options,
                                const Cancellation& cancel = {});

// The pyramid vector of one shape from its descriptor, φ_2 and (when area weighted) its
// masses: codes, then one pyramid per channel, each multiplied by its channel weight and
// placed side by side within every partition (so an orientation flip moves all channels).
Eigen::VectorXd pyramidOf(const Eigen::MatrixXd& descriptor, const Eigen::VectorXd& phi2,
                          const Eigen::VectorXd* mass, const Vocabulary& vocabulary,
                          Coding coding, int levels);

// pyramidOf for an eigenbasis (φ_2 and masses from it).
Eigen::VectorXd shapePyramid(const Eigenbasis& basis, const Eigen::MatrixXd& descriptor,
                             const Vocabulary& vocabulary, const RetrievalOptions& options);

struct TrainingShape {
  const Eigen::MatrixXd* descriptor = nullptr;
  const Eigen::VectorXd* phi2 = nullptr;
  const Eigen::VectorXd* mass = nullptr;  // used when options.area_weighted
  std::string content_hash;
};

// Trains on the shapes taken in the order of their content hashes (ties by position), so a
// vocabulary depends on which shapes a collection holds, not on the order they arrived in
// (the service and evaluate --local then agree whatever order shapes were ingested in).
// With fused channels, each channel's weight is then set to (mean over channels of the mean
// distance) / (this channel's mean distance), the mean distances taken over the pairs of the
// first 200 shapes in that order. Throws Error(kCancelled) once `cancel` fires (checked per
// shape and in k-means).
Vocabulary trainInHashOrder(const std::vector<TrainingShape>& shapes,
                            const RetrievalOptions& options, const Cancellation& cancel = {});

// N by N distances between pyramid vectors (symmetric, zero diagonal). Throws
// Error(kInvalidArgument) when a vector does not fit the layout, Error(kCancelled) once
// `cancel` fires (checked per row).
Eigen::MatrixXd distanceMatrix(const std::vector<Eigen::VectorXd>& pyramids, int words,
                               const PyramidOptions& options, const Cancellation& cancel = {});

// Query expansion over an all-pairs matrix: row q becomes (D(q, ·) + Σ_{i<m} D(n_i, ·)) / (m+1)
// for q's m nearest n_i (rankQuery order: the query excluded, ties by index); the diagonal
// stays 0. m = 0 returns D. Throws Error(kCancelled) once `cancel` fires (checked per row).
Eigen::MatrixXd expandQueries(const Eigen::MatrixXd& D, int m, const Cancellation& cancel = {});

struct EvaluationResult {
  RetrievalReport report;
  std::map<std::string, double> seconds;  // per stage: spectra, descriptors, vocabulary,
                                          // histograms, distances, measures
  int shapes = 0;
  int cache_hits = 0;
  Vocabulary vocabulary;
  Eigen::MatrixXd distances;
};

// progress(stage, done, total) is called as work completes (from one thread at a time).
using ProgressFn = std::function<void(const std::string&, int, int)>;

// The whole SHREC-style evaluation in-process: every shape a query against the rest. The
// vocabulary is trained on every shape of the set (no labels are used to train it). A shape
// that cannot be read or solved throws Error with its code (kInvalidMesh for anything that
// is not an Error) and its path; Error(kCancelled) once `cancel` fires (checked in every
// stage, inside each eigen-solve); std::bad_alloc passes through.
EvaluationResult evaluateDataset(const Dataset& dataset, const RetrievalOptions& options,
                                 const SpectrumCache& cache, const ProgressFn& progress = {},
                                 const Cancellation& cancel = {});

}  // namespace shape
