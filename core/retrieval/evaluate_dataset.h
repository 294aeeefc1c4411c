// The whole SHREC-style evaluation of a data set in-process: every shape a query against the
// rest, through the same stages the service uses.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>

#include "bof/vocabulary.h"
#include "retrieval/dataset.h"
#include "retrieval/measures.h"
#include "retrieval/options.h"
#include "retrieval/spectrum_cache.h"
#include "util/cancel.h"

namespace shape {

struct EvaluationResult {
  RetrievalReport report;
  // Per stage: spectra, descriptors, vocabulary, histograms, distances, measures. Spectra and
  // descriptors run in one loop (a shape's features are made as soon as its spectrum is, so
  // one eigenbasis per thread is in memory): the loop's wall time is split between them in
  // proportion to their summed per-shape times.
  std::map<std::string, double> seconds;
  int shapes = 0;
  int cache_hits = 0;
  Vocabulary vocabulary;
  Eigen::MatrixXd distances;
};

// progress(stage, done, total) is called as work completes (from one thread at a time).
using ProgressFn = std::function<void(const std::string&, int, int)>;

// The vocabulary is trained on every shape of the set (no labels are used to train it). A
// shape that cannot be read or solved throws Error with its code (kInvalidMesh for anything
// that is not an Error) and its path; Error(kCancelled) once `cancel` fires (checked in every
// stage, inside each eigen-solve); std::bad_alloc passes through.
EvaluationResult evaluateDataset(const Dataset& dataset, const RetrievalOptions& options,
                                 const SpectrumCache& cache, const ProgressFn& progress = {},
                                 const Cancellation& cancel = {});

}  // namespace shape
