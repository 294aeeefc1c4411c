// Nearest neighbours between the rows of two small-dimensional point sets (spectral
// embeddings, d <= a few hundred), by blocked brute force: ‖q - p‖² = ‖q‖² - 2 q·p + ‖p‖², the
// middle term one matrix product per block of queries. A kd-tree gains nothing in ~100
// dimensions. The products run in single precision about the database's mean (twice the
// speed of double), so the answer is exact up to float rounding of the squared distances:
// a neighbour whose distance ties the best to ~1e-6 relative may be returned instead. Ties
// go to the lower database row, so the answer does not depend on the thread count.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "util/cancel.h"

namespace shape {

// For every row of `queries` (#Q by d), the index of the nearest row of `database` (#P by d).
// Throws Error(kInvalidArgument) when the widths differ or the database is empty,
// Error(kCancelled) once `cancel` fires (checked per block). OpenMP over query blocks.
std::vector<int> nearestRows(const Eigen::MatrixXd& queries, const Eigen::MatrixXd& database,
                             const Cancellation& cancel = {});

}  // namespace shape
