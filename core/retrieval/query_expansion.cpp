#include "retrieval/query_expansion.h"

#include <algorithm>

#include "retrieval/measures.h"
#include "util/parallel.h"

namespace shape {

std::vector<double> expandScores(const std::vector<double>& distances, int m,
                                 const std::function<double(int i, int x)>& between) {
  const int n = static_cast<int>(distances.size());
  m = std::min(std::max(m, 0), n);
  if (m == 0) return distances;
  std::vector<double> out(n);
  for (int x = 0; x < n; ++x) {
    double sum = distances[x];
    for (int i = 0; i < m; ++i) sum += between(i, x);
    out[x] = sum / static_cast<double>(m + 1);
  }
  return out;
}

Eigen::MatrixXd expandQueries(const Eigen::MatrixXd& D, int m, const Cancellation& cancel) {
  const int N = static_cast<int>(D.rows());
  if (m <= 0 || N < 2) return D;
  m = std::min(m, N - 1);
  Eigen::MatrixXd E(N, N);
  ParallelErrors errors;  // allocations, a cancellation
#pragma omp parallel for schedule(dynamic, 8)
  for (int q = 0; q < N; ++q) {
    errors.run([&] {
      cancel.check("the query expansion");
      const std::vector<int> ranked = rankQuery(D, q);  // every shape but q, nearest first
      std::vector<double> d(ranked.size());
      for (size_t x = 0; x < ranked.size(); ++x) d[x] = D(q, ranked[x]);
      const std::vector<double> e =
          expandScores(d, m, [&](int i, int x) { return D(ranked[i], ranked[x]); });
      for (size_t x = 0; x < ranked.size(); ++x) E(q, ranked[x]) = e[x];
      E(q, q) = 0;
    });
  }
  errors.rethrow();
  return E;
}

}  // namespace shape
