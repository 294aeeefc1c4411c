#include "correspondence/map_evaluation.h"

#include <algorithm>
#include <limits>

#include "util/error.h"

namespace shape {

std::vector<double> errorCurveThresholds() {
  std::vector<double> t;
  for (int i = 0; i <= 50; ++i) t.push_back(0.005 * i);
  return t;
}

MapScore scoreErrors(const std::vector<double>& errors) {
  MapScore s;
  const std::vector<double> t = errorCurveThresholds();
  s.curve.assign(t.size(), 0.0);
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  for (double e : errors) {
    s.mean += e / n;
    if (e <= 0.05) s.within_005 += 1 / n;
    if (e <= 0.10) s.within_010 += 1 / n;
    if (e <= 0.25) s.within_025 += 1 / n;
    for (size_t i = 0; i < t.size(); ++i)
      if (e <= t[i]) s.curve[i] += 1 / n;
  }
  return s;
}

double labelAgreement(const std::vector<int>& a, const std::vector<int>& b,
                      const Eigen::VectorXd& w) {
  if (a.size() != b.size() || static_cast<Eigen::Index>(a.size()) != w.size())
    throw Error(ErrorCode::kInvalidArgument, "label agreement: the labelings differ in size");
  int ka = 0, kb = 0;
  for (size_t v = 0; v < a.size(); ++v) ka = std::max(ka, a[v] + 1), kb = std::max(kb, b[v] + 1);
  if (ka == 0 || kb == 0) return 0;
  Eigen::MatrixXd overlap = Eigen::MatrixXd::Zero(ka, kb);
  double total = 0;
  for (size_t v = 0; v < a.size(); ++v) {
    if (a[v] < 0 || b[v] < 0) continue;
    overlap(a[v], b[v]) += w[static_cast<Eigen::Index>(v)];
    total += w[static_cast<Eigen::Index>(v)];
  }
  if (!(total > 0)) return 0;
  if (ka > kb) overlap.transposeInPlace(), std::swap(ka, kb);
  double best = 0;
  if (kb <= 16) {
    // Best matching of every row to a distinct column: DP over the used columns.
    std::vector<double> dp(static_cast<size_t>(1) << kb, -1.0);
    dp[0] = 0;
    for (unsigned mask = 0; mask < dp.size(); ++mask) {
      if (dp[mask] < 0) continue;
      const int row = __builtin_popcount(mask);
      if (row == ka) {
        best = std::max(best, dp[mask]);
        continue;
      }
      for (int c = 0; c < kb; ++c)
        if (!(mask & (1u << c))) {
          double& next = dp[mask | (1u << c)];
          next = std::max(next, dp[mask] + overlap(row, c));
        }
    }
  } else {
    std::vector<bool> row_used(ka, false), col_used(kb, false);
    for (int step = 0; step < ka; ++step) {
      double m = -1;
      int br = 0, bc = 0;
      for (int r = 0; r < ka; ++r)
        for (int c = 0; c < kb; ++c)
          if (!row_used[r] && !col_used[c] && overlap(r, c) > m) m = overlap(r, c), br = r, bc = c;
      row_used[br] = col_used[bc] = true;
      best += m;
    }
  }
  return best / total;
}

}  // namespace shape
