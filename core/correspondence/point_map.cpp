#include "correspondence/point_map.h"

#include <Eigen/Cholesky>

#include "correspondence/nearest_rows.h"
#include "util/error.h"

namespace shape {

std::vector<int> pointMapOf(const Eigen::MatrixXd& C, const Eigen::MatrixXd& phi_a,
                            const Eigen::MatrixXd& phi_b, const Cancellation& cancel) {
  if (C.rows() != phi_a.cols() || C.cols() != phi_b.cols())
    throw Error(ErrorCode::kInvalidArgument, "point map: C does not fit the bases");
  return nearestRows(phi_a * C, phi_b, cancel);
}

Eigen::MatrixXd functionalMapOf(const std::vector<int>& T, const Eigen::MatrixXd& phi_a,
                                const Eigen::MatrixXd& phi_b) {
  if (static_cast<Eigen::Index>(T.size()) != phi_a.rows())
    throw Error(ErrorCode::kInvalidArgument, "functional map: one target per row of phi_a");
  Eigen::MatrixXd target(phi_a.rows(), phi_b.cols());
  for (size_t s = 0; s < T.size(); ++s) {
    if (T[s] < 0 || T[s] >= phi_b.rows())
      throw Error(ErrorCode::kInvalidArgument, "functional map: target row out of range");
    target.row(static_cast<Eigen::Index>(s)) = phi_b.row(T[s]);
  }
  const Eigen::MatrixXd G = phi_a.transpose() * phi_a;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
  if (ldlt.info() != Eigen::Success)
    throw Error(ErrorCode::kNumericalFailure, "functional map: too few samples for the basis");
  return ldlt.solve(phi_a.transpose() * target);
}

}  // namespace shape
