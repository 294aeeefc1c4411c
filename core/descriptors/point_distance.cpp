#include "descriptors/point_distance.h"

#include <cmath>

namespace shape {

double chi2Distance(const Eigen::Ref<const Eigen::VectorXd>& a,
                    const Eigen::Ref<const Eigen::VectorXd>& b) {
  double d = 0;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    const double den = std::abs(a[k]) + std::abs(b[k]);
    if (den > 0) d += (a[k] - b[k]) * (a[k] - b[k]) / den;
  }
  return d;
}

}  // namespace shape
