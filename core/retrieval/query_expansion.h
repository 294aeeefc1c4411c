// Average query expansion (as in image retrieval; not part of the paper): a query is ranked by
// the mean of its own distances and those of its m nearest shapes,
// (d(q, x) + Σ_{i<m} d(n_i, x)) / (m + 1). The service expands over a query's candidates, the
// evaluation over a whole distance matrix; both go through expandScores().
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "util/cancel.h"

namespace shape {

// The expanded scores of n candidates. `distances[x]` is d(q, x), and the first m candidates
// are the query's m nearest in order; between(i, x) = d(n_i, x) for i < m. The sum is taken in
// the order d(q, x), d(n_0, x), ..., d(n_{m-1}, x). m = 0 (or n = 0) returns the distances.
std::vector<double> expandScores(const std::vector<double>& distances, int m,
                                 const std::function<double(int i, int x)>& between);

// Query expansion over an all-pairs matrix: row q becomes the expanded scores of every other
// shape, q's m nearest taken in rankQuery order (the query excluded, ties by index); the
// diagonal stays 0. m = 0 returns D. Throws Error(kCancelled) once `cancel` fires (checked per
// row).
Eigen::MatrixXd expandQueries(const Eigen::MatrixXd& D, int m, const Cancellation& cancel = {});

}  // namespace shape
