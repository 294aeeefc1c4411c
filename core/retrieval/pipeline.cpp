#include "retrieval/pipeline.h"

#include <algorithm>
#include <atomic>
#include <fstream>
#include <mutex>
#include <new>
#include <sstream>

#include "descriptors/spectral_signature.h"
#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace shape {

std::string describeOptions(const RetrievalOptions& o) {
  std::ostringstream s;
  s << "faces=" << o.prepare.target_faces << " k=" << o.eigen.k << " k_fraction=" << o.k_fraction
    << " mass=" << (o.eigen.mass == MassType::kBarycentric ? "barycentric" : "voronoi")
    << " descriptor=" << descriptorChannelsName(o);
  const std::vector<DescriptorOptions> channels = channelOptions(o);
  auto uses = [&](DescriptorType t) {
    return std::any_of(channels.begin(), channels.end(),
                       [t](const DescriptorOptions& d) { return d.type == t; });
  };
  if (uses(DescriptorType::kSgws))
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

std::string describeAllOptions(const RetrievalOptions& o) {
  return describeOptions(o) + " query_expansion=" + std::to_string(o.query_expansion);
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
                      const RetrievalOptions& options, const SpectrumCache& cache, bool* cache_hit,
                      const Cancellation& cancel) {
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
    Eigenbasis b =
        computeEigenbasis(pm.mesh, eigenOptionsFor(options, pm.mesh.numVertices()), cancel);
    cache.store(key, b);
    return b;
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kCancelled) throw;
    throw Error(e.code(), path + ": " + e.what());
  }
}

std::vector<DescriptorOptions> channelOptions(const RetrievalOptions& options) {
  std::vector<DescriptorOptions> out{options.descriptor};
  for (DescriptorType t : options.fused) {
    out.push_back(options.descriptor);
    out.back().type = t;
  }
  return out;
}

std::string descriptorChannelsName(const RetrievalOptions& options) {
  std::string name;
  for (const DescriptorOptions& d : channelOptions(options))
    name += (name.empty() ? "" : "+") + std::string(descriptorTypeName(d.type));
  return name;
}

void setDescriptorChannels(RetrievalOptions& options, const std::string& names) {
  std::vector<DescriptorType> types;
  size_t start = 0;
  while (true) {
    const size_t plus = names.find('+', start);
    const DescriptorType t = parseDescriptorType(names.substr(start, plus - start));
    if (std::find(types.begin(), types.end(), t) != types.end())
      throw Error(ErrorCode::kInvalidArgument, "descriptor '" + names + "' names one twice");
    types.push_back(t);
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  if (types.size() > 1 && std::find(types.begin(), types.end(), DescriptorType::kFsg) != types.end())
    throw Error(ErrorCode::kInvalidArgument, "fsg cannot be fused with other descriptors");
  options.descriptor.type = types[0];
  options.fused.assign(types.begin() + 1, types.end());
}

std::vector<int> channelDimensions(const RetrievalOptions& options) {
  if (options.descriptor.type == DescriptorType::kFsg) return {};
  std::vector<int> dims;
  for (const DescriptorOptions& d : channelOptions(options)) dims.push_back(descriptorDimension(d));
  return dims;
}

Eigen::MatrixXd pointDescriptor(const Eigenbasis& basis, const RetrievalOptions& options,
                                const Cancellation& cancel) {
  if (options.descriptor.type == DescriptorType::kFsg)
    return fsgDescriptor(basis, options.fsg, cancel);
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

namespace {

// Each channel's own pyramid (unweighted) from a fused vocabulary's codes.
std::vector<Eigen::VectorXd> channelPyramids(const Eigen::MatrixXd& codes,
                                             const Eigen::VectorXd& phi2,
                                             const Eigen::VectorXd* mass,
                                             const Vocabulary& vocabulary, int levels) {
  std::vector<Eigen::VectorXd> out;
  int r0 = 0;
  for (const VocabularyChannel& ch : vocabulary.channels) {
    out.push_back(buildPyramid(codes.middleCols(r0, ch.words), phi2, levels, mass));
    r0 += ch.words;
  }
  return out;
}

}  // namespace

Eigen::VectorXd pyramidOf(const Eigen::MatrixXd& descriptor, const Eigen::VectorXd& phi2,
                          const Eigen::VectorXd* mass, const Vocabulary& vocabulary,
                          Coding coding, int levels) {
  const Eigen::MatrixXd codes = encode(descriptor, vocabulary, coding);
  if (vocabulary.channels.size() < 2) return buildPyramid(codes, phi2, levels, mass);
  const int words = vocabulary.size(), partitions = (1 << (levels + 1)) - 1;
  const std::vector<Eigen::VectorXd> parts = channelPyramids(codes, phi2, mass, vocabulary, levels);
  Eigen::VectorXd out(static_cast<Eigen::Index>(words) * partitions);
  int r0 = 0;
  for (size_t c = 0; c < parts.size(); ++c) {
    const VocabularyChannel& ch = vocabulary.channels[c];
    for (int q = 0; q < partitions; ++q)
      out.segment(static_cast<Eigen::Index>(q) * words + r0, ch.words) =
          ch.weight * parts[c].segment(static_cast<Eigen::Index>(q) * ch.words, ch.words);
    r0 += ch.words;
  }
  return out;
}

Eigen::VectorXd shapePyramid(const Eigenbasis& basis, const Eigen::MatrixXd& descriptor,
                             const Vocabulary& vocabulary, const RetrievalOptions& options) {
  return pyramidOf(descriptor, secondEigenvector(basis), options.area_weighted ? &basis.mass : nullptr,
                   vocabulary, options.coding, options.pyramid.levels);
}

Vocabulary trainInHashOrder(const std::vector<TrainingShape>& shapes,
                            const RetrievalOptions& options, const Cancellation& cancel) {
  std::vector<size_t> order(shapes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return shapes[a].content_hash < shapes[b].content_hash;
  });
  std::vector<Eigen::MatrixXd> sorted;
  sorted.reserve(order.size());
  for (size_t i : order) sorted.push_back(*shapes[i].descriptor);
  Vocabulary v = trainVocabulary(sorted, options.vocabulary, channelDimensions(options), cancel);
  if (v.channels.size() < 2) return v;

  // Channel weights: the channels' pyramids alone (weight 1), mean distance over the pairs
  // of the first shapes in hash order.
  constexpr size_t kCalibrationShapes = 200;
  const size_t S = std::min(order.size(), kCalibrationShapes);
  const int C = static_cast<int>(v.channels.size());
  std::vector<std::vector<Eigen::VectorXd>> pyr(C, std::vector<Eigen::VectorXd>(S));
  ParallelErrors errors;  // a malformed shape (φ_2 of the wrong size), an allocation, a cancel
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < static_cast<int>(S); ++i) {
    errors.run([&] {
      cancel.check("training the vocabulary");
      const TrainingShape& t = shapes[order[i]];
      std::vector<Eigen::VectorXd> parts =
          channelPyramids(encode(*t.descriptor, v, options.coding), *t.phi2,
                          options.area_weighted ? t.mass : nullptr, v, options.pyramid.levels);
      for (int c = 0; c < C; ++c) pyr[c][i] = std::move(parts[c]);
    });
  }
  errors.rethrow();
  std::vector<double> mean(C, 0.0);
  for (int c = 0; c < C; ++c) {
    const Eigen::MatrixXd D = distanceMatrix(pyr[c], v.channels[c].words, options.pyramid, cancel);
    mean[c] = S > 1 ? D.sum() / (static_cast<double>(S) * (S - 1)) : 0.0;
  }
  double overall = 0;
  for (double m : mean) overall += m / C;
  for (int c = 0; c < C; ++c)
    v.channels[c].weight = mean[c] > 0 && overall > 0 ? overall / mean[c] : 1.0;
  return v;
}

Eigen::MatrixXd distanceMatrix(const std::vector<Eigen::VectorXd>& pyramids, int words,
                               const PyramidOptions& options, const Cancellation& cancel) {
  const int N = static_cast<int>(pyramids.size());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(N, N);
  ParallelErrors errors;  // a vector that does not fit the layout, a cancellation
#pragma omp parallel for schedule(dynamic, 8)
  for (int i = 0; i < N; ++i) {
    errors.run([&] {
      cancel.check("the distance matrix");
      for (int j = i + 1; j < N; ++j)
        D(i, j) = pyramidDistance(pyramids[i], pyramids[j], words, options);
    });
  }
  errors.rethrow();
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < i; ++j) D(i, j) = D(j, i);
  return D;
}

Eigen::MatrixXd expandQueries(const Eigen::MatrixXd& D, int m, const Cancellation& cancel) {
  const int N = static_cast<int>(D.rows());
  if (m <= 0 || N < 2) return D;
  m = std::min(m, N - 1);
  Eigen::MatrixXd E(N, N);
  ParallelErrors errors;  // allocations, a cancellation
#pragma omp parallel for schedule(dynamic, 8)
  for (int q = 0; q < N; ++q) {
    errors.run([&] {
      cancel.check("the query expansion");
      const std::vector<int> ranked = rankQuery(D, q);
      Eigen::RowVectorXd acc = D.row(q);
      for (int i = 0; i < m; ++i) acc += D.row(ranked[i]);
      E.row(q) = acc / (m + 1);
      E(q, q) = 0;
    });
  }
  errors.rethrow();
  return E;
}

EvaluationResult evaluateDataset(const Dataset& dataset, const RetrievalOptions& options,
                                 const SpectrumCache& cache, const ProgressFn& progress,
                                 const Cancellation& cancel) {
  const int N = static_cast<int>(dataset.items.size());
  EvaluationResult res;
  res.shapes = N;
  Stopwatch watch;

  std::vector<Eigenbasis> bases(N);
  std::vector<std::string> errors(N), hashes(N);
  std::vector<ErrorCode> codes(N, ErrorCode::kInvalidMesh);
  std::atomic<int> done{0}, hits{0};
  std::mutex progress_mutex;
  // A shape's own failure is kept to be reported in order below; a cancellation, an
  // allocation failure or a throwing progress callback stops the loop.
  ParallelErrors stop;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < N; ++i) {
    stop.run([&] {
      cancel.check("the evaluation");
      try {
        const std::string bytes = readFileBytes(dataset.items[i].path, "mesh file");
        bool hit = false;
        hashes[i] = contentHash(bytes);
        bases[i] = spectrumOf(bytes, dataset.items[i].path, options, cache, &hit, cancel);
        if (hit) ++hits;
      } catch (const Error& e) {
        if (e.code() == ErrorCode::kCancelled) throw;
        errors[i] = e.what();
        codes[i] = e.code();
      } catch (const std::bad_alloc&) {
        throw;
      } catch (const std::exception& e) {
        errors[i] = dataset.items[i].path + ": " + e.what();
      }
      const int d = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress("spectra", d, N);
      }
    });
  }
  stop.rethrow();
  for (int i = 0; i < N; ++i)
    if (!errors[i].empty()) throw Error(codes[i], errors[i]);
  res.cache_hits = hits;
  res.seconds["spectra"] = watch.lap();

  std::vector<Eigen::MatrixXd> desc(N);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < N; ++i) {
    stop.run([&] {
      cancel.check("the evaluation");
      desc[i] = pointDescriptor(bases[i], options, cancel);
    });
  }
  stop.rethrow();
  res.seconds["descriptors"] = watch.lap();
  if (progress) progress("descriptors", N, N);

  std::vector<Eigen::VectorXd> phi2(N);
  std::vector<TrainingShape> training(N);
  for (int i = 0; i < N; ++i) {
    phi2[i] = secondEigenvector(bases[i]);
    training[i] = {&desc[i], &phi2[i], &bases[i].mass, hashes[i]};
  }
  res.vocabulary = trainInHashOrder(training, options, cancel);
  res.vocabulary.descriptor = describeOptions(options);
  res.seconds["vocabulary"] = watch.lap();
  if (progress) progress("vocabulary", 1, 1);

  std::vector<Eigen::VectorXd> pyramids(N);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < N; ++i) {
    stop.run([&] {
      cancel.check("the evaluation");
      pyramids[i] = shapePyramid(bases[i], desc[i], res.vocabulary, options);
    });
  }
  stop.rethrow();
  res.seconds["histograms"] = watch.lap();
  if (progress) progress("histograms", N, N);

  res.distances =
      expandQueries(distanceMatrix(pyramids, res.vocabulary.size(), options.pyramid, cancel),
                    options.query_expansion, cancel);
  res.seconds["distances"] = watch.lap();
  cancel.check("the evaluation");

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
