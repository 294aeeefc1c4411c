#include "retrieval/pipeline.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <mutex>
#include <sstream>

#include "descriptors/spectral_signature.h"
#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/timer.h"

namespace shape {

std::string describeOptions(const RetrievalOptions& o) {
  std::ostringstream s;
  s << "faces=" << o.prepare.target_faces << " k=" << o.eigen.k << " k_fraction=" << o.k_fraction
    << " mass=" << (o.eigen.mass == MassType::kBarycentric ? "barycentric" : "voronoi")
    << " descriptor=" << descriptorTypeName(o.descriptor.type);
  if (o.descriptor.type == DescriptorType::kSgws)
    s << " R=" << o.descriptor.sgws.resolution
      << " scales=" << (o.descriptor.sgws.scales == SgwsScales::kPaper ? "paper" : "authors")
      << " dedup=" << o.descriptor.sgws.drop_duplicates;
  if (o.descriptor.type == DescriptorType::kFsg) {
    s << " scales=";
    for (size_t i = 0; i < o.fsg.scales.size(); ++i) s << (i ? "," : "") << o.fsg.scales[i];
    s << " samples=" << o.fsg.samples << " eigenvalues=" << o.fsg.eigenvalues
      << " hks_times=" << o.fsg.hks.num_times;
  }
  s << " vocab=" << o.vocabulary.size << " normalize=" << o.vocabulary.normalize_rows << " seed=" << o.vocabulary.seed
    << " coding=" << codingName(o.coding) << " levels=" << o.pyramid.levels
    << " combine=" << combineName(o.pyramid.combine)
    << " distance=" << histogramDistanceName(o.pyramid.distance)
    << " area_weighted=" << o.area_weighted;
  return s.str();
}

std::string describeFeatureOptions(const RetrievalOptions& o) {
  const std::string all = describeOptions(o);
  return all.substr(0, all.find(" vocab="));
}

Eigen::VectorXd secondEigenvector(const Eigenbasis& basis) {
  const double first = firstNonZeroEigenvalue(basis);
  for (int l = 0; l < basis.size(); ++l)
    if (basis.values[l] == first) return basis.vectors.col(l);
  return basis.vectors.col(std::min(1, basis.size() - 1));
}

EigenOptions eigenOptionsFor(const RetrievalOptions& options, int vertices) {
  EigenOptions e = options.eigen;
  if (options.k_fraction > 0)
    e.k = std::min(e.k, std::max(8, static_cast<int>(options.k_fraction * vertices)));
  return e;
}

Eigenbasis spectrumOf(const std::string& bytes, const std::string& path,
                      const RetrievalOptions& options, const SpectrumCache& cache,
                      bool* cache_hit) {
  EigenOptions keyed = options.eigen;
  keyed.k = options.eigen.k * 1000003 + static_cast<int>(options.k_fraction * 1e6);
  const std::string key = SpectrumCache::key(bytes, options.prepare, keyed);
  if (auto cached = cache.load(key)) {
    if (cache_hit) *cache_hit = true;
    return *cached;
  }
  if (cache_hit) *cache_hit = false;
  try {
    const PreparedMesh pm =
        loadMeshFromBytes(bytes, formatFromPath(path), options.prepare);
    Eigenbasis b = computeEigenbasis(pm.mesh, eigenOptionsFor(options, pm.mesh.numVertices()));
    cache.store(key, b);
    return b;
  } catch (const Error& e) {
    throw Error(e.code(), path + ": " + e.what());
  }
}

Eigen::MatrixXd pointDescriptor(const Eigenbasis& basis, const RetrievalOptions& options) {
  if (options.descriptor.type == DescriptorType::kFsg) return fsgDescriptor(basis, options.fsg);
  return computeDescriptor(basis, options.descriptor);
}

Eigen::VectorXd shapePyramid(const Eigenbasis& basis, const Eigen::MatrixXd& descriptor,
                             const Vocabulary& vocabulary, const RetrievalOptions& options) {
  const Eigen::MatrixXd codes = encode(descriptor, vocabulary, options.coding);
  return buildPyramid(codes, secondEigenvector(basis), options.pyramid.levels,
                      options.area_weighted ? &basis.mass : nullptr);
}

Vocabulary trainInHashOrder(const std::vector<Eigen::MatrixXd>& descriptors,
                            const std::vector<std::string>& content_hashes,
                            const VocabularyOptions& options) {
  if (descriptors.size() != content_hashes.size())
    throw Error(ErrorCode::kInternal, "trainInHashOrder: one hash per shape is needed");
  std::vector<size_t> order(descriptors.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return content_hashes[a] < content_hashes[b];
  });
  std::vector<Eigen::MatrixXd> sorted;
  sorted.reserve(order.size());
  for (size_t i : order) sorted.push_back(descriptors[i]);
  return trainVocabulary(sorted, options);
}

Eigen::MatrixXd distanceMatrix(const std::vector<Eigen::VectorXd>& pyramids, int words,
                               const PyramidOptions& options) {
  const int N = static_cast<int>(pyramids.size());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(N, N);
#pragma omp parallel for schedule(dynamic, 8)
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j) D(i, j) = pyramidDistance(pyramids[i], pyramids[j], words, options);
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < i; ++j) D(i, j) = D(j, i);
  return D;
}

EvaluationResult evaluateDataset(const Dataset& dataset, const RetrievalOptions& options,
                                 const SpectrumCache& cache, const ProgressFn& progress) {
  const int N = static_cast<int>(dataset.items.size());
  EvaluationResult res;
  res.shapes = N;
  Stopwatch watch;

  std::vector<Eigenbasis> bases(N);
  std::vector<std::string> errors(N), hashes(N);
  std::atomic<int> done{0}, hits{0};
  std::mutex progress_mutex;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < N; ++i) {
    try {
      const std::string bytes = readFileBytes(dataset.items[i].path, "mesh file");
      bool hit = false;
      hashes[i] = contentHash(bytes);
      bases[i] = spectrumOf(bytes, dataset.items[i].path, options, cache, &hit);
      if (hit) ++hits;
    } catch (const Error& e) {
      errors[i] = e.what();
    } catch (const std::exception& e) {
      errors[i] = dataset.items[i].path + ": " + e.what();
    }
    const int d = ++done;
    if (progress) {
      std::lock_guard<std::mutex> lock(progress_mutex);
      progress("spectra", d, N);
    }
  }
  for (int i = 0; i < N; ++i)
    if (!errors[i].empty()) throw Error(ErrorCode::kInvalidMesh, errors[i]);
  res.cache_hits = hits;
  res.seconds["spectra"] = watch.lap();

  std::vector<Eigen::MatrixXd> desc(N);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < N; ++i) desc[i] = pointDescriptor(bases[i], options);
  res.seconds["descriptors"] = watch.lap();
  if (progress) progress("descriptors", N, N);

  res.vocabulary = trainInHashOrder(desc, hashes, options.vocabulary);
  res.vocabulary.descriptor = describeOptions(options);
  res.seconds["vocabulary"] = watch.lap();
  if (progress) progress("vocabulary", 1, 1);

  std::vector<Eigen::VectorXd> pyramids(N);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < N; ++i) pyramids[i] = shapePyramid(bases[i], desc[i], res.vocabulary, options);
  res.seconds["histograms"] = watch.lap();
  if (progress) progress("histograms", N, N);

  res.distances = distanceMatrix(pyramids, res.vocabulary.size(), options.pyramid);
  res.seconds["distances"] = watch.lap();

  std::vector<int> labels(N);
  for (int i = 0; i < N; ++i) labels[i] = dataset.items[i].label;
  res.report = evaluateRetrieval(res.distances, labels, dataset.classes);
  res.seconds["measures"] = watch.lap();
  double total = 0;
  for (const auto& [stage, s] : res.seconds) total += s;
  res.seconds["total"] = total;
  return res;
}

}  // namespace shape
