#include "correspondence/nearest_rows.h"

#include <algorithm>
#include <limits>

#include "util/error.h"
#include "util/parallel.h"

namespace shape {

std::vector<int> nearestRows(const Eigen::MatrixXd& Q, const Eigen::MatrixXd& P,
                             const Cancellation& cancel) {
  if (Q.cols() != P.cols())
    throw Error(ErrorCode::kInvalidArgument, "nearest rows: the point sets differ in width");
  if (P.rows() == 0) throw Error(ErrorCode::kInvalidArgument, "nearest rows: empty database");
  const Eigen::Index nq = Q.rows(), np = P.rows();
  const Eigen::RowVectorXd centre = P.colwise().mean();
  const Eigen::MatrixXf Pf = (P.rowwise() - centre).cast<float>();
  const Eigen::MatrixXf Qf = (Q.rowwise() - centre).cast<float>();
  const Eigen::VectorXf p2 = Pf.rowwise().squaredNorm();
  std::vector<int> out(static_cast<size_t>(nq), 0);
  // Blocks of 256 queries by 2048 database rows keep the product's tile in cache.
  constexpr Eigen::Index kQ = 256, kP = 2048;
  const Eigen::Index blocks = (nq + kQ - 1) / kQ;
  ParallelErrors errors;
#pragma omp parallel for schedule(dynamic)
  for (Eigen::Index b = 0; b < blocks; ++b)
    errors.run([&] {
      cancel.check("the nearest-neighbour search");
      const Eigen::Index q0 = b * kQ, nb = std::min(kQ, nq - q0);
      const Eigen::MatrixXf Qb = Qf.middleRows(q0, nb);
      std::vector<float> best(static_cast<size_t>(nb), std::numeric_limits<float>::infinity());
      std::vector<int> arg(static_cast<size_t>(nb), 0);
      Eigen::MatrixXf G;
      Eigen::VectorXf d;
      for (Eigen::Index p0 = 0; p0 < np; p0 += kP) {
        const Eigen::Index pb = std::min(kP, np - p0);
        G.noalias() = Pf.middleRows(p0, pb) * Qb.transpose();  // pb by nb
        for (Eigen::Index q = 0; q < nb; ++q) {
          d = p2.segment(p0, pb) - 2 * G.col(q);
          const float m = d.minCoeff();  // vectorised; then the first row that attains it
          if (!(m < best[static_cast<size_t>(q)])) continue;
          Eigen::Index at = 0;
          while (d[at] != m) ++at;
          best[static_cast<size_t>(q)] = m;
          arg[static_cast<size_t>(q)] = static_cast<int>(p0 + at);
        }
      }
      std::copy(arg.begin(), arg.end(), out.begin() + q0);
    });
  errors.rethrow();
  return out;
}

}  // namespace shape
