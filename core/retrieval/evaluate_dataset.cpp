#include "retrieval/evaluate_dataset.h"

#include <atomic>
#include <mutex>
#include <new>

#include "bof/pyramid.h"
#include "retrieval/diffusion.h"
#include "retrieval/features.h"
#include "retrieval/local_scale.h"
#include "retrieval/query_expansion.h"
#include "retrieval/training.h"
#include "util/error.h"
#include "util/file.h"
#include "util/hash.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace shape {

EvaluationResult evaluateDataset(const Dataset& dataset, const RetrievalOptions& options,
                                 const SpectrumCache& cache, const ProgressFn& progress,
                                 const Cancellation& cancel) {
  const int N = static_cast<int>(dataset.items.size());
  EvaluationResult res;
  res.shapes = N;
  Stopwatch watch;

  // Each shape's spectrum, then at once its features: the eigenvectors of one shape at a
  // time per thread are alive, not those of the whole set.
  std::vector<ShapeFeatures> features(N);
  std::vector<std::string> errors(N), hashes(N);
  std::vector<ErrorCode> codes(N, ErrorCode::kInvalidMesh);
  std::vector<double> spectrum_seconds(N, 0), descriptor_seconds(N, 0);
  std::atomic<int> done{0}, hits{0};
  std::mutex progress_mutex;
  // A shape's own failure is kept to be reported in order below; a cancellation, an
  // allocation failure or a throwing progress callback stops the loop.
  ParallelErrors stop;
  // The loop keeps every core busy with its own shape, so each eigen-solve is one solve on
  // one thread: slices of the spectrum would run one after the other there, and cost about
  // 20 % more CPU than one solve (the spectrum cache key does not depend on it).
  RetrievalOptions per_shape = options;
  per_shape.eigen.slices = 1;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < N; ++i) {
    stop.run([&] {
      cancel.check("the evaluation");
      Stopwatch shape_watch;
      try {
        const std::string bytes = readFileBytes(dataset.items[i].path, "mesh file");
        bool hit = false;
        hashes[i] = contentHash(bytes);
        Mesh prepared;  // on a miss, the mesh the spectrum was computed on (for the kernel)
        const Eigenbasis basis = cachedShapeSpectrum(bytes, dataset.items[i].path, per_shape, cache,
                                                     &hit, cancel, &prepared);
        if (hit) ++hits;
        spectrum_seconds[i] = shape_watch.lap();
        cancel.check("the evaluation");
        try {
          features[i] = computeShapeFeatures(basis, options, false, cancel);
          if (options.pyramid.geodesic > 0)
            features[i].geodesic = cachedGeodesicSpectrum(bytes, dataset.items[i].path, per_shape,
                                                          cache, hit ? nullptr : &prepared);
        } catch (const Error& e) {
          if (e.code() == ErrorCode::kCancelled) throw;
          throw Error(e.code(), dataset.items[i].path + ": " + e.what());
        }
        descriptor_seconds[i] = shape_watch.lap();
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
  // The loop's wall time, split between the two stages in proportion to their summed times.
  const double wall = watch.lap();
  double spectra = 0, descriptors = 0;
  for (int i = 0; i < N; ++i) {
    spectra += spectrum_seconds[i];
    descriptors += descriptor_seconds[i];
  }
  const double share = spectra + descriptors > 0 ? spectra / (spectra + descriptors) : 1;
  res.seconds["spectra"] = wall * share;
  res.seconds["descriptors"] = wall * (1 - share);
  if (progress) progress("descriptors", N, N);

  std::vector<TrainingShape> training(N);
  for (int i = 0; i < N; ++i) training[i] = trainingShape(features[i], hashes[i]);
  res.vocabulary = trainInHashOrder(training, options, cancel);
  res.vocabulary.descriptor = describeOptions(options);
  res.seconds["vocabulary"] = watch.lap();
  if (progress) progress("vocabulary", 1, 1);

  std::vector<Eigen::VectorXd> pyramids(N);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < N; ++i) {
    stop.run([&] {
      cancel.check("the evaluation");
      pyramids[i] = shapePyramid(features[i], res.vocabulary, options.coding, options.pyramid,
                                 options.area_weighted);
    });
  }
  stop.rethrow();
  res.seconds["histograms"] = watch.lap();
  if (progress) progress("histograms", N, N);

  // The pyramid distances, locally scaled (retrieval/local_scale.h), then re-ranked.
  Eigen::MatrixXd S;
  const Eigen::MatrixXd plain =
      distanceMatrix(pyramids, res.vocabulary.size(), options.pyramid, cancel, &S);
  const Eigen::MatrixXd scaled =
      options.local_scale > 0
          ? locallyScaledMatrix(histogramPart(plain, S), S, options.local_scale, cancel)
          : plain;
  res.distances = diffuseQueries(expandQueries(scaled, options.query_expansion, cancel), scaled,
                                 options.diffusion, cancel);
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
