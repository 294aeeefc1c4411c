#include "correspondence/zoomout.h"

#include <algorithm>

#include "correspondence/point_map.h"
#include "util/error.h"

namespace shape {

Eigen::MatrixXd zoomOut(const Eigen::MatrixXd& C0, const Eigen::MatrixXd& phi_a,
                        const Eigen::MatrixXd& phi_b, const ZoomOutOptions& o,
                        const Cancellation& cancel) {
  if (o.step < 1) throw Error(ErrorCode::kInvalidArgument, "ZoomOut step must be >= 1");
  const int k_end = static_cast<int>(
      std::min<Eigen::Index>({static_cast<Eigen::Index>(o.k_end), phi_a.cols(), phi_b.cols()}));
  if (C0.rows() != C0.cols() || C0.rows() > k_end)
    throw Error(ErrorCode::kInvalidArgument, "ZoomOut needs a square initial map of at most k_end");
  Eigen::MatrixXd C = C0;
  for (int k = static_cast<int>(C0.rows()); k < k_end;) {
    cancel.check("ZoomOut");
    const std::vector<int> T = pointMapOf(C, phi_a.leftCols(k), phi_b.leftCols(k), cancel);
    k = std::min(k + o.step, k_end);
    C = functionalMapOf(T, phi_a.leftCols(k), phi_b.leftCols(k));
  }
  return C;
}

}  // namespace shape
