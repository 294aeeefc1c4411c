// Diffusion re-ranking (manifold ranking, Zhou et al. 2004, "Ranking on data manifolds"; not
// part of the paper): a query's nearest candidates and the query itself form a graph, each
// node joined to its `neighbours` nearest by a Gaussian weight; the ranking score of every
// node is f = (I - α S)⁻¹ e_q with S = D^-1/2 W D^-1/2, so a candidate ranks high when it
// is reached through many short paths from the query, not only by its own distance. The
// service ranks its candidates and the evaluation ranks each row of a distance matrix through
// the same diffuseScores(). docs/design.md gives the measurements behind the defaults.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <utility>
#include <vector>

#include "util/cancel.h"

namespace shape {

struct DiffusionOptions {
  int neighbours = 0;  // k of the graph's k-nearest-neighbour edges; 0 = no diffusion
  double alpha = 0.7;  // in (0, 1): how far the ranking spreads along the graph
  int pool = 50;       // the query's nearest candidates that form the graph
};

// New scores (lower is better) of n candidates whose distances to the query are
// `distances`; between(a, b) is the distance of candidates a and b. The `pool` nearest
// (ties by index) are ranked by g = -log(f_x / f_q), the diffusion's own distance: an exact
// match (distance 0) keeps 0 and comes first, the others get the pool's smallest positive
// distance plus their g above the best g, so a stored copy of the query still comes back
// first at distance 0. The candidates outside the pool keep their order after them (the
// pool's largest score plus their distance). neighbours = 0 or n < 2 returns the distances.
std::vector<double> diffuseScores(const std::vector<double>& distances,
                                  const DiffusionOptions& options,
                                  const std::function<double(int a, int b)>& between);

// The same scores, with a `between` that may stop early: between(a, b, bound) returns the
// distance when it is at most `bound`, and may return any value above `bound` (+∞ included)
// when the distance is larger. The graph only needs each node's nearest, and a pair farther
// than both of its nodes' current k-th nearest is neither's, so the bound passed is the larger
// of those two (+∞ until both have k). `first` (optional) names pairs of candidates likely to
// be near each other, asked before the rest so that the bounds tighten early. The scores
// equal the plain version's exactly.
std::vector<double> diffuseScores(const std::vector<double>& distances,
                                  const DiffusionOptions& options,
                                  const std::function<double(int a, int b, double bound)>& between,
                                  const std::vector<std::pair<int, int>>& first = {});

// diffuseScores over all-pairs matrices: row q of the result holds q's scores of every other
// shape from Q's row q (the query's distances, e.g. expanded) and D's entries between the
// others (the plain distances); the diagonal stays 0. neighbours = 0 returns Q. Throws
// Error(kCancelled) once `cancel` fires (checked per row).
Eigen::MatrixXd diffuseQueries(const Eigen::MatrixXd& Q, const Eigen::MatrixXd& D,
                               const DiffusionOptions& options, const Cancellation& cancel = {});

}  // namespace shape
