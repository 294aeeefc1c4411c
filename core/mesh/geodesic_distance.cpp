#include "mesh/geodesic_distance.h"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <string>
#include <utility>

#include "util/error.h"
#include "util/parallel.h"

namespace shape {

EdgeGraph edgeGraph(const Mesh& mesh) {
  const int n = mesh.numVertices();
  std::vector<std::pair<int, int>> edges;
  edges.reserve(6 * static_cast<size_t>(mesh.numFaces()));
  for (int f = 0; f < mesh.numFaces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int u = mesh.F(f, c), v = mesh.F(f, (c + 1) % 3);
      edges.emplace_back(u, v);
      edges.emplace_back(v, u);
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  EdgeGraph g;
  g.offset.assign(n + 1, 0);
  for (const auto& e : edges) ++g.offset[e.first + 1];
  for (int v = 0; v < n; ++v) g.offset[v + 1] += g.offset[v];
  g.target.reserve(edges.size());
  g.length.reserve(edges.size());
  for (const auto& [u, v] : edges) {
    g.target.push_back(v);
    g.length.push_back((mesh.V.row(u) - mesh.V.row(v)).norm());
  }
  return g;
}

Eigen::VectorXd dijkstraDistances(const EdgeGraph& g, int source) {
  const int n = static_cast<int>(g.offset.size()) - 1;
  if (source < 0 || source >= n)
    throw Error(ErrorCode::kInvalidArgument, "geodesic source " + std::to_string(source) +
                                                 " is not a vertex (0.." + std::to_string(n - 1) +
                                                 ")");
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  d[source] = 0;
  heap.push({0.0, source});
  while (!heap.empty()) {
    const auto [du, u] = heap.top();
    heap.pop();
    if (du > d[u]) continue;
    for (int e = g.offset[u]; e < g.offset[u + 1]; ++e) {
      const int v = g.target[e];
      const double dv = du + g.length[e];
      if (dv < d[v]) {
        d[v] = dv;
        heap.push({dv, v});
      }
    }
  }
  return d;
}

Eigen::MatrixXd dijkstraDistances(const EdgeGraph& g, const std::vector<int>& sources) {
  const int n = static_cast<int>(g.offset.size()) - 1;
  Eigen::MatrixXd D(n, static_cast<Eigen::Index>(sources.size()));
  ParallelErrors errors;
#pragma omp parallel for schedule(dynamic)
  for (int s = 0; s < static_cast<int>(sources.size()); ++s)
    errors.run([&] { D.col(s) = dijkstraDistances(g, sources[s]); });
  errors.rethrow();
  return D;
}

}  // namespace shape
