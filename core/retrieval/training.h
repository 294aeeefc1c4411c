// Training a vocabulary on a set of shapes so that it depends on which shapes there are, not
// on the order they arrived in.
#pragma once

#include <string>
#include <vector>

#include "bof/vocabulary.h"
#include "retrieval/features.h"
#include "retrieval/options.h"
#include "util/cancel.h"

namespace shape {

struct TrainingShape {
  const Eigen::MatrixXd* descriptor = nullptr;
  const Eigen::VectorXd* phi2 = nullptr;
  const Eigen::VectorXd* mass = nullptr;         // used when options.area_weighted
  const Eigen::VectorXd* eigenvalues = nullptr;  // used by the spectrum channel
  std::string content_hash;
  const Eigen::VectorXd* geodesic = nullptr;  // used by the geodesic channel
};

// The TrainingShape of stored or computed features.
TrainingShape trainingShape(const ShapeFeatures& features, std::string content_hash);

// Trains on the shapes taken in the order of their content hashes (ties by position), so a
// vocabulary depends on which shapes a collection holds, not on the order they arrived in
// (the service and evaluate --local then agree whatever order shapes were ingested in).
// With fused channels or the spectrum channel, the channel weights are then calibrated on
// the first 200 shapes in that order (calibrateChannelWeights). Throws Error(kCancelled) once
// `cancel` fires (checked per shape and in k-means).
Vocabulary trainInHashOrder(const std::vector<TrainingShape>& shapes,
                            const RetrievalOptions& options, const Cancellation& cancel = {});

}  // namespace shape
