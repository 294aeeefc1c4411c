#include "retrieval/diffusion.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "util/error.h"
#include "util/parallel.h"

namespace shape {
namespace {

// Node 0 is the query, node i > 0 the candidate pool[i - 1]; L(a, b) their distances.
Eigen::VectorXd rankingScores(const Eigen::MatrixXd& L, int neighbours, double alpha) {
  const int n = static_cast<int>(L.rows());
  const int k = std::min(neighbours, n - 1);
  // Each node's k nearest others (ties by index).
  std::vector<std::vector<int>> near(n);
  std::vector<double> kth(n);
  std::vector<int> order;
  for (int a = 0; a < n; ++a) {
    order.clear();
    for (int b = 0; b < n; ++b)
      if (b != a) order.push_back(b);
    std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int x, int y) {
      return L(a, x) < L(a, y) || (L(a, x) == L(a, y) && x < y);
    });
    near[a].assign(order.begin(), order.begin() + k);
    kth[a] = L(a, near[a].back());
  }
  // The Gaussian's width: the median distance to the k-th neighbour.
  std::vector<double> widths = kth;
  std::nth_element(widths.begin(), widths.begin() + n / 2, widths.end());
  double sigma = widths[n / 2];
  if (!(sigma > 0)) sigma = 1;
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, n);
  for (int a = 0; a < n; ++a)
    for (int b : near[a]) {
      const double t = L(a, b) / sigma;
      const double w = std::exp(-t * t);
      W(a, b) = std::max(W(a, b), w);  // symmetric: an edge either way
      W(b, a) = W(a, b);
    }
  Eigen::VectorXd inv_sqrt_degree(n);
  for (int a = 0; a < n; ++a) {
    const double d = W.row(a).sum();
    inv_sqrt_degree[a] = d > 0 ? 1 / std::sqrt(d) : 0;
  }
  const Eigen::MatrixXd S = inv_sqrt_degree.asDiagonal() * W * inv_sqrt_degree.asDiagonal();
  const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n) - alpha * S;
  Eigen::VectorXd e = Eigen::VectorXd::Zero(n);
  e[0] = 1;
  return A.partialPivLu().solve(e);
}

}  // namespace

std::vector<double> diffuseScores(const std::vector<double>& distances,
                                  const DiffusionOptions& options,
                                  const std::function<double(int a, int b)>& between) {
  return diffuseScores(distances, options, [&](int a, int b, double) { return between(a, b); });
}

std::vector<double> diffuseScores(const std::vector<double>& distances,
                                  const DiffusionOptions& options,
                                  const std::function<double(int a, int b, double bound)>& between,
                                  const std::vector<std::pair<int, int>>& first) {
  const int n = static_cast<int>(distances.size());
  if (options.neighbours <= 0 || n < 2 || options.pool < 2) return distances;
  if (!(options.alpha > 0 && options.alpha < 1))
    throw Error(ErrorCode::kInvalidArgument, "diffusion alpha must be in (0, 1)");
  const int p = std::min(options.pool, n);
  std::vector<int> pool(n);
  std::iota(pool.begin(), pool.end(), 0);
  std::partial_sort(pool.begin(), pool.begin() + p, pool.end(), [&](int x, int y) {
    return distances[x] < distances[y] || (distances[x] == distances[y] && x < y);
  });
  pool.resize(p);
  // Each candidate node's k smallest distances so far, a max-heap (node 0, the query, bounds
  // no pair: its distances are given): rankingScores reads a node's k nearest only, so a pair
  // beyond both nodes' k-th is never read.
  const int k = std::min(options.neighbours, p);
  std::vector<std::vector<double>> nearest(p + 1);
  auto offer = [&](int node, double v) {
    std::vector<double>& h = nearest[node];
    if (static_cast<int>(h.size()) < k) {
      h.push_back(v);
      std::push_heap(h.begin(), h.end());
    } else if (v < h.front()) {
      std::pop_heap(h.begin(), h.end());
      h.back() = v;
      std::push_heap(h.begin(), h.end());
    }
  };
  auto kth = [&](int node) {
    const std::vector<double>& h = nearest[node];
    return static_cast<int>(h.size()) < k ? std::numeric_limits<double>::infinity() : h.front();
  };
  Eigen::MatrixXd L(p + 1, p + 1);
  L(0, 0) = 0;
  for (int i = 0; i < p; ++i) {
    L(0, i + 1) = L(i + 1, 0) = distances[pool[i]];
    L(i + 1, i + 1) = 0;
    offer(i + 1, distances[pool[i]]);
  }
  // Pool positions i < j, each pair asked once: the hinted pairs first.
  std::vector<char> done(first.empty() ? 0 : static_cast<size_t>(p) * p, 0);
  auto ask = [&](int i, int j) {
    const double v = between(pool[i], pool[j], std::max(kth(i + 1), kth(j + 1)));
    L(i + 1, j + 1) = L(j + 1, i + 1) = v;
    offer(i + 1, v);
    offer(j + 1, v);
  };
  if (!first.empty()) {
    std::vector<int> position(n, -1);
    for (int i = 0; i < p; ++i) position[pool[i]] = i;
    for (const auto& [a, b] : first) {
      if (a < 0 || b < 0 || a >= n || b >= n) continue;
      int i = position[a], j = position[b];
      if (i < 0 || j < 0 || i == j) continue;
      if (i > j) std::swap(i, j);
      if (done[static_cast<size_t>(i) * p + j]) continue;
      done[static_cast<size_t>(i) * p + j] = 1;
      ask(i, j);
    }
  }
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j)
      if (done.empty() || !done[static_cast<size_t>(i) * p + j]) ask(i, j);
  const Eigen::VectorXd f = rankingScores(L, options.neighbours, options.alpha);
  // f_x / f_q: unreached candidates (f ≤ 0) get a large finite score, in distance order.
  constexpr double kUnreached = 700;  // -log of the smallest normal double's neighbourhood
  // g = -log(f_x / f_q). An exact match (distance 0: the same histograms) keeps 0 and comes
  // first; the others are shifted so that the best of them shows the pool's smallest positive
  // distance, and the rest keep their gaps in g.
  std::vector<double> out(distances), g(p);
  const double fq = f[0] > 0 ? f[0] : 1;
  double g_min = std::numeric_limits<double>::infinity(), d_min = g_min, worst = 0;
  for (int i = 0; i < p; ++i) {
    const double r = f[i + 1] / fq;
    g[i] = r > 0 ? std::min(-std::log(r), kUnreached) : kUnreached;
    if (distances[pool[i]] > 0) {
      g_min = std::min(g_min, g[i]);
      d_min = std::min(d_min, distances[pool[i]]);
    }
  }
  for (int i = 0; i < p; ++i) {
    out[pool[i]] = distances[pool[i]] > 0 ? d_min + (g[i] - g_min) : 0;
    worst = std::max(worst, out[pool[i]]);
  }
  std::vector<char> in_pool(n, 0);
  for (int x : pool) in_pool[x] = 1;
  for (int x = 0; x < n; ++x)
    if (!in_pool[x]) out[x] = worst + kUnreached + distances[x];
  return out;
}

Eigen::MatrixXd diffuseQueries(const Eigen::MatrixXd& Q, const Eigen::MatrixXd& D,
                               const DiffusionOptions& options, const Cancellation& cancel) {
  const int N = static_cast<int>(Q.rows());
  if (options.neighbours <= 0 || N < 3) return Q;
  Eigen::MatrixXd R(N, N);
  ParallelErrors errors;  // allocations, a cancellation
#pragma omp parallel for schedule(dynamic, 4)
  for (int q = 0; q < N; ++q) {
    errors.run([&] {
      cancel.check("the diffusion re-ranking");
      std::vector<int> others;
      others.reserve(N - 1);
      for (int x = 0; x < N; ++x)
        if (x != q) others.push_back(x);
      std::vector<double> d(others.size());
      for (size_t x = 0; x < others.size(); ++x) d[x] = Q(q, others[x]);
      const std::vector<double> s =
          diffuseScores(d, options, [&](int a, int b) { return D(others[a], others[b]); });
      for (size_t x = 0; x < others.size(); ++x) R(q, others[x]) = s[x];
      R(q, q) = 0;
    });
  }
  errors.rethrow();
  return R;
}

}  // namespace shape
