// Lloyd's k-means with k-means++ seeding and restarts (SPEC §3: the vocabulary).
#pragma once

#include <Eigen/Core>

#include "util/cancel.h"

namespace shape {

struct KMeansOptions {
  int k = 48;                // number of clusters
  int restarts = 5;          // independent runs; the lowest inertia wins
  int max_iterations = 100;  // Lloyd iterations per run
  double tolerance = 1e-4;   // stop when inertia improves by less than this fraction
  unsigned seed = 1;         // seeds k-means++ (run r uses seed_seq{seed, r})
};

struct KMeansResult {
  Eigen::MatrixXd centers;  // k by d
  Eigen::VectorXi labels;   // nearest center of each point
  double inertia = 0;       // Σ squared distance to the nearest center
  int iterations = 0;       // of the winning run
};

// Clusters the rows of X (#points by d). Deterministic for a seed. Throws
// Error(kInvalidArgument) when there are fewer distinct points than k, and Error(kCancelled)
// once `cancel` fires (checked at every Lloyd iteration and restart).
KMeansResult kmeans(const Eigen::MatrixXd& X, const KMeansOptions& options = {},
                    const Cancellation& cancel = {});

// Squared Euclidean distances of every row of X to every row of C (#X by #C), by one matrix
// product; clamped at 0.
Eigen::MatrixXd squaredDistances(const Eigen::MatrixXd& X, const Eigen::MatrixXd& C);

}  // namespace shape
